"""Step pictures worth looking at: the scene's overview and a close-up of the gripper and
the step's target side by side, above a caption band that says what happened.

The band reads ``scene1 · step 2/3 · NavigatingTo(plate_1)``, the operator and its
primitive, and the outcome — ``OK`` in green or ``FAILED`` in red with the robot's
reason — so a picture explains itself when it is looked at alone (in a report, in the
console's plan trace, in the demo's index). The pixels are captured right after the step
(:func:`capture`); the caption is drawn when the run is over (:func:`write_step_picture`),
once the number of steps N is known.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .camera import render_view

if TYPE_CHECKING:
    from .world import World

CLOSEUP_SIZE = 480  # px, square, beside the overview (which keeps the scene's size)
CLOSEUP_MIN_DISTANCE = 0.8  # m from the focus point: the gripper, the object and its support
CLOSEUP_PITCH_DEG = -30.0
BAND_HEIGHT = 112
MARGIN = 12
OK_COLOUR = (26, 127, 55)
FAILED_COLOUR = (179, 38, 30)
INK = (27, 31, 36)
MUTED = (87, 96, 106)
BAND = (246, 248, 250)


@dataclass(frozen=True)
class StepFrames:
    """The pixels of one step, captured right after it ran."""

    overview: np.ndarray
    closeup: np.ndarray
    closeup_of: str  # what the close-up shows, e.g. "gripper and apple_1"


@dataclass(frozen=True)
class Caption:
    scene: str
    step: int
    steps: int
    action: str  # e.g. "PickingUpAnObject(apple_1)"
    operator: str | None  # the operator's local name
    service: str | None  # the primitive it names
    succeeded: bool
    reason: str

    @property
    def title(self) -> str:
        return f"{self.scene} · step {self.step}/{self.steps} · {self.action}"


def capture(world: World, focus: list[str]) -> StepFrames:
    """Render the overview (the scene file's viewer) and a close-up centred between the
    gripper and the bodies in ``focus`` (the step's object and target)."""
    v = world.scene["viewer"]
    overview = render_view(
        world,
        v["target"],
        float(v["distance"]),
        float(v["yaw_deg"]),
        float(v["pitch_deg"]),
        int(v["width"]),
        int(v["height"]),
    )
    gripper, _ = world.robot.tcp_pose()
    points = [np.asarray(gripper, dtype=float)]
    names = ["gripper"]
    for body in focus:
        if body in world.entities:
            lo, hi = world.aabb(body)
            points.append((lo + hi) / 2)
            names.append(body)
    centre = np.mean(points, axis=0)
    spread = max(float(np.linalg.norm(p - centre)) for p in points)
    closeup = render_view(
        world,
        centre,
        max(CLOSEUP_MIN_DISTANCE, 2.5 * spread + 0.45),
        float(v["yaw_deg"]),
        CLOSEUP_PITCH_DEG,
        CLOSEUP_SIZE,
        CLOSEUP_SIZE,
        fov_deg=45.0,
    )
    return StepFrames(overview, closeup, " and ".join(names))


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


def _label(draw: ImageDraw.ImageDraw, xy: tuple[int, int], text: str) -> None:
    """A small caption on a picture, on a light box so it reads on any background."""
    font = _font(15)
    box = draw.textbbox(xy, text, font=font)
    draw.rectangle((box[0] - 4, box[1] - 3, box[2] + 4, box[3] + 3), fill=(255, 255, 255))
    draw.text(xy, text, fill=INK, font=font)


def compose(frames: StepFrames, caption: Caption) -> Image.Image:
    """Overview | close-up above the caption band, framed in the outcome's colour."""
    over = Image.fromarray(frames.overview)
    close = Image.fromarray(frames.closeup)
    if close.height != over.height:
        close = close.resize((round(close.width * over.height / close.height), over.height))
    width = over.width + close.width
    picture = Image.new("RGB", (width, over.height + BAND_HEIGHT), BAND)
    picture.paste(over, (0, 0))
    picture.paste(close, (over.width, 0))
    draw = ImageDraw.Draw(picture)
    colour = OK_COLOUR if caption.succeeded else FAILED_COLOUR
    draw.line((over.width, 0, over.width, over.height), fill=(255, 255, 255), width=3)
    _label(draw, (MARGIN, MARGIN), "overview")
    _label(draw, (over.width + MARGIN, MARGIN), f"close-up: {frames.closeup_of}")

    top = over.height
    draw.rectangle((0, top, width, top + 6), fill=colour)
    verdict = "OK" if caption.succeeded else "FAILED"
    verdict_font = _font(34)
    verdict_box = draw.textbbox((0, 0), verdict, font=verdict_font)
    verdict_width = verdict_box[2] - verdict_box[0]
    draw.text((width - MARGIN - verdict_width, top + 22), verdict, fill=colour, font=verdict_font)
    draw.text((MARGIN, top + 16), caption.title, fill=INK, font=_font(24))
    operator = caption.operator or "no operator"
    service = f", primitive {caption.service}" if caption.service else ""
    draw.text((MARGIN, top + 50), f"operator: {operator}{service}", fill=MUTED, font=_font(17))
    reason = caption.reason or ("done" if caption.succeeded else "no reason given")
    line = textwrap.shorten(reason, width=150, placeholder=" …")
    draw.text(
        (MARGIN, top + 78),
        f"outcome: {line}",
        fill=colour if not caption.succeeded else INK,
        font=_font(17),
    )
    return picture


def write_step_picture(path: str | Path, frames: StepFrames, caption: Caption) -> Path:
    out = Path(path)
    compose(frames, caption).save(out, format="PNG", optimize=False)
    return out
