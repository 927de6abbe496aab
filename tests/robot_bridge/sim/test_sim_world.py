"""World: own physics clients, determinism, snapshot PNG, robot state."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pybullet as p

from artprof_bridge.sim import SimRobot, World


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
