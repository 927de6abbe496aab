"""Fixtures of the bridge tests: one real server per module, a clean ABox per test, and
simulated robots (real pybullet) that are closed afterwards."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest

pytest.importorskip("pybullet")

from live_server import LiveServer, running_server

from artprof import Prolog
from artprof_bridge.demo import EPOCH, reset_server
from artprof_bridge.sim import SimRobot
from artprof_server.config import Settings


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    with running_server(Settings(query_time_limit=5.0)) as live:
        yield live


@pytest.fixture
def client(server: LiveServer) -> Iterator[Prolog]:
    """A client of a server with no plans and an empty ABox (TBox and rules loaded)."""
    with Prolog(server.url, timeout=30) as prolog:
        reset_server(prolog)
        yield prolog


@pytest.fixture
def make_robot() -> Iterator[Callable[[str], SimRobot]]:
    robots: list[SimRobot] = []

    def factory(scene: str) -> SimRobot:
        robot = SimRobot(scene, epoch=EPOCH)
        robots.append(robot)
        return robot

    yield factory
    for robot in robots:
        robot.close()
