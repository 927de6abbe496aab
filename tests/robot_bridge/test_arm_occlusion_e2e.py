"""The robot's own arm in front of an object is not negative evidence, for real: pybullet
renders the frame, the camera declares the cells its own body covers (``view.depth.own``)
and a real server (uvicorn on 127.0.0.1) ingests it over HTTP."""

from __future__ import annotations

import json
from typing import Any

import pytest

from artprof import Prolog
from artprof_bridge.demo import EPOCH
from artprof_bridge.sim import SCENES_DIR, SimRobot

ABSENT_PLATE = "rdf(P, artprof:trackingId, literal(plate_1)), absent(P)"
PLATE_AT = (-0.6, 2.0, 0.71)
HIDING_POSTURE = [-0.2363, 0.3782, 0.3609, -1.7166, -1.4804, 1.9829, -2.5942]


def _ids(frame: dict[str, Any]) -> set[str]:
    return {d["id"] for d in frame["detections"]}


def test_the_arm_over_the_plate_is_not_the_plate_gone(client: Prolog) -> None:
    """Scene 1, the robot at the plate, its arm in front of the plate: the plate shows no
    pixel. Before, the view counted the plate in plain sight there (the square around the
    plate's largest extent reached cells that show the table beside it, and the arm there
    is nearer than the plate by less than the plate's radius + 5 cm), so the plate was
    recorded absent. Taken away later, with
    the arm out of the way, its place seen empty is negative evidence as before."""
    scene = json.loads((SCENES_DIR / "scene1.json").read_text(encoding="utf-8"))
    scene["events"] = [
        {"when": {"action": "navigate", "occurrence": 2}, "kind": "remove", "object": "plate_1"}
    ]
    with SimRobot(scene, epoch=EPOCH) as robot:
        assert robot.execute("navigate", {"object": "plate_1"}).succeeded
        seen = robot.perceive()
        assert "plate_1" in _ids(seen)
        client.post_detections(seen)
        # An arm posture with the tool 80 % of the way along the camera's ray to the
        # plate and 10 cm to its side, the wrist in front of the plate (the joint angles
        # a search by move_tcp left there; IK from the rest posture finds another).
        arm = robot.world.robot
        assert arm.settle_arm(HIDING_POSTURE, max_steps=1500, tol=0.005)
        assert robot.world.pose("plate_1")[0] == pytest.approx(PLATE_AT, abs=0.005)  # untouched
        hidden = robot.perceive()
        assert "plate_1" not in _ids(hidden)  # the arm hides it
        assert hidden["view"]["depth"]["own"]  # and the camera says where its arm is
        client.post_detections(hidden)
        assert client.all_solutions(ABSENT_PLATE) == []
        # someone takes the plate away; the robot looks again with its arm at home
        arm.go_home()
        moved = robot.execute("navigate", {"object": "plate_1"})
        assert moved.details["world_events"][0]["kind"] == "remove"
        empty = robot.perceive()
        assert "plate_1" not in _ids(empty)
        client.post_detections(empty)
        assert len(client.all_solutions(ABSENT_PLATE)) == 1
