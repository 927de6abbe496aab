"""The simulated world: a scene file built into its own pybullet physics client.

Every ``World`` owns a fresh ``p.connect(p.DIRECT)`` client and passes its id to every
pybullet call, so several worlds (e.g. two determinism runs, or tests in one process)
never share state through pybullet's global default client.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
import pybullet_data

from .png import write_png
from .robot import MobileManipulator
from .scene import load_scene

SHAPE_TYPES = {"box": p.GEOM_BOX, "sphere": p.GEOM_SPHERE, "cylinder": p.GEOM_CYLINDER}
EVENT_JOINT_SPEED = {"prismatic": 0.15, "revolute": 0.8}
"""m/s or rad/s at which a world event opens or closes a drawer or lid (someone's hand:
the pace of the robot's own primitives)."""


@dataclass
class Entity:
    """A scene object with an id: a whole body, or one articulated link (e.g. a drawer)."""

    id: str
    cls: str
    label: str | None
    mapped: bool
    uid: int
    link: int  # -1 for a body's base
    spec: dict[str, Any]
    shape: str  # "box" | "sphere" | "cylinder" of the first part, used by grasp selection
    parent: str | None = None  # for a link entity: the id of the body it belongs to
    joint: dict[str, Any] | None = None  # the joint driving this link, if it is a link
    child_links: list[int] = field(default_factory=list)  # links counted as this entity


class World:
    """A deterministic pybullet scene: bodies by scene id, a robot, faults, rendering."""

    def __init__(self, scene: dict[str, Any], seed: int = 0, epoch: float | None = None) -> None:
        self.scene = load_scene(scene)
        self.seed = seed
        # Perception noise etc. must come from here, never from global random state.
        self.rng = np.random.default_rng(seed)
        # Detection stamps are epoch + simulated time: wall-clock-like for the server, yet
        # reproducible when a fixed epoch is given.
        self.epoch = time.time() if epoch is None else float(epoch)
        self.client = p.connect(p.DIRECT)
        self.steps = 0
        physics = self.scene["physics"]
        self.dt: float = float(physics["time_step"])
        p.resetSimulation(physicsClientId=self.client)
        p.setTimeStep(self.dt, physicsClientId=self.client)
        p.setGravity(0, 0, float(physics["gravity"]), physicsClientId=self.client)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        self.floor_uid = p.loadURDF("plane.urdf", physicsClientId=self.client)
        self.entities: dict[str, Entity] = {}
        # (uid, link) → entity id: what the segmentation mask's pixels belong to.
        self.owner: dict[tuple[int, int], str] = {}
        for body in self.scene["bodies"]:
            self._build_body(body)
        self.robot = MobileManipulator(self, self.scene["robot"])
        self.faults: list[dict[str, Any]] = list(self.scene["faults"])
        self.action_counts: dict[tuple[str, str], int] = {}
        # World events (someone else changes the world): pending ones, what happened.
        self.pending_events = list(self.scene["events"])
        self.event_log: list[dict[str, Any]] = []
        # bodies a world event took away → the top centre of where they were
        self.departed: dict[str, np.ndarray] = {}
        self.primitives_run = 0
        self._event_counts: dict[tuple[str, str | None], int] = {}
        self._applying = False
        self._closed = False
        # Let stacked objects settle into contact before anything is measured.
        self.step(120)

    @classmethod
    def from_scene(
        cls, source: str | Path | dict[str, Any], seed: int = 0, epoch: float | None = None
    ) -> World:
        """Build a world from a scene path, a scene name (``"scene1"``) or a scene dict."""
        return cls(load_scene(source), seed=seed, epoch=epoch)

    # ---------------------------------------------------------------- build
    def _shapes(self, parts: list[dict[str, Any]]) -> tuple[int, int]:
        kw: dict[str, Any] = {
            "shapeTypes": [SHAPE_TYPES[pt["shape"]] for pt in parts],
            "halfExtents": [[s / 2 for s in pt.get("size", [0, 0, 0])] for pt in parts],
            "radii": [pt.get("radius", 0.0) for pt in parts],
            "lengths": [pt.get("height", 0.0) for pt in parts],
            "physicsClientId": self.client,
        }
        frames = {
            "collisionFramePositions": [pt["position"] for pt in parts],
            "collisionFrameOrientations": [p.getQuaternionFromEuler(pt["rpy"]) for pt in parts],
        }
        col = p.createCollisionShapeArray(**kw, **frames)
        vis = p.createVisualShapeArray(
            **kw,
            rgbaColors=[pt["color"] for pt in parts],
            visualFramePositions=frames["collisionFramePositions"],
            visualFrameOrientations=frames["collisionFrameOrientations"],
        )
        return col, vis

    def _build_body(self, body: dict[str, Any]) -> None:
        col, vis = self._shapes(body["parts"])
        links = body["links"]
        link_shapes = [self._shapes(link["parts"]) for link in links]
        joint_types = {"revolute": p.JOINT_REVOLUTE, "prismatic": p.JOINT_PRISMATIC}
        uid = p.createMultiBody(
            baseMass=body["mass"],
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=body["pose"]["position"],
            baseOrientation=p.getQuaternionFromEuler(body["pose"]["rpy"]),
            linkMasses=[link["mass"] for link in links],
            linkCollisionShapeIndices=[s[0] for s in link_shapes],
            linkVisualShapeIndices=[s[1] for s in link_shapes],
            linkPositions=[link["joint"]["position"] for link in links],
            linkOrientations=[[0, 0, 0, 1]] * len(links),
            linkInertialFramePositions=[[0, 0, 0]] * len(links),
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * len(links),
            linkParentIndices=[0] * len(links),
            linkJointTypes=[joint_types[link["joint"]["type"]] for link in links],
            linkJointAxis=[link["joint"]["axis"] for link in links],
            physicsClientId=self.client,
        )
        dyn = {
            "lateralFriction": body.get("friction", 0.8),
            "rollingFriction": body.get("rolling_friction", 0.0),
            "spinningFriction": body.get("spinning_friction", 0.0),
            "restitution": body.get("restitution", 0.0),
        }
        p.changeDynamics(uid, -1, **dyn, physicsClientId=self.client)
        entity = Entity(
            id=body["id"],
            cls=body["class"],
            label=body.get("label"),
            mapped=body["mapped"],
            uid=uid,
            link=-1,
            spec=body,
            shape=body["parts"][0]["shape"],
        )
        self.entities[entity.id] = entity
        self.owner[(uid, -1)] = entity.id
        for index, link in enumerate(links):
            joint = link["joint"]
            lo, hi = joint["limits"]
            p.changeDynamics(
                uid,
                index,
                lateralFriction=link.get("friction", 0.8),
                jointLowerLimit=lo,
                jointUpperLimit=hi,
                jointLimitForce=200.0,
                physicsClientId=self.client,
            )
            p.resetJointState(uid, index, joint["initial"], physicsClientId=self.client)
            # A weak position motor stands in for hinge friction / a latch: the joint stays
            # where it is unless something drives it with more force.
            self.hold_joint(uid, index, joint["initial"], joint["hold_force"])
            if "id" in link:
                child = Entity(
                    id=link["id"],
                    cls=link["class"],
                    label=link.get("label"),
                    mapped=link["mapped"],
                    uid=uid,
                    link=index,
                    spec=link,
                    shape=link["parts"][0]["shape"],
                    parent=entity.id,
                    joint=joint,
                )
                self.entities[child.id] = child
                self.owner[(uid, index)] = child.id
            else:
                entity.child_links.append(index)
                if entity.joint is None:
                    entity.joint = joint
                self.owner[(uid, index)] = entity.id

    def hold_joint(self, uid: int, index: int, target: float, force: float) -> None:
        p.setJointMotorControl2(
            uid,
            index,
            p.POSITION_CONTROL,
            targetPosition=target,
            force=force,
            physicsClientId=self.client,
        )

    # ------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)
            self.steps += 1
            if self.pending_events and not self._applying:
                self._timed_events()

    @property
    def sim_time(self) -> float:
        return self.steps * self.dt

    # --------------------------------------------------------------- lookup
    def entity(self, entity_id: str) -> Entity:
        try:
            return self.entities[entity_id]
        except KeyError:
            raise KeyError(f"no body {entity_id!r} in scene {self.scene['name']!r}") from None

    def body_uid(self, entity_id: str) -> int:
        return self.entity(entity_id).uid

    def pose(self, entity_id: str) -> tuple[np.ndarray, tuple[float, ...]]:
        """World position and orientation (x, y, z, w) of a body or link entity."""
        e = self.entity(entity_id)
        if e.link < 0:
            pos, orn = p.getBasePositionAndOrientation(e.uid, physicsClientId=self.client)
        else:
            ls = p.getLinkState(
                e.uid, e.link, computeForwardKinematics=True, physicsClientId=self.client
            )
            pos, orn = ls[4], ls[5]
        return np.array(pos), tuple(orn)

    def velocity(self, entity_id: str) -> tuple[np.ndarray, np.ndarray]:
        e = self.entity(entity_id)
        if e.link < 0:
            lin, ang = p.getBaseVelocity(e.uid, physicsClientId=self.client)
        else:
            ls = p.getLinkState(
                e.uid, e.link, computeLinkVelocity=True, physicsClientId=self.client
            )
            lin, ang = ls[6], ls[7]
        return np.array(lin), np.array(ang)

    def aabb(self, entity_id: str, include_links: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds of an entity (its base only, unless ``include_links``)."""
        e = self.entity(entity_id)
        parts = [e.link] + (e.child_links if include_links else [])
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for link in parts:
            a, b = p.getAABB(e.uid, link, physicsClientId=self.client)
            lo, hi = np.minimum(lo, a), np.maximum(hi, b)
        return lo, hi

    def joint_position(self, entity_id: str) -> float | None:
        """Position of the joint that opens this entity (lid/drawer), or None."""
        e = self.entity(entity_id)
        index = e.link if e.link >= 0 else (e.child_links[0] if e.child_links else None)
        if index is None:
            return None
        return float(p.getJointState(e.uid, index, physicsClientId=self.client)[0])

    def is_open(self, entity_id: str) -> bool | None:
        e = self.entity(entity_id)
        q = self.joint_position(entity_id)
        if q is None or e.joint is None:
            return None
        initial, opened = float(e.joint["initial"]), float(e.joint["open"])
        return abs(q - initial) >= float(e.joint["open_threshold"]) * abs(opened - initial)

    def contacts(self, a: str, b: str) -> list[Any]:
        ea, eb = self.entity(a), self.entity(b)
        pts = p.getContactPoints(ea.uid, eb.uid, physicsClientId=self.client)
        links_b = {eb.link, *eb.child_links}
        return [c for c in pts if ea.uid == eb.uid or c[4] in links_b]

    def robot_state(self) -> dict[str, Any]:
        """Base pose (x, y, yaw), held body id or None, arm reach, plus container states."""
        state = self.robot.state()
        state["containers"] = {
            eid: {"is_open": self.is_open(eid), "joint_position": self.joint_position(eid)}
            for eid, e in self.entities.items()
            if e.joint is not None
        }
        state["sim_time"] = self.sim_time
        return state

    def fault_for(self, action: str, object_id: str) -> dict[str, Any] | None:
        """Count this action on the object; return the fault scheduled for this occurrence."""
        key = (action, object_id)
        self.action_counts[key] = self.action_counts.get(key, 0) + 1
        for fault in self.faults:
            if (
                fault["action"] == action
                and fault["object"] in (None, object_id)
                and (fault["occurrence"] == self.action_counts[key])
            ):
                return fault
        return None

    # --------------------------------------------------------- world events
    def primitive_done(self, service_name: str, object_id: str | None) -> list[dict[str, Any]]:
        """Count a primitive that has just run and apply the world events scheduled for
        it (``when.action`` / ``when.step``); returns the events applied."""
        self.primitives_run += 1
        counted: set[tuple[str, str | None]] = set()
        applied = []
        for event in list(self.pending_events):
            when = event["when"]
            if "step" in when:
                due = when["step"] == self.primitives_run
            elif "action" in when:
                action = when["action"]
                if service_name != action and not service_name.startswith(action + "_"):
                    continue
                if when["object"] not in (None, object_id):
                    continue
                key = (action, when["object"])
                if key not in counted:  # one count per primitive, however many events
                    counted.add(key)
                    self._event_counts[key] = self._event_counts.get(key, 0) + 1
                due = self._event_counts[key] == when["occurrence"]
            else:
                continue
            if due:
                applied.append(self._apply_event(event))
        return applied

    def _timed_events(self) -> None:
        for event in list(self.pending_events):
            after = event["when"].get("after_s")
            if after is not None and self.sim_time >= after:
                self._apply_event(event)

    def _apply_event(self, event: dict[str, Any]) -> dict[str, Any]:
        """Someone else changes the world: move a body, take it away, open or close a
        lid or drawer. Physics then runs a moment so the change settles."""
        self.pending_events.remove(event)
        entity = self.entity(event["object"])
        kind = event["kind"]
        self._applying = True
        try:
            if kind == "move":
                _, orn = self.pose(entity.id)
                p.resetBasePositionAndOrientation(
                    entity.uid, event["position"], orn, physicsClientId=self.client
                )
                p.resetBaseVelocity(entity.uid, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
            elif kind == "remove":
                if self.robot.held == entity.id:
                    self.robot.release()
                lo, hi = self.aabb(entity.id)
                self.departed[entity.id] = np.array(
                    [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]], dtype=float
                )
                p.removeBody(entity.uid, physicsClientId=self.client)
                for key in [k for k, v in self.owner.items() if v == entity.id]:
                    del self.owner[key]
                del self.entities[entity.id]
            else:
                joint = entity.joint
                if joint is None:
                    raise ValueError(f"world event {kind}: {entity.id} has no lid or drawer")
                index = entity.link if entity.link >= 0 else entity.child_links[0]
                q = joint["open"] if kind == "open" else joint["initial"]
                # Pushed or pulled by hand, not teleported: what lies in a drawer rides
                # along with it (a reset would leave the apple hanging where the open
                # drawer held it, outside the cabinet).
                self._drive_joint(entity, index, q)
            if kind != "remove":
                self.step(60)
        finally:
            self._applying = False
        record = {**event, "sim_time": round(self.sim_time, 3)}
        self.event_log.append(record)
        return record

    def _drive_joint(self, entity: Entity, index: int, target: float) -> None:
        """Move a lid or drawer to ``target`` at a hand's pace with its motor's force,
        then hold it there (shut: with the latch force, as at the start)."""
        joint = entity.joint
        assert joint is not None
        q0 = self.joint_position(entity.id) or 0.0
        speed = EVENT_JOINT_SPEED[joint["type"]]
        n = max(1, math.ceil(abs(target - q0) / (speed * self.dt)))
        for k in range(1, n + 1):
            self.hold_joint(entity.uid, index, q0 + (target - q0) * k / n, joint["drive_force"])
            self.step()
        self.hold_joint(entity.uid, index, target, joint["drive_force"])
        self.step(120)
        shut = target == joint["initial"]
        self.hold_joint(
            entity.uid, index, target, joint["hold_force"] if shut else joint["drive_force"]
        )

    # ------------------------------------------------------------ rendering
    def snapshot(self, path: str | Path) -> Path:
        """Render the scene from the fixed viewer camera of the scene file into a PNG."""
        v = self.scene["viewer"]
        w, h = int(v["width"]), int(v["height"])
        view = p.computeViewMatrixFromYawPitchRoll(
            v["target"],
            v["distance"],
            v["yaw_deg"],
            v["pitch_deg"],
            0,
            2,
            physicsClientId=self.client,
        )
        proj = p.computeProjectionMatrixFOV(50, w / h, 0.05, 20, physicsClientId=self.client)
        img = p.getCameraImage(
            w,
            h,
            view,
            proj,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        rgb = np.asarray(img[2], dtype=np.uint8).reshape(h, w, 4)[:, :, :3]
        out = Path(path)
        write_png(out, rgb)
        return out

    def close(self) -> None:
        if not self._closed:
            p.disconnect(physicsClientId=self.client)
            self._closed = True

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def horizontal_distance(a: tuple[float, float] | np.ndarray, b: tuple[float, float]) -> float:
    return math.hypot(float(a[0]) - float(b[0]), float(a[1]) - float(b[1]))
