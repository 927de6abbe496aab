"""A scripted world that answers a plan through the HTTP API, as the robot bridge would.

The world is a dict-like model: the robot's pose, arm reach and load; objects with a
detector label, a position, and optionally the container they are in; containers with
an open flag; a fault list. For each step it "executes" the action geometrically,
dispatching on the operator's ``serviceName`` like the bridge:

* ``navigate``: the robot drives next to the target (``APPROACH`` metres short of it);
* ``pick_*``: succeeds iff the object is visible, within reach and the gripper empty;
* ``put_down``: succeeds iff the robot holds the object and the place is within reach;
* ``open_*``: succeeds iff the container is within reach and closed; it opens, and what
  is inside becomes visible.

It reports the outcome with detections (a Detection3DArray of every visible object,
tracked by name) and the robot's own state as facts (positionX/Y, armReach, holds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

OBJECT_NS = "http://artprof.org/kb/object/"
ROBOT = "http://artprof.org/kb/robot/youbot1"
APPROACH = 0.3


@dataclass
class Thing:
    label: str
    x: float
    y: float
    z: float = 0.8
    size: float = 0.1
    inside: str | None = None  # the container it is in
    is_open: bool | None = None  # containers only


@dataclass
class World:
    things: dict[str, Thing]
    robot_x: float = 0.0
    robot_y: float = 0.0
    reach: float = 0.6
    holds: str | None = None
    # (service-name prefix, object name or None for any) -> how many more times it fails
    faults: dict[tuple[str, str | None], int] = field(default_factory=dict)
    # object name -> where it rolls to when a pick of it fails (once)
    rolls: dict[str, tuple[float, float]] = field(default_factory=dict)
    log: list[str] = field(default_factory=list)
    clock: int = 1_700_000_000

    # ------------------------------------------------------------- sensing

    def visible(self, name: str) -> bool:
        thing = self.things[name]
        if name == self.holds:
            return False
        if thing.inside is not None:
            return bool(self.things[thing.inside].is_open)
        return True

    def detections(self) -> dict[str, Any]:
        self.clock += 1
        return {
            "header": {"stamp": {"sec": self.clock, "nanosec": 0}, "frame_id": "map"},
            "detections": [
                {
                    "id": name,
                    "results": [{"hypothesis": {"class_id": t.label, "score": 0.95}}],
                    "bbox": {
                        "center": {"position": {"x": t.x, "y": t.y, "z": t.z}},
                        "size": {"x": t.size, "y": t.size, "z": t.size},
                    },
                }
                for name, t in self.things.items()
                if self.visible(name)
            ],
        }

    def facts(self) -> list[dict[str, Any]]:
        facts: list[dict[str, Any]] = [
            {"subject": ROBOT, "predicate": "rdf:type", "object": "artprof:YouBot"},
            {"subject": ROBOT, "predicate": "artprof:positionX", "object": _double(self.robot_x)},
            {"subject": ROBOT, "predicate": "artprof:positionY", "object": _double(self.robot_y)},
            {"subject": ROBOT, "predicate": "artprof:armReach", "object": _double(self.reach)},
        ]
        if self.holds is not None:
            facts.append(
                {"subject": ROBOT, "predicate": "artprof:holds", "object": OBJECT_NS + self.holds}
            )
        return facts

    # ----------------------------------------------------------- executing

    def distance(self, name: str) -> float:
        t = self.things[name]
        return math.hypot(t.x - self.robot_x, t.y - self.robot_y)

    def in_reach(self, name: str) -> bool:
        return self.distance(name) <= self.reach

    def _fault(self, service: str, obj: str | None) -> bool:
        for key in ((service, obj), (service, None)):
            left = self.faults.get(key, 0)
            if left > 0:
                self.faults[key] = left - 1
                return True
        return False

    def execute(self, state: dict[str, Any]) -> bool:
        """Run one step (the JSON of GET /plans/{id}/next); True when it succeeded."""
        action = state["action"]
        service = (state.get("operator") or {}).get("serviceName") or ""
        obj = _name(action.get("objectActedOn"))
        loc = _name(action.get("toLocation"))
        kind = action["type"].rsplit("#", 1)[-1]
        self.log.append(f"{kind}({', '.join(x for x in (obj, loc) if x)})")
        fault = self._fault(service.split("_")[0], obj)
        if service == "navigate":
            if obj not in self.things:
                return False
            t = self.things[obj]
            d = self.distance(obj)
            if d > APPROACH:
                f = (d - APPROACH) / d
                self.robot_x += (t.x - self.robot_x) * f
                self.robot_y += (t.y - self.robot_y) * f
            return not fault
        if service.startswith("pick"):
            ok = (
                obj in self.things
                and self.visible(obj)
                and self.in_reach(obj)
                and self.holds is None
                and not fault
            )
            if ok:
                self.holds = obj
                self.things[obj].inside = None
            elif obj in self.rolls:
                self.things[obj].x, self.things[obj].y = self.rolls.pop(obj)
            return ok
        if service == "put_down":
            ok = self.holds == obj and loc in self.things and self.in_reach(loc) and not fault
            if ok:
                t, place = self.things[obj], self.things[loc]
                t.x, t.y, t.z = place.x, place.y, place.z + 0.05
                self.holds = None
            return ok
        if service.startswith("open"):
            container = self.things.get(obj or "")
            ok = (
                container is not None
                and self.in_reach(obj)
                and container.is_open is False
                and not fault
            )
            if ok:
                container.is_open = True
            return ok
        return False  # no operator, or one this world does not know

    def result(self, succeeded: bool) -> dict[str, Any]:
        return {
            "status": "succeeded" if succeeded else "failed",
            "detections": self.detections(),
            "facts": self.facts(),
        }


def _double(value: float) -> dict[str, Any]:
    return {"value": float(value), "datatype": "xsd:double"}


def _name(iri: str | None) -> str | None:
    if iri is None:
        return None
    return iri.rsplit("/", 1)[-1] if iri.startswith(OBJECT_NS) else iri.rsplit("#", 1)[-1]


# ------------------------------------------------------------------ scenes


def scene(number: int) -> World:
    """Experiment 2's scenes. The robot starts at the origin with a 0.6 m reach; the
    table (with nothing or the apple on it) is near, the plate, box and drawer far."""
    things = {
        "table_1": Thing("table", 0.45, 0.0, z=0.4, size=0.8),
        "plate_1": Thing("plate", 2.0, 1.5, z=0.75, size=0.25),
        "box_1": Thing("box", 1.5, -1.5, z=0.75, size=0.3, is_open=False),
        "drawer_1": Thing("drawer", -1.5, 1.5, z=0.5, size=0.4, is_open=False),
    }
    apple = Thing("apple", 0.4, 0.1, z=0.8, size=0.08)
    if number in (1, 2):
        pass
    elif number == 3:
        apple.x, apple.y, apple.inside = 1.5, -1.5, "box_1"
    elif number == 4:
        apple.x, apple.y, apple.inside = -1.5, 1.5, "drawer_1"
    elif number == 0:  # the apple is nowhere
        apple = None  # type: ignore[assignment]
    if apple is not None:
        things["apple_1"] = apple
    world = World(things)
    if number == 2:
        world.faults[("pick", "apple_1")] = 1  # the first grasp slips
    return world
