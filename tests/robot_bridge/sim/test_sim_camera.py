"""Simulated camera: Detection3DArray shape, occlusion, measured sizes, Experiment 1."""

from __future__ import annotations

import pytest

from artprof_server.perception.messages import parse_message
from artprof_server.perception.views import ViewGeometry

EXPERIMENT1 = {
    # id: (label, true size x, y, z in metres)
    "orange_1": ("orange", 0.08, 0.08, 0.08),
    "cup_1": ("cup", 0.06, 0.06, 0.15),
    "football_1": ("football", 0.20, 0.20, 0.20),
    "apple_1": ("apple", 0.08, 0.08, 0.08),
    "water_bottle_1": ("water bottle", 0.06, 0.06, 0.20),
    "watermelon_1": ("watermelon", 0.20, 0.20, 0.20),
}


def test_detection3darray_shape(make_robot) -> None:
    robot = make_robot("experiment1")
    msg = robot.perceive()
    assert msg["header"]["frame_id"] == "map"
    stamp = msg["header"]["stamp"]
    assert isinstance(stamp["sec"], int) and isinstance(stamp["nanosec"], int)
    assert stamp["sec"] == 1_700_000_000  # fixed epoch + 0.5 s of settling
    det = next(d for d in msg["detections"] if d["id"] == "apple_1")
    assert det["header"] == msg["header"]
    (result,) = det["results"]
    assert result["hypothesis"]["class_id"] == "apple"
    assert 0.0 <= result["hypothesis"]["score"] <= 1.0
    assert len(result["pose"]["covariance"]) == 36
    assert set(result["pose"]["pose"]["position"]) == {"x", "y", "z"}
    assert set(result["pose"]["pose"]["orientation"]) == {"x", "y", "z", "w"}
    assert set(det["bbox"]["center"]["position"]) == {"x", "y", "z"}
    assert set(det["bbox"]["size"]) == {"x", "y", "z"}
    # the view the frame covers (negative evidence): valid for the server, and the
    # detected apple is in plain sight of it
    view = parse_message(msg).view
    assert view is not None and view.depth is not None
    assert len(view.depth.ranges) == view.depth.rows * view.depth.cols
    centre = det["bbox"]["center"]["position"]
    assert ViewGeometry.of(view).should_see(centre["x"], centre["y"], centre["z"], 0.04)


def test_experiment1_detects_all_six_with_sizes_within_1cm(make_robot, capsys) -> None:
    robot = make_robot("experiment1")
    msg = robot.perceive()
    timing = robot.last_frame_timing
    by_id = {d["id"]: d for d in msg["detections"]}
    assert set(EXPERIMENT1) <= set(by_id)
    lines = []
    for eid, (label, *true_size) in EXPERIMENT1.items():
        det = by_id[eid]
        assert det["results"][0]["hypothesis"]["class_id"] == label
        size = det["bbox"]["size"]
        measured = [size["x"], size["y"], size["z"]]
        lines.append(f"{eid}: {[round(m, 3) for m in measured]} vs {true_size}")
        for m, t in zip(measured, true_size, strict=True):
            assert m == pytest.approx(t, abs=0.01), (eid, measured, true_size)
        centre = det["bbox"]["center"]["position"]
        true_pos = robot.world.pose(eid)[0]
        assert centre["x"] == pytest.approx(true_pos[0], abs=0.01)
        assert centre["y"] == pytest.approx(true_pos[1], abs=0.01)
        assert centre["z"] == pytest.approx(true_pos[2], abs=0.01)
        assert det["results"][0]["hypothesis"]["score"] > 0.5
    with capsys.disabled():
        print("\n[sizes] " + "; ".join(lines))
        print(
            f"[timing] frame: render {timing.render_s * 1000:.1f} ms, "
            f"conversion {timing.convert_s * 1000:.1f} ms"
        )


def test_floor_robot_and_unlabelled_bodies_are_not_reported(make_robot) -> None:
    robot = make_robot("experiment1")
    ids = {d["id"] for d in robot.perceive()["detections"]}
    assert ids <= set(robot.world.entities)
    labelled = {eid for eid, e in robot.world.entities.items() if e.label}
    assert ids <= labelled


def test_far_furniture_seen_when_facing_it(make_robot) -> None:
    robot = make_robot("scene1")
    ids = {d["id"] for d in robot.perceive()["detections"]}
    assert "apple_1" in ids and "table_1" in ids
    assert "plate_1" not in ids  # behind the robot's left shoulder
    robot.execute("navigate", {"object": "plate_1"})
    ids = {d["id"] for d in robot.perceive()["detections"]}
    assert {"plate_1", "table_2", "box_1"} <= ids


@pytest.mark.parametrize(
    ("service", "objects"),
    [
        ("pick_top", ["orange_1", "apple_1"]),
        ("pick_side", ["cup_1", "water_bottle_1"]),
        ("pick_wide", ["football_1", "watermelon_1"]),
    ],
)
def test_experiment1_operators_really_hold_their_objects(
    make_robot, timer, service, objects
) -> None:
    robot = make_robot("experiment1")
    world = robot.world
    for eid in objects:
        z0 = world.pose(eid)[0][2]
        outcome = robot.execute(service, {"object": eid})
        timer.mark(f"{service} {eid}")
        assert outcome.succeeded, outcome.reason
        assert world.pose(eid)[0][2] - z0 > 0.1
        assert robot.state()["holds"] == eid
        # Carry it: the object stays in the gripper through a transfer to the table centre.
        put = robot.execute("put_down", {"object": eid, "target": "table_1"})
        timer.mark(f"put_down {eid}")
        assert put.succeeded, put.reason
        assert robot.state()["holds"] is None
        # Leave the spot in front free for the next object.
        assert world.contacts(eid, "table_1")
        world.entities[eid]  # still a scene body
        _clear_spot(world, eid)


def _clear_spot(world, eid: str) -> None:
    """Teleport a placed object off to the side (test bookkeeping, not robot behaviour)."""
    import pybullet as p

    pos, orn = world.pose(eid)
    p.resetBasePositionAndOrientation(
        world.entities[eid].uid, [pos[0] + 0.15, 0.0, pos[2]], orn, physicsClientId=world.client
    )
    world.step(60)


@pytest.mark.parametrize("service", ["pick_top", "pick_side"])
def test_wrong_operator_for_a_large_sphere_fails(make_robot, service) -> None:
    outcome = make_robot("experiment1").execute(service, {"object": "football_1"})
    assert not outcome.succeeded
    assert "0.20 m across" in outcome.reason


def test_wide_grasp_cannot_close_on_a_small_fruit(make_robot) -> None:
    outcome = make_robot("experiment1").execute("pick_wide", {"object": "apple_1"})
    assert not outcome.succeeded and "closes to" in outcome.reason
