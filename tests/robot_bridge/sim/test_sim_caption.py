"""Captioned step pictures (issue 16): overview and close-up side by side above a band
in the outcome's colour; pictures of different steps of one run never look the same."""

from __future__ import annotations

import numpy as np
from PIL import Image

from artprof_bridge.sim.caption import (
    BAND_HEIGHT,
    FAILED_COLOUR,
    OK_COLOUR,
    Caption,
    StepFrames,
    compose,
    write_step_picture,
)


def frames(shade: int) -> StepFrames:
    overview = np.full((480, 640, 3), shade, dtype=np.uint8)
    closeup = np.full((480, 480, 3), 255 - shade, dtype=np.uint8)
    return StepFrames(overview, closeup, "gripper and apple_1")


def caption(step: int, succeeded: bool, reason: str) -> Caption:
    return Caption(
        scene="scene2",
        step=step,
        steps=4,
        action="PickingUpAnObject(apple_1)",
        operator="pickingUpOrange",
        service="pick_top",
        succeeded=succeeded,
        reason=reason,
    )


def test_the_picture_is_overview_beside_close_up_above_the_band() -> None:
    picture = compose(frames(90), caption(2, True, "picked apple_1 (top grasp), lifted 15.0 cm"))
    assert picture.size == (640 + 480, 480 + BAND_HEIGHT)
    assert picture.getpixel((320, 400)) == (90, 90, 90)  # the overview, left
    assert picture.getpixel((900, 400)) == (165, 165, 165)  # the close-up, right
    assert picture.getpixel((5, 482)) == OK_COLOUR  # the band's top stripe says OK
    assert caption(2, True, "").title == "scene2 · step 2/4 · PickingUpAnObject(apple_1)"


def test_a_failure_is_red_and_each_step_of_a_run_reads_differently(tmp_path) -> None:
    # four failure frames of one run were identical before the captions: the same pixels
    # (the robot back home each time) must still give four different pictures
    same = frames(90)
    paths = [
        write_step_picture(
            tmp_path / f"{n:02d}_PickingUpAnObject_FAILED.png",
            same,
            caption(n, False, f"apple_1 slipped on attempt {n}"),
        )
        for n in range(1, 5)
    ]
    pictures = [Image.open(p).convert("RGB") for p in paths]
    assert all(p.getpixel((5, 482)) == FAILED_COLOUR for p in pictures)
    band = [np.asarray(p)[480:] for p in pictures]
    assert all(not np.array_equal(band[0], other) for other in band[1:])
    # and the verdict is drawn in the outcome's colour at the band's right end
    right = np.asarray(pictures[0])[480 + 22 : 480 + 60, -120:]
    assert (right == FAILED_COLOUR).all(axis=-1).any()
