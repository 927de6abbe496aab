"""The simulated mobile manipulator (stand-in for the KUKA YouBot).

A kinematic planar base (a static box teleported along interpolated poses, so it never
gets pushed around by contacts) carries a KUKA iiwa arm from ``pybullet_data``. The arm is
dynamic: its joints are driven by position motors towards targets from pybullet's
``calculateInverseKinematics``, so it really pushes what it touches. Grasping is a fixed
constraint between the last link and the object — the physics then decides whether the
object comes along.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pybullet as p
import pybullet_data

from .geometry import Quat, Vec3, Vector, matrix_from_quat, slerp, wrap_angle, yaw_quat

if TYPE_CHECKING:
    from .world import World

ARM_URDF = "kuka_iiwa/model.urdf"
EE_LINK = 6
N_ARM_JOINTS = 7
# Distance from the last link's frame to the point where the gripper holds things: the
# link's collision geometry ends ~4.8 cm past its frame, so 5 cm is just beyond the flange.
TCP_OFFSET = 0.05
ARM_FORCE = 400.0
ARM_MAX_VELOCITY = 2.0
GRASP_FORCE = 400.0
# Upright, compact posture: the arm stays behind the camera and above table tops.
HOME_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
# Null-space rest posture for IK: elbow up, wrist bent down, like a manipulator at a table.
REST_POSE = (0.0, 0.5, 0.0, -1.6, 0.0, 1.0, 0.0)


class MobileManipulator:
    """Kinematic base + IK-driven iiwa arm + constraint gripper inside one ``World``."""

    def __init__(self, world: World, spec: dict[str, Any]) -> None:
        self.world = world
        self.spec = spec
        self.cid = world.client
        self.arm_reach: float = spec["arm_reach"]
        self.base_size = [float(v) for v in spec["base_size"]]
        self.arm_mount = (float(spec["arm_mount"][0]), float(spec["arm_mount"][1]))
        self.gripper_opening: float = float(spec["gripper_opening"])
        self.wide_opening: float = float(spec["wide_opening"])
        half = [s / 2 for s in self.base_size]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=[0.95, 0.6, 0.1, 1], physicsClientId=self.cid
        )
        self.base_uid = p.createMultiBody(0.0, col, vis, physicsClientId=self.cid)
        self.arm_uid = p.loadURDF(
            f"{pybullet_data.getDataPath()}/{ARM_URDF}",
            useFixedBase=True,
            physicsClientId=self.cid,
        )
        self._arm_inertial = np.array(
            p.getDynamicsInfo(self.arm_uid, -1, physicsClientId=self.cid)[3]
        )
        info = [p.getJointInfo(self.arm_uid, j, physicsClientId=self.cid) for j in range(7)]
        self.lower = [i[8] for i in info]
        self.upper = [i[9] for i in info]
        self.ranges = [u - lo for lo, u in zip(self.lower, self.upper, strict=True)]
        # The arm sits on the base box; their contact is not interesting (and the box is
        # kinematic), so leave it out of the collision pipeline.
        for link in range(-1, N_ARM_JOINTS):
            p.setCollisionFilterPair(
                self.base_uid, self.arm_uid, -1, link, 0, physicsClientId=self.cid
            )
        pose = spec["base_pose"]
        self.x, self.y, self.yaw = pose["x"], pose["y"], pose["yaw"]
        self._place_base()
        for j, q in enumerate(HOME_POSE):
            p.resetJointState(self.arm_uid, j, q, physicsClientId=self.cid)
        self._command(HOME_POSE)
        self.held: str | None = None
        self._grasp_constraint: int | None = None
        self._held_uid: int | None = None
        self.grasp_mode: str | None = None

    # ------------------------------------------------------------------ base
    def _place_base(self) -> None:
        h = self.base_size[2]
        orn = yaw_quat(self.yaw)
        p.resetBasePositionAndOrientation(
            self.base_uid, [self.x, self.y, h / 2], orn, physicsClientId=self.cid
        )
        sx, sy = self.shoulder_xy()
        # pybullet places a base by its centre of mass; the URDF frame of the iiwa's base
        # (where the joint chain starts) is offset from it by the inertial origin.
        com = np.array([sx, sy, h]) + matrix_from_quat(orn) @ self._arm_inertial
        p.resetBasePositionAndOrientation(self.arm_uid, com.tolist(), orn, physicsClientId=self.cid)

    def shoulder_xy(
        self, x: float | None = None, y: float | None = None, yaw: float | None = None
    ) -> tuple[float, float]:
        """World xy of the arm's vertical first axis for the current (or a given) base pose."""
        x = self.x if x is None else x
        y = self.y if y is None else y
        yaw = self.yaw if yaw is None else yaw
        mx, my = self.arm_mount
        c, s = math.cos(yaw), math.sin(yaw)
        return (x + c * mx - s * my, y + s * mx + c * my)

    def drive_base(
        self,
        waypoints: Sequence[tuple[float, float, float]],
        step_len: float = 0.006,
        step_turn: float = math.radians(2.0),
    ) -> None:
        """Move the kinematic base through planar poses, a small increment per physics step.

        Small increments keep the held object (dragged by its constraint) and the arm's
        motors well-behaved; physics steps in between let everything else react.
        """
        for tx, ty, tyaw in waypoints:
            dist = math.hypot(tx - self.x, ty - self.y)
            dyaw = wrap_angle(tyaw - self.yaw)
            n = max(1, math.ceil(dist / step_len), math.ceil(abs(dyaw) / step_turn))
            x0, y0, yaw0 = self.x, self.y, self.yaw
            for i in range(1, n + 1):
                f = i / n
                self.x, self.y = x0 + (tx - x0) * f, y0 + (ty - y0) * f
                self.yaw = wrap_angle(yaw0 + dyaw * f)
                self._place_base()
                self.world.step()

    # ------------------------------------------------------------------- arm
    def joint_positions(self) -> list[float]:
        states = p.getJointStates(self.arm_uid, list(range(N_ARM_JOINTS)), physicsClientId=self.cid)
        return [s[0] for s in states]

    def _command(self, q: Sequence[float], max_velocity: float = ARM_MAX_VELOCITY) -> None:
        for j in range(N_ARM_JOINTS):
            p.setJointMotorControl2(
                self.arm_uid,
                j,
                p.POSITION_CONTROL,
                targetPosition=q[j],
                force=ARM_FORCE,
                maxVelocity=max_velocity,
                physicsClientId=self.cid,
            )

    def tcp_pose(self) -> tuple[np.ndarray, Quat]:
        """World position of the tool centre point and the orientation of the last link."""
        ls = p.getLinkState(
            self.arm_uid, EE_LINK, computeForwardKinematics=True, physicsClientId=self.cid
        )
        pos, orn = np.array(ls[4]), ls[5]
        return pos + matrix_from_quat(orn)[:, 2] * TCP_OFFSET, orn

    def solve_ik(
        self,
        tcp: Vector,
        orn: Quat,
        iterations: int = 6,
        seed: Sequence[float] | None = None,
    ) -> list[float]:
        """Joint targets putting the TCP at ``tcp`` with the tool oriented as ``orn``.

        pybullet's IK is one damped-least-squares solve from the current posture and is
        often centimetres (or a flipped wrist roll) off for a 7-DoF arm; re-seeding it from
        its own answer converges. The joints are moved only for the forward kinematics of
        each iterate and restored exactly afterwards (no physics step happens meanwhile).
        ``seed`` starts the search from another posture than the current one.
        """
        link_pos = np.asarray(tcp, dtype=float) - matrix_from_quat(orn)[:, 2] * TCP_OFFSET
        target_rot = matrix_from_quat(orn)
        joints = list(range(N_ARM_JOINTS))
        saved = p.getJointStates(self.arm_uid, joints, physicsClientId=self.cid)
        best_q, best_err = [s[0] for s in saved], math.inf
        try:
            if seed is not None:
                for j in joints:
                    p.resetJointState(self.arm_uid, j, seed[j], physicsClientId=self.cid)
            for i in range(iterations):
                # The first solve uses the null space (limits + rest posture) to pick a tidy
                # elbow-up posture; the plain solves after it only polish that posture
                # (the null-space variant stalls centimetres short).
                nullspace = (
                    {
                        "lowerLimits": self.lower,
                        "upperLimits": self.upper,
                        "jointRanges": self.ranges,
                        "restPoses": list(REST_POSE),
                    }
                    if i == 0
                    else {}
                )
                q = p.calculateInverseKinematics(
                    self.arm_uid,
                    EE_LINK,
                    link_pos.tolist(),
                    list(orn),
                    **nullspace,
                    maxNumIterations=100,
                    residualThreshold=1e-6,
                    physicsClientId=self.cid,
                )
                q = [
                    min(max(v, lo), hi) for v, lo, hi in zip(q, self.lower, self.upper, strict=True)
                ]
                for j in joints:
                    p.resetJointState(self.arm_uid, j, q[j], physicsClientId=self.cid)
                ls = p.getLinkState(
                    self.arm_uid, EE_LINK, computeForwardKinematics=True, physicsClientId=self.cid
                )
                pos_err = float(np.linalg.norm(np.asarray(ls[4]) - link_pos))
                rot_err = float(np.linalg.norm(matrix_from_quat(ls[5]) - target_rot))
                err = pos_err + 0.1 * rot_err  # 0.1 m per unit of rotation-matrix error
                if err < best_err:
                    best_q, best_err = list(q), err
                if pos_err < 5e-4 and rot_err < 1e-2:
                    break
        finally:
            for j, state in zip(joints, saved, strict=True):
                p.resetJointState(self.arm_uid, j, state[0], state[1], physicsClientId=self.cid)
        return best_q

    def settle_arm(
        self,
        q: Sequence[float],
        max_steps: int = 480,
        tol: float = 0.004,
        on_step: Callable[[], None] | None = None,
    ) -> bool:
        """Command joint targets and step until the joints get there (or time runs out)."""
        self._command(q)
        for _ in range(max_steps):
            self.world.step()
            if on_step:
                on_step()
            err = max(abs(a - b) for a, b in zip(self.joint_positions(), q, strict=True))
            if err < tol:
                return True
        return False

    def reach_seed(self, tcp: Vector) -> list[float]:
        """The rest posture turned towards ``tcp``: an elbow-up IK start for big moves."""
        sx, sy = self.shoulder_xy()
        bearing = wrap_angle(math.atan2(tcp[1] - sy, tcp[0] - sx) - self.yaw)
        return [bearing, *REST_POSE[1:]]

    def move_tcp(self, tcp: Vector, orn: Quat, max_steps: int = 600) -> float:
        """Move (joint-interpolated) to a TCP pose; returns the remaining position error (m).

        The IK starts from the rest posture turned towards the goal, not from wherever
        the arm is, so the solution keeps the elbow up, away from the table.
        """
        self.settle_arm(self.solve_ik(tcp, orn, seed=self.reach_seed(tcp)), max_steps=max_steps)
        # A second IK pass from the reached posture removes most of the single-shot IK error.
        self.settle_arm(self.solve_ik(tcp, orn), max_steps=120)
        return float(np.linalg.norm(self.tcp_pose()[0] - np.asarray(tcp)))

    def move_tcp_linear(
        self,
        goal: Vector,
        orn: Quat,
        step: float = 0.01,
        steps_per_waypoint: int = 6,
        on_progress: Callable[[float], None] | None = None,
    ) -> float:
        """Straight-line TCP motion (approach, lift, lower), following IK waypoints.

        ``on_progress(fraction)`` is called after every waypoint; the fault injector uses
        it to drop an object mid-lift. Returns the final position error (m).
        """
        start, start_orn = self.tcp_pose()
        goal_v = np.asarray(goal, dtype=float)
        n = max(1, math.ceil(np.linalg.norm(goal_v - start) / step))
        for i in range(1, n + 1):
            f = i / n
            # Orientation is blended along the path, so a re-oriented tool turns gradually.
            q = self.solve_ik(start + (goal_v - start) * f, slerp(start_orn, orn, f))
            self._command(q)
            for _ in range(steps_per_waypoint):
                self.world.step()
            if on_progress:
                on_progress(f)
        self.settle_arm(self.solve_ik(goal_v, orn), max_steps=240)
        return float(np.linalg.norm(self.tcp_pose()[0] - goal_v))

    def go_home(self) -> None:
        self.settle_arm(HOME_POSE, max_steps=720, tol=0.01)

    # --------------------------------------------------------------- gripper
    def grasp(self, body_id: str, uid: int, mode: str = "top") -> None:
        """Close the gripper: a rigid constraint holding the object where it is now.

        ``mode`` (top/side/wide) is remembered so put_down can re-orient the tool the same
        way over the target.
        """
        ls = p.getLinkState(
            self.arm_uid, EE_LINK, computeForwardKinematics=True, physicsClientId=self.cid
        )
        # Constraint frames are relative to each body's centre of mass, not its URDF frame.
        link_pos, link_orn = ls[0], ls[1]
        obj_pos, obj_orn = p.getBasePositionAndOrientation(uid, physicsClientId=self.cid)
        inv_pos, inv_orn = p.invertTransform(link_pos, link_orn)
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, obj_pos, obj_orn)
        self._grasp_constraint = p.createConstraint(
            self.arm_uid,
            EE_LINK,
            uid,
            -1,
            p.JOINT_FIXED,
            [0, 0, 0],
            parentFramePosition=rel_pos,
            childFramePosition=[0, 0, 0],
            parentFrameOrientation=rel_orn,
            childFrameOrientation=[0, 0, 0, 1],
            physicsClientId=self.cid,
        )
        p.changeConstraint(self._grasp_constraint, maxForce=GRASP_FORCE, physicsClientId=self.cid)
        # The fingers enclose the object: contacts between it and the arm would only make
        # the constraint fight the contact solver.
        self._set_arm_collision(uid, enabled=False)
        self.held, self._held_uid, self.grasp_mode = body_id, uid, mode

    def release(self) -> str | None:
        """Open the gripper; returns the id of the body that was held (if any)."""
        released = self.held
        if self._grasp_constraint is not None:
            p.removeConstraint(self._grasp_constraint, physicsClientId=self.cid)
        if self._held_uid is not None:
            self._set_arm_collision(self._held_uid, enabled=True)
        self.held, self._held_uid, self._grasp_constraint = None, None, None
        self.grasp_mode = None
        return released

    def _set_arm_collision(self, uid: int, enabled: bool, obj_link: int = -1) -> None:
        for link in range(-1, N_ARM_JOINTS):
            p.setCollisionFilterPair(
                self.arm_uid, uid, link, obj_link, int(enabled), physicsClientId=self.cid
            )

    def set_link_collision(self, uid: int, obj_link: int, enabled: bool) -> None:
        """Enable/disable contacts between the arm and one link of another body."""
        self._set_arm_collision(uid, enabled, obj_link)

    # ----------------------------------------------------------------- state
    def state(self) -> dict[str, Any]:
        tcp, _ = self.tcp_pose()
        sx, sy = self.shoulder_xy()
        return {
            "base": {"x": self.x, "y": self.y, "yaw": self.yaw},
            "position": {"x": self.x, "y": self.y, "z": 0.0},
            "yaw": self.yaw,
            "shoulder": {"x": sx, "y": sy},
            "tcp": {"x": float(tcp[0]), "y": float(tcp[1]), "z": float(tcp[2])},
            "holds": self.held,
            "arm_reach": self.arm_reach,
        }

    def robot_uids(self) -> tuple[int, int]:
        return (self.base_uid, self.arm_uid)

    def base_corners_at(self, x: float, y: float, yaw: float) -> np.ndarray:
        from .geometry import rect_corners

        return rect_corners(x, y, yaw, self.base_size[0] / 2, self.base_size[1] / 2)


__all__ = ["MobileManipulator", "Vec3"]
