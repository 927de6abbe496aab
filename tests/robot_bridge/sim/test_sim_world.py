"""World: own physics clients, determinism, snapshot PNG, robot state."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from artprof_bridge.sim import SCENES_DIR, SceneError, SimRobot, World, load_scene
from artprof_server.perception.messages import parse_message
from artprof_server.perception.views import ViewGeometry


def _run_scene1(robot: SimRobot) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
    for name, request in [
        ("pick_top", {"object": "apple_1"}),
        ("navigate", {"object": "plate_1"}),
        ("put_down", {"object": "apple_1", "target": "plate_1"}),
    ]:
        assert robot.execute(name, request).succeeded, name
    world = robot.world
    poses = {eid: (tuple(world.pose(eid)[0]), world.pose(eid)[1]) for eid in world.entities}
    poses["__arm__"] = (tuple(world.robot.joint_positions()), ())
    poses["__base__"] = ((world.robot.x, world.robot.y, world.robot.yaw), ())
    return poses


def test_same_scene_same_trajectory_bit_for_bit(make_robot, timer) -> None:
    first = _run_scene1(make_robot("scene1"))
    timer.mark("run 1")
    second = _run_scene1(make_robot("scene1"))
    timer.mark("run 2")
    assert first == second  # exact float equality, not approximate


def test_each_world_owns_its_client() -> None:
    a = World.from_scene("scene1")
    b = World.from_scene("scene1")
    try:
        assert a.client != b.client
        a.step(10)
        assert a.steps == 130 and b.steps == 120  # 120 settling steps at build
        a.close()
        # b is untouched by a's disconnect
        assert p.getNumBodies(physicsClientId=b.client) > 5
        assert b.pose("apple_1")[0][2] > 0.7
    finally:
        a.close()
        b.close()


def test_snapshot_writes_a_png(make_robot, tmp_path: Path) -> None:
    robot = make_robot("scene1")
    out = robot.snapshot(tmp_path / "scene1.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert (width, height) == (640, 480)


def test_robot_state_shape(make_robot) -> None:
    robot = make_robot("scene3")
    state = robot.state()
    assert set(state["base"]) == {"x", "y", "yaw"}
    assert state["holds"] is None
    assert state["arm_reach"] == 0.75
    assert state["containers"]["box_1"]["is_open"] is False
    assert state["containers"]["drawer_1"]["is_open"] is False


def test_lookup_by_scene_id(make_robot) -> None:
    world = make_robot("scene4").world
    drawer = world.entity("drawer_1")
    assert drawer.parent == "cabinet_1" and drawer.link >= 0
    assert world.body_uid("drawer_1") == world.body_uid("cabinet_1")
    lo, hi = world.aabb("apple_1")
    assert np.allclose(hi - lo, 0.08, atol=1e-3)


# ------------------------------------------------------------------ world events


def _with_events(events: list[dict]) -> dict:
    scene = json.loads((SCENES_DIR / "scene4.json").read_text())
    scene["events"] = events
    return scene


def test_world_events_move_remove_open_and_close_at_their_time() -> None:
    scene = _with_events(
        [
            {
                "when": {"action": "navigate", "occurrence": 1},
                "kind": "move",
                "object": "apple_1",
                "position": [0.45, 0.1, 0.76],
            },
            {"when": {"step": 2}, "kind": "open", "object": "drawer_2"},
            {
                "when": {"action": "navigate", "object": "plate_1", "occurrence": 1},
                "kind": "remove",
                "object": "plate_1",
            },
            {"when": {"after_s": 0.0}, "kind": "close", "object": "drawer_2"},
        ]
    )
    with SimRobot(scene, epoch=0.0) as robot:
        world = robot.world
        # the timed one is due at once: drawer_2 was closed already; it stays closed
        assert world.is_open("drawer_2") is False
        assert [e["kind"] for e in world.event_log] == ["close"]
        moved = robot.execute("navigate", {"object": "box_1"})
        assert [e["kind"] for e in moved.details["world_events"]] == ["move"]
        apple = world.pose("apple_1")[0]
        assert abs(apple[0] - 0.45) < 0.02 and abs(apple[1] - 0.1) < 0.02
        assert apple[2] < 0.76  # it fell onto the table and rests there
        robot.execute("navigate", {"object": "table_1"})  # the second primitive
        assert world.is_open("drawer_2") is True
        gone = robot.execute("navigate", {"object": "plate_1"})
        assert [e["kind"] for e in gone.details["world_events"]] == ["remove"]
        assert "plate_1" not in world.entities
        assert "plate_1" not in {d["id"] for d in robot.perceive()["detections"]}
        # the robot stands where the plate was: its camera shows the place empty, in plain
        # sight of the frame's declared view (the server's negative evidence); a later
        # navigate to plate_1 drives to that place (tests/robot_bridge/test_beyond_e2e.py)
        frame = robot.perceive()
        assert "plate_1" not in {d["id"] for d in frame["detections"]}
        x, y, z = world.departed["plate_1"]
        view = ViewGeometry.of(parse_message(frame).view)  # type: ignore[arg-type]
        assert view.should_see(x, y, z - 0.01, 0.11)
        assert not robot.execute("put_down", {"object": "apple_1", "target": "plate_1"}).succeeded
        assert world.pending_events == []


def test_a_drawer_shut_by_a_world_event_carries_what_is_in_it() -> None:
    """Regression: the event used to reset the joint, leaving the apple where the open
    drawer had held it — outside the cabinet, falling. Pushed shut by hand, the apple
    rides back in with the drawer and is out of the camera's sight."""
    with SimRobot("drawer_closed", epoch=0.0) as robot:
        world = robot.world
        assert robot.execute("navigate", {"object": "drawer_1"}).succeeded
        opened = robot.execute("open_drawer", {"object": "drawer_1"})
        assert opened.succeeded and opened.details["world_events"][0]["kind"] == "close"
        assert world.is_open("drawer_1") is False
        x, y, z = world.pose("apple_1")[0]
        assert abs(x - 0.4) < 0.01 and abs(y - (-1.85)) < 0.01 and abs(z - 0.68) < 0.01
        assert "apple_1" not in {d["id"] for d in robot.perceive()["detections"]}
        assert robot.execute("open_drawer", {"object": "drawer_1"}).succeeded
        assert "apple_1" in {d["id"] for d in robot.perceive()["detections"]}


@pytest.mark.parametrize(
    ("event", "message"),
    [
        ({"kind": "explode", "object": "apple_1", "when": {"step": 1}}, "kind"),
        ({"kind": "move", "object": "nothing", "when": {"step": 1}}, "unknown body"),
        ({"kind": "move", "object": "apple_1", "when": {"step": 1}}, "position"),
        ({"kind": "close", "object": "drawer_1", "when": {"step": 1, "after_s": 2}}, "exactly one"),
    ],
)
def test_world_event_errors_name_the_field(event: dict, message: str) -> None:
    with pytest.raises(SceneError, match=message):
        load_scene(_with_events([event]))
