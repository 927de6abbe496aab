"""pybullet simulation half of the robot bridge: scenes, world, primitives, camera.

Public API::

    from artprof_bridge.sim import SimRobot, World, PRIMITIVES, register, Outcome

    with SimRobot("scene1") as robot:
        detections = robot.perceive()              # Detection3DArray dict
        outcome = robot.execute("pick_top", {"object": "apple_1"})
"""

from .camera import RobotCamera
from .facade import SimRobot
from .primitives import PRIMITIVES, Outcome, execute, register
from .scene import SCENES_DIR, SceneError, load_scene
from .world import Entity, World

__all__ = [
    "PRIMITIVES",
    "SCENES_DIR",
    "Entity",
    "Outcome",
    "RobotCamera",
    "SceneError",
    "SimRobot",
    "World",
    "execute",
    "load_scene",
    "register",
]
