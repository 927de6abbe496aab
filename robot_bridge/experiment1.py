"""Experiment 1 (Table 4): choose a grasp operator for six objects by similarity, and
really grasp each object with it.

The camera sees the six objects on the table and measures their sizes from depth; the
frame is posted, and for each detected individual ``GET /operators`` ranks the
PickingUpAnObject operators for it (exact ones for orange, cup and football; the most
similar object class's for apple, water bottle and watermelon — from the *measured*
sizes). The best operator's ``serviceName`` is then executed on that body in a freshly
built scene (one pick per build, so the picks do not disturb each other) and the grasp
must hold: lifted, in the gripper, and still there after a moment.

The 6×6 similarity matrix of the detected individuals (``GET /similarity``) is drawn as
the Fig. 13A heat map.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from artprof import Prolog
from artprof.plots import plot_similarity_matrix, similarity_matrix

from .paper import paper_results
from .sim import SimRobot
from .sim.caption import Caption, capture, write_step_picture

EPOCH = 1_700_000_000.0  # fixed detection stamps: reproducible runs
HOLD_CHECK_STEPS = 120  # 0.5 s of simulated time the grasp must survive after the lift


@dataclass
class Selection:
    """One row of Table 4: an object, the operator chosen for it, and the grasp."""

    body: str
    name: str  # the paper's name of the object
    iri: str
    size: tuple[float, float, float]  # measured bounding box (m)
    operator: str | None  # local name of the chosen operator
    similarity: float | None
    exact: bool | None
    service: str | None
    paper_operator: str
    grasp_held: bool
    reason: str

    @property
    def match(self) -> bool:
        return self.operator == self.paper_operator and self.grasp_held


@dataclass
class Experiment1Result:
    selections: list[Selection]
    labels: list[str]
    matrix: list[list[float]]
    heatmap: Path | None
    seconds: float
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return len(self.selections) == len(paper_results()["experiment1"]["operators"]) and all(
            s.match for s in self.selections
        )


HEATMAP_TITLE = "SIM(detected object, detected object), Eq. 1 on measured sizes (Fig. 13A)"
HEATMAP_NOTE = (
    "each cell compares two detected individuals; Table 4's similarity compares a detected "
    "object with the class of the operator chosen for it"
)


def run_experiment1(
    client: Prolog,
    *,
    heatmap: str | Path | None = None,
    pictures: str | Path | None = None,
    log: Callable[[str], None] | None = None,
) -> Experiment1Result:
    """Detect, select, grasp; optionally write the similarity heat map to ``heatmap`` and
    a captioned picture of each grasp under ``pictures``."""
    say = log or (lambda line: None)
    spec = paper_results()["experiment1"]
    expected: dict[str, dict[str, Any]] = spec["operators"]
    t0 = time.perf_counter()
    with SimRobot(spec["scene"], epoch=EPOCH) as robot:
        frame = robot.perceive()
    reply = client.post_detections(frame)
    detections = frame["detections"]
    iri_of = {detections[o["index"]]["id"]: o["object"] for o in reply["objects"]}
    size_of = {
        d["id"]: tuple(round(float(d["bbox"]["size"][k]), 4) for k in ("x", "y", "z"))
        for d in detections
    }
    t_detect = time.perf_counter()
    selections: list[Selection] = []
    picture_dir = Path(pictures) if pictures is not None else None
    for number, (body, paper) in enumerate(expected.items(), start=1):
        iri = iri_of.get(body)
        if iri is None:
            say(f"  {paper['name']}: not detected")
            continue
        ranking = client.operators(spec["action"], iri)["operators"]
        best = ranking[0] if ranking else {}
        service = best.get("serviceName")
        caption = Caption(
            scene=str(spec["scene"]),
            step=number,
            steps=len(expected),
            action=f"{_local(spec['action']).rsplit(':', 1)[-1]}({body})",
            operator=(
                f"{_local(best['operator'])} (SIM {best['similarity']:.3f} to "
                f"{_local(str(best.get('objectActedOn')))})"
                if best
                else None
            ),
            service=service,
            succeeded=False,
            reason="",
        )
        held, reason = _grasp(spec["scene"], body, service, picture_dir, caption)
        selection = Selection(
            body=body,
            name=paper["name"],
            iri=iri,
            size=size_of[body],  # type: ignore[arg-type]
            operator=_local(best["operator"]) if best else None,
            similarity=best.get("similarity"),
            exact=best.get("exact"),
            service=service,
            paper_operator=paper["operator"],
            grasp_held=held,
            reason=reason,
        )
        selections.append(selection)
        say(
            f"  {selection.name:<12s} → {selection.operator} ({service}), "
            f"grasp {'held' if held else 'FAILED: ' + reason}"
        )
    t_grasp = time.perf_counter()
    bodies = [s.body for s in selections]
    labels = [s.name for s in selections]
    matrix = similarity_matrix(client, [iri_of[b] for b in bodies])
    written = None
    if heatmap is not None:
        written = plot_similarity_matrix(
            labels, matrix, heatmap, title=HEATMAP_TITLE, note=HEATMAP_NOTE
        )
    t_end = time.perf_counter()
    return Experiment1Result(
        selections,
        labels,
        matrix,
        written,
        t_end - t0,
        {"detect": t_detect - t0, "grasps": t_grasp - t_detect, "matrix": t_end - t_grasp},
    )


def _grasp(
    scene: str,
    body: str,
    service: str | None,
    pictures: Path | None = None,
    caption: Caption | None = None,
) -> tuple[bool, str]:
    """Execute ``service`` on ``body`` in a fresh scene: did the grasp hold? With
    ``pictures``, the grasp as it ended is written there, captioned."""
    if not service:
        return False, "no operator with a serviceName"
    with SimRobot(scene, epoch=EPOCH) as robot:
        z0 = float(robot.world.pose(body)[0][2])
        outcome = robot.execute(service, {"object": body})
        if not outcome.succeeded:
            held, reason = False, outcome.reason
        else:
            robot.world.step(HOLD_CHECK_STEPS)
            lifted = float(robot.world.pose(body)[0][2]) - z0
            if robot.state()["holds"] != body or lifted < 0.05:
                held = False
                reason = f"{body} not held after the lift ({lifted * 100:.1f} cm above start)"
            else:
                held = True
                reason = f"{outcome.reason}; held {HOLD_CHECK_STEPS * robot.world.dt:.1f} s on"
        if pictures is not None and caption is not None:
            pictures.mkdir(parents=True, exist_ok=True)
            name = f"{caption.step:02d}_{body}{'' if held else '_FAILED'}.png"
            done = replace(caption, succeeded=held, reason=reason)
            write_step_picture(pictures / name, capture(robot.world, [body]), done)
        return held, reason


def _local(iri: str) -> str:
    return iri.rsplit("#", 1)[-1].rsplit("/", 1)[-1]
