"""Primitive actions against real physics: success and failure come from the simulation."""

from __future__ import annotations

import numpy as np
import pytest

from artprof_bridge.sim import PRIMITIVES, Outcome, register


def test_registry_has_the_contract_service_names() -> None:
    assert {
        "navigate",
        "pick_top",
        "pick_side",
        "pick_wide",
        "put_down",
        "open_box_lid",
        "open_drawer",
        "close_drawer",
    } <= set(PRIMITIVES)


def test_pick_top_lifts_the_apple(make_robot, timer) -> None:
    robot = make_robot("scene1")
    world = robot.world
    z0 = world.pose("apple_1")[0][2]
    outcome = robot.execute("pick_top", {"object": "apple_1"})
    timer.mark("pick_top")
    assert outcome.succeeded, outcome.reason
    assert world.pose("apple_1")[0][2] - z0 > 0.1
    assert robot.state()["holds"] == "apple_1"
    # It moves with the gripper: raise the tool and the apple follows.
    tcp, orn = world.robot.tcp_pose()
    offset = world.pose("apple_1")[0] - tcp
    world.robot.move_tcp_linear(tcp + np.array([0.0, 0.0, 0.1]), orn)
    assert np.allclose(world.pose("apple_1")[0] - world.robot.tcp_pose()[0], offset, atol=0.01)


def test_pick_out_of_reach_fails_with_distance(make_robot) -> None:
    robot = make_robot("scene1")
    z0 = robot.world.pose("plate_1")[0][2]
    outcome = robot.execute("pick_top", {"object": "plate_1"})
    assert not outcome.succeeded
    assert "plate_1 is" in outcome.reason and "m away, reach 0.75 m" in outcome.reason
    assert outcome.details["distance"] > 1.5
    assert robot.world.pose("plate_1")[0][2] == pytest.approx(z0, abs=1e-4)


def test_scene2_first_pick_slips_second_holds(make_robot, timer) -> None:
    robot = make_robot("scene2")
    world = robot.world
    start = world.pose("apple_1")[0]
    first = robot.execute("pick_top", {"object": "apple_1"})
    timer.mark("pick 1 (slip)")
    assert not first.succeeded
    assert first.details["fault"] == "slip"
    assert "not in the gripper" in first.reason
    assert robot.state()["holds"] is None
    # It really fell: back on the table top, close to where it was.
    fallen = world.pose("apple_1")[0]
    assert fallen[2] == pytest.approx(start[2], abs=0.005)
    assert np.linalg.norm(fallen[:2] - start[:2]) < 0.1
    assert world.contacts("apple_1", "table_1")
    second = robot.execute("pick_top", {"object": "apple_1"})
    timer.mark("pick 2")
    assert second.succeeded, second.reason
    assert robot.state()["holds"] == "apple_1"


def test_navigate_then_put_down_on_plate(make_robot, timer) -> None:
    robot = make_robot("scene1")
    world = robot.world
    assert robot.execute("pick_top", {"object": "apple_1"}).succeeded
    timer.mark("pick")
    nav = robot.execute("navigate", {"object": "plate_1"})
    timer.mark("navigate")
    assert nav.succeeded, nav.reason
    assert nav.details["distance"] <= 0.75
    assert robot.state()["holds"] == "apple_1"  # carried along
    put = robot.execute("put_down", {"object": "apple_1", "target": "plate_1"})
    timer.mark("put_down")
    assert put.succeeded, put.reason
    assert put.details["relation"] == "on"
    apple, plate = world.pose("apple_1")[0], world.pose("plate_1")[0]
    assert np.linalg.norm(apple[:2] - plate[:2]) < 0.11  # within the plate's radius
    assert apple[2] > plate[2]
    assert world.contacts("apple_1", "plate_1")
    assert np.linalg.norm(world.velocity("apple_1")[0]) < 0.01
    assert robot.state()["holds"] is None


def test_put_down_with_empty_gripper_fails(make_robot) -> None:
    outcome = make_robot("scene1").execute("put_down", {"target": "plate_1"})
    assert not outcome.succeeded and "empty" in outcome.reason


def test_pick_in_closed_box_is_blocked_by_the_lid(make_robot) -> None:
    robot = make_robot("scene3")
    assert robot.execute("navigate", {"object": "box_1"}).succeeded
    outcome = robot.execute("pick_top", {"object": "apple_1"})
    assert not outcome.succeeded
    assert "box_1 (lid) blocks the approach" in outcome.reason
    assert outcome.details["blocked_by"] == "box_1"


def _visible(robot) -> set[str]:
    return {d["id"] for d in robot.perceive()["detections"]}


