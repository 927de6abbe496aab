"""What the bridge tells the server about its world, as plain JSON-ready data.

Two kinds of knowledge leave the robot:

* **the semantic map** (Fig. 14B): the bodies a scene marks ``mapped: true`` (furniture,
  the plate), as a ``vision_msgs/Detection3DArray`` built from the scene's known
  geometry — the same message shape the camera sends, so one ingest path (and one
  tracking id per body) serves both; everything else is known only from the camera;
* **the robot's own state**: a robot individual (``artprof:Robot`` or a subclass) with
  ``positionX/Y/Z`` (of the arm's first axis: where ``armReach`` is measured from),
  ``yaw``, ``armReach`` and ``holds``, and ``isOpen`` of every container, as triples in
  the client's ``TripleLike`` form;
* **the furniture's structure**: ``partOf`` from each named part (a drawer) to the body
  it belongs to (the cabinet) and the part's own ``positionZ`` (the centre height of its
  bounds, surveyed like the map: a camera sees only a drawer's front, so a detection's
  height does not say which drawer is above which), which the planner's "what hides
  what" knowledge reads (an open drawer hides the drawers below it in the same
  furniture).

Nothing here talks HTTP; :mod:`artprof_bridge.loop` sends it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .sim import SimRobot

ARTPROF = "http://artprof.org/ontology#"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
ROBOT_NS = "http://artprof.org/kb/robot/"
DEFAULT_ROBOT_ID = "youbot1"
DEFAULT_ROBOT_CLASS = "YouBot"

# A map is surveyed, not seen: full confidence, and a small position variance so the
# server's association treats it as a precise sighting.
MAP_SCORE = 1.0
MAP_POSITION_VARIANCE = 0.01**2

Triple = tuple[str, str, Any]


def robot_iri(robot: SimRobot) -> str:
    """``http://artprof.org/kb/robot/<id>``: the scene's ``robot.id`` (default youbot1)."""
    return ROBOT_NS + str(robot.world.scene["robot"].get("id", DEFAULT_ROBOT_ID))


def robot_class(robot: SimRobot) -> str:
    """The robot's ontology class (``robot.class`` in the scene, default YouBot)."""
    return ARTPROF + str(robot.world.scene["robot"].get("class", DEFAULT_ROBOT_CLASS))


def map_message(robot: SimRobot) -> dict[str, Any]:
    """The semantic map: every mapped, labelled entity as one detection of its axis-aligned
    bounds (a body together with its unnamed links, such as the box with its lid)."""
    world = robot.world
    t = world.epoch + world.sim_time
    sec = math.floor(t)
    header = {
        "stamp": {"sec": sec, "nanosec": round((t - sec) * 1e9) % 1_000_000_000},
        "frame_id": "map",
    }
    cov = [0.0] * 36
    for i in range(3):
        cov[i * 7] = MAP_POSITION_VARIANCE
    detections = []
    for eid, entity in sorted(world.entities.items()):
        if not entity.mapped or entity.label is None:
            continue
        lo, hi = world.aabb(eid, include_links=True)
        centre = (lo + hi) / 2
        size = hi - lo
        position = {"x": float(centre[0]), "y": float(centre[1]), "z": float(centre[2])}
        orientation = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
        detections.append(
            {
                "header": dict(header),
                "id": eid,
                "results": [
                    {
                        "hypothesis": {"class_id": entity.label, "score": MAP_SCORE},
                        "pose": {
                            "pose": {"position": dict(position), "orientation": orientation},
                            "covariance": cov,
                        },
                    }
                ],
                "bbox": {
                    "center": {"position": position, "orientation": dict(orientation)},
                    "size": {"x": float(size[0]), "y": float(size[1]), "z": float(size[2])},
                },
            }
        )
    return {"header": header, "detections": detections}


def state_facts(
    robot: SimRobot, state: Mapping[str, Any], iri_of: Mapping[str, str]
) -> list[Triple]:
    """The robot's state (from :meth:`SimRobot.state`) as triples.

    ``iri_of`` maps body ids to the IRIs the server gave them; a held body or a container
    the server does not know yet is left out (it cannot be named).
    """
    me = robot_iri(robot)
    base = state["base"]
    # The planner's reach test is a disc of radius armReach around positionX/Y; the arm
    # reaches from its first axis (the shoulder), not from the base's centre, so that is
    # the position that makes the planner's "within reach" the robot's own.
    shoulder = state.get("shoulder", base)
    facts: list[Triple] = [
        (me, RDF_TYPE, robot_class(robot)),
        (me, ARTPROF + "positionX", float(shoulder["x"])),
        (me, ARTPROF + "positionY", float(shoulder["y"])),
        (me, ARTPROF + "positionZ", float(state.get("position", {}).get("z", 0.0))),
        (me, ARTPROF + "yaw", float(base["yaw"])),
        (me, ARTPROF + "armReach", float(state["arm_reach"])),
    ]
    held = state.get("holds")
    if held is not None and held in iri_of:
        facts.append((me, ARTPROF + "holds", iri_of[held]))
    for eid, container in sorted(state.get("containers", {}).items()):
        if container.get("is_open") is not None and eid in iri_of:
            facts.append((iri_of[eid], ARTPROF + "isOpen", bool(container["is_open"])))
    return facts


def structure_facts(robot: SimRobot, iri_of: Mapping[str, str]) -> list[Triple]:
    """``(part, artprof:partOf, whole)`` and ``(part, artprof:positionZ, height)`` for
    every named link of the scene (a drawer of a cabinet) whose part and whole the
    server knows (``iri_of``)."""
    world = robot.world
    facts: list[Triple] = []
    for eid, entity in sorted(world.entities.items()):
        if entity.parent is not None and eid in iri_of and entity.parent in iri_of:
            lo, hi = world.aabb(eid)
            facts.append((iri_of[eid], ARTPROF + "partOf", iri_of[entity.parent]))
            facts.append((iri_of[eid], ARTPROF + "positionZ", float((lo[2] + hi[2]) / 2)))
    return facts
