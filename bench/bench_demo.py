"""Benchmark: ``artprof demo`` end to end, its parts, and the simulated camera.

* ``artprof demo`` run as a subprocess (it starts its own server on the in-memory
  store): the whole wall time of the process, and the times the demo prints for the
  server start, Experiment 1 and each scene;
* the robot's camera (``SimRobot.perceive()``: TinyRenderer segmentation + depth, then
  measuring each labelled body): the frame time in each scene, split into render and
  conversion.

Run: ``.venv/bin/python bench/bench_demo.py [--runs N] [--frames N]``. Prints medians
(and min/max over the runs). Not a test.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import print_table

from artprof_bridge.sim import SimRobot

TIME_LINE = re.compile(r"^(server start|experiment 1|scene\d+|total)\s+([0-9.]+) s$")
SCENES = ["experiment1", "scene1", "scene2", "scene3", "scene4"]


def run_demo_once(out: Path) -> tuple[float, dict[str, float]]:
    t0 = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "artprof.cli", "demo", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    wall = time.perf_counter() - t0
    if result.returncode != 0:
        raise SystemExit(
            f"artprof demo failed ({result.returncode}):\n{result.stdout}\n{result.stderr}"
        )
    parts = {}
    for line in result.stdout.splitlines():
        match = TIME_LINE.match(line.strip())
        if match:
            parts[match.group(1)] = float(match.group(2))
    return wall, parts


def camera_frames(scene: str, frames: int) -> tuple[list[float], list[float], list[float]]:
    with SimRobot(scene, epoch=1_700_000_000.0) as robot:
        robot.perceive()  # warm-up: the first frame builds the renderer's caches
        render, convert, total = [], [], []
        for _ in range(frames):
            robot.perceive()
            timing = robot.last_frame_timing
            assert timing is not None
            render.append(timing.render_s)
            convert.append(timing.convert_s)
            total.append(timing.total_s)
    return render, convert, total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="demo runs (default 3)")
    parser.add_argument("--frames", type=int, default=15, help="camera frames per scene")
    args = parser.parse_args()

    walls: list[float] = []
    parts: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            wall, found = run_demo_once(Path(tmp) / f"run{i}")
            walls.append(wall)
            for name, value in found.items():
                parts.setdefault(name, []).append(value)
            print(f"run {i + 1}/{args.runs}: {wall:.2f} s", file=sys.stderr)

    rows: list[list[object]] = [
        ["artprof demo (process)", statistics.median(walls), min(walls), max(walls)]
    ]
    for name in ("server start", "experiment 1", "scene1", "scene2", "scene3", "scene4", "total"):
        values = parts.get(name, [])
        if values:
            rows.append(
                [f"  {name} (as printed)", statistics.median(values), min(values), max(values)]
            )
    print_table(f"artprof demo, {args.runs} runs (seconds)", ["part", "median", "min", "max"], rows)

    cam_rows: list[list[object]] = []
    all_total: list[float] = []
    for scene in SCENES:
        render, convert, total = camera_frames(scene, args.frames)
        all_total.extend(total)
        cam_rows.append(
            [
                scene,
                statistics.median(render) * 1000,
                statistics.median(convert) * 1000,
                statistics.median(total) * 1000,
            ]
        )
    cam_rows.append(["all scenes", "", "", statistics.median(all_total) * 1000])
    print_table(
        f"simulated camera frame, median of {args.frames} frames (ms)",
        ["scene", "render", "convert", "frame"],
        cam_rows,
    )


if __name__ == "__main__":
    main()