def test_open_box_lid_reveals_the_apple(make_robot, timer) -> None:
    robot = make_robot("scene3")
    assert "apple_1" not in _visible(robot)
    assert robot.execute("navigate", {"object": "box_1"}).succeeded
    timer.mark("navigate")
    assert "box_1" in _visible(robot)
    assert "apple_1" not in _visible(robot)  # occluded by the closed lid
    outcome = robot.execute("open_box_lid", {"object": "box_1"})
    timer.mark("open_box_lid")
    assert outcome.succeeded, outcome.reason
    assert robot.world.joint_position("box_1") > 1.2
    assert robot.state()["containers"]["box_1"]["is_open"] is True
    assert "apple_1" in _visible(robot)
    pick = robot.execute("pick_top", {"object": "apple_1"})
    timer.mark("pick from box")
    assert pick.succeeded, pick.reason


def test_open_drawer_reveals_the_apple(make_robot, timer) -> None:
    robot = make_robot("scene4")
    assert "apple_1" not in _visible(robot)
    far = robot.execute("pick_top", {"object": "apple_1"})
    assert not far.succeeded and "m away" in far.reason
    assert robot.execute("navigate", {"object": "drawer_1"}).succeeded
    timer.mark("navigate")
    assert "apple_1" not in _visible(robot)  # inside the closed drawer
    outcome = robot.execute("open_drawer", {"object": "drawer_1"})
    timer.mark("open_drawer")
    assert outcome.succeeded, outcome.reason
    assert robot.world.joint_position("drawer_1") > 0.12
    assert "apple_1" in _visible(robot)
    assert robot.execute("pick_top", {"object": "apple_1"}).succeeded
    timer.mark("pick from drawer")
    assert robot.execute("navigate", {"object": "plate_1"}).succeeded
    put = robot.execute("put_down", {"object": "apple_1", "target": "plate_1"})
    timer.mark("to plate")
    assert put.succeeded, put.reason


def test_open_box_lid_on_a_drawer_is_refused(make_robot) -> None:
    outcome = make_robot("scene4").execute("open_box_lid", {"object": "drawer_1"})
    assert not outcome.succeeded and "no hinged lid" in outcome.reason


def test_unknown_primitive_and_unknown_body(make_robot) -> None:
    robot = make_robot("scene1")
    assert not robot.execute("teleport", {"object": "apple_1"}).succeeded
    outcome = robot.execute("pick_top", {"object": "banana_9"})
    assert not outcome.succeeded and "banana_9" in outcome.reason


def test_registering_a_new_primitive(make_robot) -> None:
    @register("wait")
    def wait(world, request):
        world.step(int(request.get("steps", 10)))
        return Outcome(True, "waited", {})

    try:
        robot = make_robot("scene1")
        steps = robot.world.steps
        outcome = robot.execute("wait", {"steps": 24})
        assert outcome.succeeded and robot.world.steps == steps + 24
        assert outcome.details["sim_steps"] == 24
    finally:
        del PRIMITIVES["wait"]


def test_close_drawer_pushes_an_open_drawer_shut(make_robot) -> None:
    robot = make_robot("lower_drawer")
    world = robot.world
    assert robot.execute("navigate", {"object": "drawer_1"}).succeeded
    assert robot.execute("open_drawer", {"object": "drawer_1"}).succeeded
    assert world.is_open("drawer_1")
    closed = robot.execute("close_drawer", {"object": "drawer_1"})
    assert closed.succeeded, closed.reason
    assert world.is_open("drawer_1") is False  # decided from the joint, not a flag
    assert abs(world.joint_position("drawer_1") or 0.0) < 0.05
    again = robot.execute("close_drawer", {"object": "drawer_1"})
    assert again.succeeded and "already closed" in again.reason


def test_the_open_upper_drawer_blocks_the_lower_one(make_robot) -> None:
    """The physics behind artprof:openDrawerHidesLowerDrawers: with drawer_1 open, the
    arm cannot get at drawer_2's handle, and the apple inside drawer_2 is not seen."""
    robot = make_robot("lower_drawer")
    assert robot.execute("navigate", {"object": "drawer_1"}).succeeded
    assert robot.execute("open_drawer", {"object": "drawer_1"}).succeeded
    blocked = robot.execute("open_drawer", {"object": "drawer_2"})
    assert not blocked.succeeded and "cannot reach drawer_2's handle" in blocked.reason
    assert robot.execute("close_drawer", {"object": "drawer_1"}).succeeded
    assert robot.execute("open_drawer", {"object": "drawer_2"}).succeeded
    seen = {d["id"] for d in robot.perceive()["detections"]}
    assert "apple_1" in seen


def test_close_drawer_on_a_box_is_refused(make_robot) -> None:
    robot = make_robot("scene3")
    refused = robot.execute("close_drawer", {"object": "box_1"})
    assert not refused.succeeded and "has no drawer to close" in refused.reason


def test_failure_reasons_never_say_minus_zero_centimetres() -> None:
    # "it rose -0.0 cm" read in a failed grasp's caption (an apple that sank 0.1 mm)
    from artprof_bridge.sim.primitives import _cm

    assert [_cm(-0.0001), _cm(0.0), _cm(0.15), _cm(-0.02)] == ["0.0", "0.0", "15.0", "-2.0"]
