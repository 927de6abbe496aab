"""Scene files: loading, validation and defaults.

A scene is plain JSON (see ``robot_bridge/scenes/README.md`` for the schema). This module
only reads and checks it; building the pybullet world from it is ``world.py``'s job, so a
scene can be validated (e.g. in CI) without a physics client.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"

SHAPES = ("box", "sphere", "cylinder")
JOINT_TYPES = ("revolute", "prismatic")
EVENT_KINDS = ("move", "remove", "open", "close")

ROBOT_DEFAULTS: dict[str, Any] = {
    "base_pose": {"x": 0.0, "y": 0.0, "yaw": 0.0},
    "arm_reach": 0.75,
    # Base box of the stand-in for the YouBot's platform (full extents, metres).
    "base_size": [0.5, 0.4, 0.25],
    # Where the arm's first joint sits, in the base frame (x forward).
    "arm_mount": [0.12, 0.0],
    # Finger opening of the parallel gripper for top/side grasps, and of the wide grasp.
    "gripper_opening": 0.11,
    "wide_opening": 0.26,
    "camera": {
        "position": [0.25, 0.0, 1.2],
        "pitch_deg": -40.0,
        "fov_deg": 75.0,
        "width": 320,
        "height": 240,
        "near": 0.05,
        "far": 8.0,
    },
}

PHYSICS_DEFAULTS: dict[str, Any] = {"time_step": 1.0 / 240.0, "gravity": -9.81}

VIEWER_DEFAULTS: dict[str, Any] = {
    "target": [0.3, 0.5, 0.5],
    "distance": 3.6,
    "yaw_deg": -60.0,
    "pitch_deg": -40.0,
    "width": 640,
    "height": 480,
}


class SceneError(ValueError):
    """A scene file does not follow the schema; the message names the offending field."""


def resolve_scene_path(name_or_path: str | Path) -> Path:
    """Accept a path, or a bare scene name like ``"scene1"`` looked up in ``scenes/``."""
    path = Path(name_or_path)
    if path.exists():
        return path
    candidate = SCENES_DIR / (path.name if path.suffix == ".json" else f"{path.name}.json")
    if candidate.exists():
        return candidate
    raise SceneError(f"no scene file {name_or_path!r} (looked in {SCENES_DIR})")


def load_scene(source: str | Path | dict[str, Any]) -> dict[str, Any]:
    """Return a validated scene dict with defaults filled in (the input is not modified)."""
    if isinstance(source, dict):
        raw = copy.deepcopy(source)
    else:
        path = resolve_scene_path(source)
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise SceneError(f"{path}: invalid JSON: {exc}") from exc
        raw.setdefault("name", path.stem)
    return _validate(raw)


def _merge(defaults: dict[str, Any], given: dict[str, Any] | None) -> dict[str, Any]:
    out = copy.deepcopy(defaults)
    for key, value in (given or {}).items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _vec(value: Any, n: int, where: str) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise SceneError(f"{where}: expected a list of {n} numbers, got {value!r}")
    try:
        return [float(v) for v in value]
    except (TypeError, ValueError) as exc:
        raise SceneError(f"{where}: expected numbers, got {value!r}") from exc


def _validate_parts(spec: dict[str, Any], where: str) -> list[dict[str, Any]]:
    """Normalise ``parts`` (or a single top-level ``shape``) into a list of part dicts."""
    if "parts" in spec:
        parts = spec["parts"]
    elif "shape" in spec:
        parts = [{k: spec[k] for k in ("shape", "size", "radius", "height") if k in spec}]
    else:
        raise SceneError(f"{where}: needs 'shape' or 'parts'")
    if not isinstance(parts, list) or not parts:
        raise SceneError(f"{where}.parts: expected a non-empty list")
    colour = spec.get("color", [0.7, 0.7, 0.7, 1.0])
    out = []
    for i, part in enumerate(parts):
        pw = f"{where}.parts[{i}]"
        shape = part.get("shape")
        if shape not in SHAPES:
            raise SceneError(f"{pw}.shape: expected one of {SHAPES}, got {shape!r}")
        norm: dict[str, Any] = {"shape": shape}
        if shape == "box":
            norm["size"] = _vec(part.get("size"), 3, f"{pw}.size")
        else:
            if "radius" not in part:
                raise SceneError(f"{pw}: {shape} needs 'radius'")
            norm["radius"] = float(part["radius"])
            if shape == "cylinder":
                if "height" not in part:
                    raise SceneError(f"{pw}: cylinder needs 'height'")
                norm["height"] = float(part["height"])
        norm["position"] = _vec(part.get("position", [0, 0, 0]), 3, f"{pw}.position")
        norm["rpy"] = _vec(part.get("rpy", [0, 0, 0]), 3, f"{pw}.rpy")
        norm["color"] = _vec(part.get("color", colour), 4, f"{pw}.color")
        out.append(norm)
    return out


def _validate_entity_fields(spec: dict[str, Any], where: str, need_id: bool) -> None:
    if need_id and not isinstance(spec.get("id"), str):
        raise SceneError(f"{where}: needs a string 'id'")
    if "id" in spec and not isinstance(spec.get("class"), str):
        raise SceneError(f"{where}: entity {spec['id']!r} needs a string 'class'")
    if "label" in spec and not isinstance(spec["label"], str):
        raise SceneError(f"{where}.label: expected a string")
    spec["mapped"] = bool(spec.get("mapped", False))


def _validate(raw: dict[str, Any]) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise SceneError("scene: expected a JSON object")
    scene: dict[str, Any] = {
        "name": str(raw.get("name", "scene")),
        "description": str(raw.get("description", "")),
        "physics": _merge(PHYSICS_DEFAULTS, raw.get("physics")),
        "robot": _merge(ROBOT_DEFAULTS, raw.get("robot")),
        "viewer": _merge(VIEWER_DEFAULTS, raw.get("viewer")),
        "faults": [],
        "events": [],
        "bodies": [],
    }
    robot = scene["robot"]
    for key in ("x", "y", "yaw"):
        robot["base_pose"][key] = float(robot["base_pose"].get(key, 0.0))
    robot["arm_reach"] = float(robot["arm_reach"])
    if robot["arm_reach"] <= 0:
        raise SceneError("robot.arm_reach: must be positive")

    bodies = raw.get("bodies")
    if not isinstance(bodies, list) or not bodies:
        raise SceneError("scene.bodies: expected a non-empty list")
    seen: set[str] = set()

    def claim(entity_id: str, where: str) -> None:
        if entity_id in seen:
            raise SceneError(f"{where}: duplicate id {entity_id!r}")
        seen.add(entity_id)

    for i, body in enumerate(bodies):
        where = f"bodies[{i}]"
        if not isinstance(body, dict):
            raise SceneError(f"{where}: expected an object")
        body = copy.deepcopy(body)
        _validate_entity_fields(body, where, need_id=True)
        claim(body["id"], where)
        where = f"bodies[{body['id']}]"
        body["parts"] = _validate_parts(body, where)
        pose = body.get("pose", {})
        body["pose"] = {
            "position": _vec(pose.get("position", [0, 0, 0]), 3, f"{where}.pose.position"),
            "rpy": _vec(pose.get("rpy", [0, 0, 0]), 3, f"{where}.pose.rpy"),
        }
        body["fixed"] = bool(body.get("fixed", False))
        body["mass"] = 0.0 if body["fixed"] else float(body.get("mass", 0.1))
        if not body["fixed"] and body["mass"] <= 0:
            raise SceneError(f"{where}.mass: a movable body needs a positive mass")
        links = []
        for j, link in enumerate(body.get("links", [])):
            lw = f"{where}.links[{j}]"
            link = copy.deepcopy(link)
            _validate_entity_fields(link, lw, need_id=False)
            if "id" in link:
                claim(link["id"], lw)
            link.setdefault("name", link.get("id", f"link{j}"))
            link["parts"] = _validate_parts(link, lw)
            link["mass"] = float(link.get("mass", 0.3))
            joint = link.get("joint")
            if not isinstance(joint, dict) or joint.get("type") not in JOINT_TYPES:
                raise SceneError(f"{lw}.joint.type: expected one of {JOINT_TYPES}")
            link["joint"] = {
                "type": joint["type"],
                "axis": _vec(joint.get("axis", [0, 0, 1]), 3, f"{lw}.joint.axis"),
                "position": _vec(joint.get("position", [0, 0, 0]), 3, f"{lw}.joint.position"),
                "limits": _vec(joint.get("limits", [0.0, 1.0]), 2, f"{lw}.joint.limits"),
                "initial": float(joint.get("initial", 0.0)),
                "open": float(joint.get("open", joint.get("limits", [0.0, 1.0])[1])),
                "open_threshold": float(joint.get("open_threshold", 0.7)),
                "hold_force": float(joint.get("hold_force", 1.0)),
                "drive_force": float(joint.get("drive_force", 20.0)),
            }
            if "handle" in link:
                link["handle"] = _vec(link["handle"], 3, f"{lw}.handle")
            if "approach" in link:
                link["approach"] = _vec(link["approach"], 3, f"{lw}.approach")
            links.append(link)
        body["links"] = links
        for key in ("friction", "rolling_friction", "spinning_friction", "restitution"):
            if key in body:
                body[key] = float(body[key])
        if "standoff" in body:
            body["standoff"] = float(body["standoff"])
        scene["bodies"].append(body)

    for i, fault in enumerate(raw.get("faults", [])):
        fw = f"faults[{i}]"
        if fault.get("kind") != "slip":
            raise SceneError(f"{fw}.kind: only 'slip' is implemented, got {fault.get('kind')!r}")
        if fault.get("action") != "pick":
            raise SceneError(f"{fw}.action: 'slip' applies to 'pick', got {fault.get('action')!r}")
        obj = fault.get("object")
        if obj is not None and obj not in seen:
            raise SceneError(f"{fw}.object: unknown body {obj!r}")
        scene["faults"].append(
            {
                "action": "pick",
                "kind": "slip",
                "object": obj,
                "occurrence": int(fault.get("occurrence", 1)),
                "at_fraction": float(fault.get("at_fraction", 0.5)),
            }
        )
    for i, event in enumerate(raw.get("events", [])):
        scene["events"].append(_validate_event(event, f"events[{i}]", seen))
    return scene


def _validate_event(event: Any, where: str, ids: set[str]) -> dict[str, Any]:
    """A world event: someone else changes the world while the robot works.

    ``when`` is one of ``{"action": "navigate", "object"?: id, "occurrence"?: 1}`` (at
    the end of the occurrence-th primitive of that kind, ``pick`` meaning any
    ``pick_*``; on that object, if given), ``{"step": n}`` (at the end of the n-th
    primitive executed) or ``{"after_s": t}`` (as soon as simulated time passes t s).
    """
    if not isinstance(event, dict):
        raise SceneError(f"{where}: expected an object")
    kind = event.get("kind")
    if kind not in EVENT_KINDS:
        raise SceneError(f"{where}.kind: expected one of {EVENT_KINDS}, got {kind!r}")
    obj = event.get("object")
    if obj not in ids:
        raise SceneError(f"{where}.object: unknown body {obj!r}")
    out: dict[str, Any] = {"kind": kind, "object": obj, "note": str(event.get("note", ""))}
    if kind == "move":
        out["position"] = _vec(event.get("position"), 3, f"{where}.position")
    when = event.get("when")
    if not isinstance(when, dict) or len({"action", "step", "after_s"} & set(when)) != 1:
        raise SceneError(f"{where}.when: give exactly one of 'action', 'step', 'after_s'")
    if "action" in when:
        target = when.get("object")
        if target is not None and target not in ids:
            raise SceneError(f"{where}.when.object: unknown body {target!r}")
        out["when"] = {
            "action": str(when["action"]),
            "object": target,
            "occurrence": int(when.get("occurrence", 1)),
        }
    elif "step" in when:
        out["when"] = {"step": int(when["step"])}
    else:
        out["when"] = {"after_s": float(when["after_s"])}
    return out
