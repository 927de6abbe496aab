"""Whole-scene runs, with timings printed (never asserted: the machine is shared)."""

from __future__ import annotations

import time

import pytest

PLANS = {
    "scene1": [
        ("pick_top", {"object": "apple_1"}),
        ("navigate", {"object": "plate_1"}),
        ("put_down", {"object": "apple_1", "target": "plate_1"}),
    ],
    "scene2": [
        ("pick_top", {"object": "apple_1"}),
        ("pick_top", {"object": "apple_1"}),
        ("navigate", {"object": "plate_1"}),
        ("put_down", {"object": "apple_1", "target": "plate_1"}),
    ],
    "scene3": [
        ("navigate", {"object": "box_1"}),
        ("open_box_lid", {"object": "box_1"}),
        ("pick_top", {"object": "apple_1"}),
        ("navigate", {"object": "plate_1"}),
        ("put_down", {"object": "apple_1", "target": "plate_1"}),
    ],
    "scene4": [
        ("navigate", {"object": "box_1"}),
        ("open_box_lid", {"object": "box_1"}),
        ("navigate", {"object": "drawer_1"}),
        ("open_drawer", {"object": "drawer_1"}),
        ("pick_top", {"object": "apple_1"}),
        ("navigate", {"object": "plate_1"}),
        ("put_down", {"object": "apple_1", "target": "plate_1"}),
    ],
}
EXPECTED_FAILURES = {("scene2", 0)}  # the scripted slip


@pytest.mark.parametrize("scene", sorted(PLANS))
def test_whole_scene_runs(make_robot, capsys, scene: str) -> None:
    t0 = time.perf_counter()
    robot = make_robot(scene)
    build = time.perf_counter() - t0
    frames = []
    actions = []
    for i, (service, request) in enumerate(PLANS[scene]):
        robot.perceive()
        frames.append(robot.last_frame_timing.total_s)
        outcome = robot.execute(service, request)
        actions.append(f"{service} {robot.last_action_s * 1000:.0f} ms")
        assert outcome.succeeded == ((scene, i) not in EXPECTED_FAILURES), outcome.reason
    apple = robot.world.pose("apple_1")[0]
    plate = robot.world.pose("plate_1")[0]
    assert abs(apple[0] - plate[0]) < 0.11 and abs(apple[1] - plate[1]) < 0.11
    total = time.perf_counter() - t0
    with capsys.disabled():
        print(
            f"\n[timing] {scene}: total {total:.2f} s (build {build * 1000:.0f} ms; "
            f"{', '.join(actions)}; {len(frames)} frames, mean "
            f"{sum(frames) / len(frames) * 1000:.0f} ms/frame; "
            f"sim time {robot.world.sim_time:.1f} s)"
        )
