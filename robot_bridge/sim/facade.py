"""``SimRobot``: the small surface the bridge's HTTP loop talks to.

The loop (not part of the simulation) will, per cycle: ``perceive()`` and POST the
Detection3DArray to the server, POST ``state()`` as the robot individual, ask the planner
for the next operator and ``execute(serviceName, request)`` it, reporting the Outcome.
Knowledge-base individuals map back to scene bodies through the tracking id: the
detection ``id`` *is* the scene body id, and requests name bodies by that id.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .camera import FrameTiming, RobotCamera
from .primitives import PRIMITIVES, Outcome, execute
from .world import World


class SimRobot:
    """A scene, its robot and its camera behind perceive / state / execute."""

    def __init__(
        self, scene: str | Path | dict[str, Any], seed: int = 0, epoch: float | None = None
    ) -> None:
        self.world = World.from_scene(scene, seed=seed, epoch=epoch)
        self.camera = RobotCamera(self.world, self.world.scene["robot"]["camera"])
        self.last_action_s: float | None = None

    @property
    def primitives(self) -> list[str]:
        """Service names this robot can execute (the keys of ``PRIMITIVES``)."""
        return sorted(PRIMITIVES)

    def perceive(self) -> dict[str, Any]:
        """One camera frame as a ``vision_msgs/Detection3DArray``-shaped dict."""
        return self.camera.detect()

    @property
    def last_frame_timing(self) -> FrameTiming | None:
        return self.camera.last_timing

    def state(self) -> dict[str, Any]:
        """Base pose, held body id (``holds``), arm reach, container open states."""
        return self.world.robot_state()

    def execute(self, service_name: str, request: dict[str, Any]) -> Outcome:
        """Run the primitive registered under ``service_name`` with ``request``."""
        t0 = time.perf_counter()
        outcome = execute(self.world, service_name, request)
        self.last_action_s = time.perf_counter() - t0
        return outcome

    def snapshot(self, path: str | Path) -> Path:
        """PNG from the scene's fixed viewer camera."""
        return self.world.snapshot(path)

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> SimRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
