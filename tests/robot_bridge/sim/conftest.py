"""Fixtures for the simulation tests: real pybullet, one DIRECT client per robot."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest

pytest.importorskip("pybullet")

from artprof_bridge.sim import SimRobot


@pytest.fixture
def make_robot() -> Iterator[Callable[[str], SimRobot]]:
    """Factory for SimRobots that are closed after the test (fixed epoch: reproducible)."""
    robots: list[SimRobot] = []

    def factory(scene: str) -> SimRobot:
        robot = SimRobot(scene, epoch=1_700_000_000.0)
        robots.append(robot)
        return robot

    yield factory
    for robot in robots:
        robot.close()


class Timer:
    """Collects wall-clock times of named steps and prints them (never asserted)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.t0 = time.perf_counter()
        self.marks: list[tuple[str, float]] = []
        self._last = self.t0

    def mark(self, name: str) -> None:
        now = time.perf_counter()
        self.marks.append((name, now - self._last))
        self._last = now

    def report(self) -> None:
        total = time.perf_counter() - self.t0
        steps = ", ".join(f"{n} {t * 1000:.0f} ms" for n, t in self.marks)
        print(f"\n[timing] {self.label}: total {total * 1000:.0f} ms ({steps})")


@pytest.fixture
def timer(request: pytest.FixtureRequest) -> Iterator[Timer]:
    t = Timer(request.node.name)
    yield t
    t.report()
