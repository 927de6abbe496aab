"""Primitive actions, keyed by the operator's ``serviceName`` (see docs/contracts.md).

Each primitive is ``run(world, request) -> Outcome``. ``request["object"]`` is a scene body
id; ``request["target"]`` (optional) a second one. Success is always decided from the
physics state *after* the motion — positions, contacts, velocities, joint positions — never
from a flag the primitive sets for itself. Preconditions that a real robot would check
before moving (reach, gripper aperture, an approach path through a closed lid) fail early
with a reason that says why.

Adding a primitive::

    from artprof_bridge.sim.primitives import Outcome, register

    @register("wipe_table")
    def wipe_table(world, request):
        ...
        return Outcome(True, "wiped table_1", {"strokes": 3})

The bridge's HTTP loop dispatches on the name, so registering is all that is needed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pybullet as p

from .geometry import Quat, matrix_from_quat, tool_orientation, wrap_angle
from .navigation import Footprint, plan
from .world import Entity, World

PrimitiveFn = Callable[[World, dict[str, Any]], "Outcome"]
PRIMITIVES: dict[str, PrimitiveFn] = {}

LIFT_HEIGHT = 0.15  # how far a pick lifts the object
LIFT_SUCCESS = 0.05  # the object must rise at least this much to count as picked
GRIP_DRIFT = 0.01  # ... and stay within this distance of where the gripper holds it
REACH_TOL = 0.02  # IK/tracking error tolerated at a grasp or pre-grasp pose
GAP = 0.003  # stop the tool this far from the surface before closing the grasp
DEFAULT_STANDOFF = 0.5  # shoulder-to-target distance navigate aims for
REST_SPEED = 0.01  # m/s below which a released object counts as at rest
TRANSFER_CLEARANCE = 0.05  # m above the higher of start and above-target for a transfer
PLACE_DISTANCE = 0.55  # m from the shoulder where put_down prefers to set things on tables
MAX_GOALS_TRIED = 8  # standing poses navigate plans a route to before giving up


@dataclass
class Outcome:
    """Result of a primitive: physics-decided success, a human-readable reason, details."""

    succeeded: bool
    reason: str
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def register(name: str) -> Callable[[PrimitiveFn], PrimitiveFn]:
    """Decorator adding a primitive to ``PRIMITIVES`` under its operator ``serviceName``."""

    def deco(fn: PrimitiveFn) -> PrimitiveFn:
        PRIMITIVES[name] = fn
        return fn

    return deco


def execute(world: World, service_name: str, request: dict[str, Any]) -> Outcome:
    """Dispatch one primitive; unknown names and bad requests become failed Outcomes."""
    fn = PRIMITIVES.get(service_name)
    if fn is None:
        return Outcome(False, f"unknown primitive {service_name!r}", {"known": sorted(PRIMITIVES)})
    steps0 = world.steps
    try:
        outcome = fn(world, dict(request))
    except _Refused as exc:
        outcome = Outcome(False, str(exc), exc.details)
    # Meanwhile someone else may have changed the world (the scene's world events).
    events = world.primitive_done(service_name, request.get("object"))
    if events:
        outcome.details["world_events"] = events
    outcome.details.setdefault("sim_steps", world.steps - steps0)
    outcome.details.setdefault("sim_time", round((world.steps - steps0) * world.dt, 4))
    return outcome


class _Refused(Exception):
    """A precondition failed before (or instead of) moving; becomes a failed Outcome."""

    def __init__(self, reason: str, **details: Any) -> None:
        super().__init__(reason)
        self.details = details


# ------------------------------------------------------------------ helpers
def _entity(world: World, request: dict[str, Any], key: str = "object") -> Entity:
    entity_id = request.get(key)
    if not isinstance(entity_id, str):
        raise _Refused(f"request needs {key!r} (a scene body id)")
    if entity_id not in world.entities:
        raise _Refused(f"no body {entity_id!r} in the scene")
    return world.entities[entity_id]


def _horizontal_unit(v: np.ndarray) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(h)
    return h / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])


def _check_reach(world: World, entity_id: str, point: np.ndarray, what: str = "") -> float:
    """Horizontal distance from the arm's first axis; refuse if beyond the arm reach."""
    sx, sy = world.robot.shoulder_xy()
    dist = math.hypot(point[0] - sx, point[1] - sy)
    reach = world.robot.arm_reach
    if dist > reach:
        raise _Refused(
            f"{entity_id}{what} is {dist:.2f} m away, reach {reach:.2f} m",
            distance=round(dist, 3),
            arm_reach=reach,
        )
    return dist


def _describe(world: World, uid: int, link: int) -> str:
    owner = world.owner.get((uid, link))
    if owner is None:
        return "the robot" if uid in world.robot.robot_uids() else f"body {uid}"
    e = world.entities[owner]
    if e.link < 0 and link >= 0:
        name = e.spec["links"][link]["name"]
        return f"{owner} ({name})"
    return owner


def _check_approach(world: World, entity: Entity, start: np.ndarray, end: np.ndarray) -> None:
    """Refuse if something else lies on the straight approach path to the grasp point.

    This is the honest geometric version of "the lid is in the way": a ray along the
    tool's path must reach the object (or its surface) before touching anything else.
    """
    direction = end - start
    beyond = end + direction / np.linalg.norm(direction) * 0.03
    hits = p.rayTestBatch([start.tolist()], [beyond.tolist()], physicsClientId=world.client)
    uid, link = hits[0][0], hits[0][1]
    if uid < 0 or (uid == entity.uid and link == entity.link):
        return
    blocker = _describe(world, uid, link)
    raise _Refused(
        f"{entity.id} is not reachable: {blocker} blocks the approach",
        blocked_by=world.owner.get((uid, link)),
    )


def _tcp_orientation(world: World, mode: str, d: np.ndarray) -> Quat:
    """Tool orientation for a grasp mode, given the horizontal approach direction ``d``."""
    if mode == "top":
        return tool_orientation([0, 0, -1], d)
    if mode == "side":
        return tool_orientation(d, [0, 0, -1])
    # wide: approach from above-front, 30 degrees below horizontal
    tilt = math.radians(30)
    return tool_orientation(d * math.cos(tilt) + np.array([0, 0, -math.sin(tilt)]), [0, 0, -1])


def _tool_axis(orn: Quat) -> np.ndarray:
    return matrix_from_quat(orn)[:, 2]


def _fail_and_home(world: World, reason: str, **details: Any) -> Outcome:
    world.robot.go_home()
    return Outcome(False, reason, details)


# ------------------------------------------------------------------ picking
GRASPS: dict[str, dict[str, float]] = {
    # pre: distance of the pre-grasp pose from the grasp point along the approach axis.
    # up: extra height of the pre-grasp pose above that line.
    "top": {"pre": 0.12, "up": 0.0},
    "side": {"pre": 0.04, "up": 0.10},
    "wide": {"pre": 0.18, "up": 0.0},
}


def _pick(world: World, request: dict[str, Any], mode: str) -> Outcome:
    robot = world.robot
    entity = _entity(world, request)
    if robot.held is not None:
        raise _Refused(f"the gripper already holds {robot.held}", holds=robot.held)
    if entity.link >= 0 or entity.spec["fixed"]:
        raise _Refused(f"{entity.id} is fixed furniture and cannot be picked")
    pos, _ = world.pose(entity.id)
    _check_reach(world, entity.id, pos)
    lo, hi = world.aabb(entity.id)
    size = hi - lo
    width = float(min(size[0], size[1]))
    opening = robot.wide_opening if mode == "wide" else robot.gripper_opening
    if width > opening:
        raise _Refused(
            f"{entity.id} is {width:.2f} m across; the {mode} grasp opens {opening:.2f} m",
            width=round(width, 3),
            opening=opening,
        )
    if mode == "wide" and width < robot.gripper_opening:
        raise _Refused(
            f"{entity.id} is {width:.2f} m across; the wide grasp closes to "
            f"{robot.gripper_opening:.2f} m at least",
            width=round(width, 3),
        )
    sx, sy = robot.shoulder_xy()
    d = _horizontal_unit(pos - np.array([sx, sy, pos[2]]))
    orn = _tcp_orientation(world, mode, d)
    axis = _tool_axis(orn)
    centre = (lo + hi) / 2
    if mode == "top":
        grasp = np.array([pos[0], pos[1], hi[2] + GAP])
    elif mode == "side":
        # Hold a bottle/cup above its middle, as people do, at its near surface.
        z = lo[2] + 0.6 * size[2]
        grasp = np.array([centre[0], centre[1], z]) - d * (width / 2 + GAP)
    else:
        radius = float(max(size)) / 2
        grasp = centre - axis * (radius + GAP)
    pre = grasp - axis * GRASPS[mode]["pre"] + np.array([0, 0, GRASPS[mode]["up"]])
    # The last part of every approach runs along the tool axis; a side grasp comes down
    # beside the object first (backing straight off would fold the arm too far).
    _check_approach(world, entity, pre, grasp)

    err = robot.move_tcp(pre, orn)
    if err > REACH_TOL:
        return _fail_and_home(
            world,
            f"the arm cannot reach the pre-grasp pose of {entity.id} (error {err:.3f} m)",
            error=err,
        )
    err = robot.move_tcp_linear(grasp, orn)
    if err > REACH_TOL:
        return _fail_and_home(
            world,
            f"the arm cannot reach the grasp pose of {entity.id} (error {err:.3f} m)",
            error=err,
        )
    z_before = float(world.pose(entity.id)[0][2])
    robot.grasp(entity.id, entity.uid, mode)
    hold_offset = float(np.linalg.norm(world.pose(entity.id)[0] - robot.tcp_pose()[0]))

    fault = world.fault_for("pick", entity.id)
    injected: list[str] = []

    def maybe_slip(fraction: float) -> None:
        # The scripted fault: the grasp gives way mid-lift and gravity takes the object.
        if fault and not injected and fraction >= fault["at_fraction"]:
            robot.release()
            injected.append(fault["kind"])

    lift_goal = robot.tcp_pose()[0] + np.array([0, 0, LIFT_HEIGHT])
    robot.move_tcp_linear(lift_goal, orn, on_progress=maybe_slip)
    world.step(48)  # 0.2 s: does the object stay with the gripper?
    obj_now = world.pose(entity.id)[0]
    rise = float(obj_now[2] - z_before)
    drift = abs(float(np.linalg.norm(obj_now - robot.tcp_pose()[0])) - hold_offset)
    details = {
        "rise": round(rise, 4),
        "grip_drift": round(drift, 4),
        "mode": mode,
        "fault": injected[0] if injected else None,
    }
    if rise > LIFT_SUCCESS and drift < GRIP_DRIFT and robot.held == entity.id:
        return Outcome(
            True, f"picked {entity.id} ({mode} grasp), lifted {rise * 100:.1f} cm", details
        )
    robot.release()
    world.step(120)  # let the dropped object come to rest before anyone looks at it
    return _fail_and_home(
        world,
        f"{entity.id} is not in the gripper after the lift: it rose {_cm(rise)} cm and is "
        f"{_cm(drift)} cm from where it was held",
        **details,
    )


def _cm(metres: float) -> str:
    """Centimetres with one decimal, never "-0.0" (a drop of a tenth of a millimetre)."""
    return f"{round(metres * 100, 1) + 0.0:.1f}"


@register("pick_top")
def pick_top(world: World, request: dict[str, Any]) -> Outcome:
    """Top grasp for small objects (apple, orange): descend vertically onto the top."""
    return _pick(world, request, "top")


@register("pick_side")
def pick_side(world: World, request: dict[str, Any]) -> Outcome:
    """Side grasp for upright cylinders (cup, bottle): horizontal approach above the middle."""
    return _pick(world, request, "side")


@register("pick_wide")
def pick_wide(world: World, request: dict[str, Any]) -> Outcome:
    """Wide grasp for large spheres (football, watermelon): oblique approach, wide pre-grasp."""
    return _pick(world, request, "wide")


# ------------------------------------------------------------------ placing
def _support_point(world: World, target: Entity) -> np.ndarray:
    """Where to aim on a target: its centre if small, else the nearest interior point."""
    lo, hi = world.aabb(target.id)
    sx, sy = world.robot.shoulder_xy()
    inset = np.minimum(0.15, (hi[:2] - lo[:2]) / 2)
    x = float(np.clip(sx, lo[0] + inset[0], hi[0] - inset[0]))
    y = float(np.clip(sy, lo[1] + inset[1], hi[1] - inset[1]))
    return np.array([x, y, hi[2]])


def _place_point(world: World, target: Entity) -> np.ndarray:
    """Where to set an object down on a target: its centre if small; on a large surface,
    the point nearest to a comfortable spot in front of the arm (every grasp mode can
    reach ~0.55 m out; closer in, side grasps fold the arm beyond its joint limits)."""
    lo, hi = world.aabb(target.id)
    robot = world.robot
    sx, sy = robot.shoulder_xy()
    px = sx + math.cos(robot.yaw) * PLACE_DISTANCE
    py = sy + math.sin(robot.yaw) * PLACE_DISTANCE
    inset = np.minimum(0.15, (hi[:2] - lo[:2]) / 2)
    x = float(np.clip(px, lo[0] + inset[0], hi[0] - inset[0]))
    y = float(np.clip(py, lo[1] + inset[1], hi[1] - inset[1]))
    return np.array([x, y, hi[2]])


@register("put_down")
def put_down(world: World, request: dict[str, Any]) -> Outcome:
    """Carry the held object over ``target``, lower it, release it and let it settle."""
    robot = world.robot
    if robot.held is None:
        raise _Refused("the gripper is empty")
    held = world.entities[robot.held]
    if request.get("object") not in (None, held.id):
        raise _Refused(f"the gripper holds {held.id}, not {request['object']}", holds=held.id)
    target = _entity(world, request, "target")
    spot = _place_point(world, target)
    if "position" in request:  # an explicit spot on the target, e.g. from the planner
        spot[:2] = [float(v) for v in request["position"][:2]]
    _check_reach(world, target.id, spot)
    mode = robot.grasp_mode or "top"
    sx, sy = robot.shoulder_xy()
    d = _horizontal_unit(spot - np.array([sx, sy, spot[2]]))
    orn = _tcp_orientation(world, mode, d)
    # The object is rigidly attached to the tool: keep its offset in the tool frame.
    tcp, tcp_orn = robot.tcp_pose()
    obj_pos = world.pose(held.id)[0]
    offset_tool = matrix_from_quat(tcp_orn).T @ (obj_pos - tcp)
    lo, _ = world.aabb(held.id)
    bottom_offset = float(obj_pos[2] - lo[2])
    obj_goal = np.array([spot[0], spot[1], spot[2] + bottom_offset + 0.015])
    tcp_goal = obj_goal - matrix_from_quat(orn) @ offset_tool
    above = tcp_goal + np.array([0, 0, 0.12])
    # Lift - transfer - lower: rise to a transfer height first and cross over at it, so the
    # held object does not sweep through whatever stands between here and there.
    transfer_z = max(float(tcp[2]), float(above[2])) + TRANSFER_CLEARANCE
    robot.move_tcp_linear([tcp[0], tcp[1], transfer_z], tcp_orn)
    robot.move_tcp_linear([above[0], above[1], transfer_z], orn, step=0.02)
    err = robot.move_tcp_linear(above, orn)
    if err > REACH_TOL:
        return Outcome(
            False, f"the arm cannot reach above {target.id} (error {err:.3f} m)", {"error": err}
        )
    err = robot.move_tcp_linear(tcp_goal, orn)
    if err > REACH_TOL:
        # Letting go from the wrong place would drop the object; keep holding it.
        robot.move_tcp_linear(above, orn)
        return Outcome(
            False,
            f"the arm cannot lower {held.id} onto {target.id} (error {err:.3f} m)",
            {"error": err},
        )
    robot.release()
    rest_steps = 0
    for _ in range(720):  # up to 3 s to settle
        world.step()
        lin, _ = world.velocity(held.id)
        rest_steps = rest_steps + 1 if np.linalg.norm(lin) < REST_SPEED else 0
        if rest_steps >= 24:
            break
    # Back off along the tool axis, then up, so the gripper does not drag the object.
    tcp_now = robot.tcp_pose()[0]
    robot.move_tcp_linear(tcp_now - _tool_axis(orn) * 0.05 + np.array([0, 0, 0.08]), orn)
    robot.go_home()
    world.step(24)
    return _placement_outcome(world, held, target)


def _placement_outcome(world: World, obj: Entity, target: Entity) -> Outcome:
    """Judge from physics whether ``obj`` rests on/in ``target``."""
    pos = world.pose(obj.id)[0]
    lin, _ = world.velocity(obj.id)
    lo_t, hi_t = world.aabb(target.id)
    lo_o, _ = world.aabb(obj.id)
    inside_xy = bool(lo_t[0] <= pos[0] <= hi_t[0] and lo_t[1] <= pos[1] <= hi_t[1])
    touching = bool(world.contacts(obj.id, target.id))
    resting = bool(np.linalg.norm(lin) < REST_SPEED)
    relation = "in" if pos[2] < hi_t[2] else "on"
    above_top = bool(relation == "in" or lo_o[2] >= hi_t[2] - 0.005)
    details = {
        "relation": relation,
        "position": [round(float(v), 4) for v in pos],
        "speed": round(float(np.linalg.norm(lin)), 4),
        "inside_footprint": inside_xy,
        "touching": touching,
        "above_top": above_top,
    }
    if inside_xy and touching and resting and above_top:
        return Outcome(True, f"{obj.id} rests {relation} {target.id}", details)
    why = [
        w
        for w, ok in (
            ("outside the footprint", inside_xy),
            ("not touching", touching),
            ("still moving", resting),
            ("below its top", above_top),
        )
        if not ok
    ]
    return Outcome(False, f"{obj.id} did not end up on {target.id}: {', '.join(why)}", details)


# --------------------------------------------------------------- navigation
def _articulated(world: World, entity: Entity) -> tuple[int, dict[str, Any]] | None:
    """(link index, link spec) of the joint that opens this entity, if any."""
    if entity.link >= 0:
        return entity.link, entity.spec
    if entity.child_links:
        index = entity.child_links[0]
        return index, entity.spec["links"][index]
    return None


def _handle_world(world: World, entity: Entity) -> np.ndarray | None:
    art = _articulated(world, entity)
    if art is None or "handle" not in art[1]:
        return None
    index, link = art
    ls = p.getLinkState(
        entity.uid, index, computeForwardKinematics=True, physicsClientId=world.client
    )
    pos, _ = p.multiplyTransforms(ls[4], ls[5], link["handle"], [0, 0, 0, 1])
    return np.array(pos)


def _approach_direction(world: World, entity: Entity) -> np.ndarray | None:
    """Fixed approach direction for articulated furniture: stand where the handle is."""
    art = _articulated(world, entity)
    if art is None:
        return None
    index, link = art
    if "approach" in link:  # given in the scene (a door on a vertical hinge)
        _, body_orn = p.getBasePositionAndOrientation(entity.uid, physicsClientId=world.client)
        return _horizontal_unit(matrix_from_quat(body_orn) @ np.asarray(link["approach"]))
    ls = p.getLinkState(
        entity.uid, index, computeForwardKinematics=True, physicsClientId=world.client
    )
    rot = matrix_from_quat(ls[5])
    if link["joint"]["type"] == "prismatic":
        outward = rot @ np.asarray(link["joint"]["axis"], dtype=float)
    elif "handle" in link:
        outward = rot @ np.asarray(link["handle"], dtype=float)  # hinge → handle
    else:
        return None
    return -_horizontal_unit(outward)  # the robot moves against the outward direction


def _obstacles(world: World, exclude: set[str]) -> list[list[float]]:
    """Footprints (xmin, ymin, xmax, ymax) of everything the base could bump into.

    Drawers count at their fully open extent, so the robot does not park where a drawer
    it is about to open would hit it.
    """
    base_top = world.robot.base_size[2] + 0.05
    margin = 0.03
    out = []
    for eid, e in world.entities.items():
        if eid in exclude or (e.parent in exclude and e.link >= 0):
            continue
        lo, hi = world.aabb(eid)
        if lo[2] > base_top:
            continue  # objects on tables are above the base: the table itself counts
        lo, hi = lo.copy(), hi.copy()
        if e.joint is not None and e.joint["type"] == "prismatic" and e.link >= 0:
            rot = matrix_from_quat(world.pose(eid)[1])
            travel = e.joint["open"] - world.joint_position(eid)
            shift = rot @ np.asarray(e.joint["axis"]) * max(travel, 0.0)
            lo, hi = np.minimum(lo, lo + shift), np.maximum(hi, hi + shift)
        out.append([lo[0] - margin, lo[1] - margin, hi[0] + margin, hi[1] + margin])
    return out


def _nav_reference(world: World, entity: Entity) -> np.ndarray:
    handle = _handle_world(world, entity)
    return handle if handle is not None else _support_point(world, entity)


def _goal_candidates(
    world: World,
    footprint: Footprint,
    fixed_dir: np.ndarray | None,
    ref: np.ndarray,
    standoff: float,
) -> list[tuple[float, float, float]]:
    """Free base poses facing ``ref`` with the shoulder at ``standoff`` (or a bit more);
    ``fixed_dir``: the direction articulated furniture must be worked from."""
    robot = world.robot
    sx, sy = robot.shoulder_xy()
    base_dir = (
        fixed_dir if fixed_dir is not None else _horizontal_unit(ref - np.array([sx, sy, ref[2]]))
    )
    base_angle = math.atan2(base_dir[1], base_dir[0])
    mount = robot.arm_mount[0]
    turns = [0, 15, -15, 30, -30, 45, -45, 60, -60, 90, -90, 120, -120, 150, -150, 180]
    if fixed_dir is not None:
        turns = [t for t in turns if abs(t) <= 30]  # articulated furniture: stay in front
    poses = []
    for turn_deg in turns:
        angle = base_angle + math.radians(turn_deg)
        u = np.array([math.cos(angle), math.sin(angle)])
        for dist in np.arange(standoff, robot.arm_reach - 0.02, 0.04):
            x, y = ref[:2] - u * (dist + mount)
            poses.append((float(x), float(y), angle))
    if not poses:
        return []
    free = footprint.free(np.array(poses))
    return [pose for pose, ok in zip(poses, free, strict=True) if ok]


@register("navigate")
def navigate(world: World, request: dict[str, Any]) -> Outcome:
    """Drive the base to face ``object`` at a standoff that puts it within arm reach.

    The base is kinematic (interpolated in small steps with physics stepping between), so
    the planner keeps its footprint off the furniture instead of relying on contacts.
    ``request["standoff"]`` (m, shoulder to target) overrides the scene's/default 0.5 m.
    """
    robot = world.robot
    reach = robot.arm_reach
    target = request.get("object")
    if isinstance(target, str) and target not in world.entities and target in world.departed:
        # Taken away by someone else: the robot drives to where it believed it was (its
        # camera then shows the place without it).
        name = f"where {target} was"
        ref, fixed_dir, exclude = world.departed[target], None, set()
        standoff = float(request.get("standoff", DEFAULT_STANDOFF))
    else:
        entity = _entity(world, request)
        name = entity.id
        standoff = float(request.get("standoff", entity.spec.get("standoff", DEFAULT_STANDOFF)))
        ref = _nav_reference(world, entity)
        fixed_dir = _approach_direction(world, entity)
        exclude = {entity.id} if entity.link >= 0 else set()
    standoff = min(standoff, reach - 0.04)
    if robot.held:
        exclude.add(robot.held)
    start = (robot.x, robot.y, robot.yaw)
    footprint = Footprint(robot.base_size[0], robot.base_size[1], _obstacles(world, exclude))
    footprint = footprint.drop_overlapping(start)
    candidates = _goal_candidates(world, footprint, fixed_dir, ref, standoff)
    if not candidates:
        raise _Refused(f"no free place to stand within reach of {name}")
    path = None
    for detour in (False, True):  # direct routes to every goal first: they are cheap
        for goal in candidates[:MAX_GOALS_TRIED]:
            path = plan(footprint, start, goal, detour=detour)
            if path:
                break
        if path:
            break
    if path is None:
        raise _Refused(f"no collision-free path to {name}", goal=candidates[0])
    if robot.held:
        _carry_posture(world)
    else:
        robot.go_home()
    robot.drive_base(path)
    world.step(24)
    sx, sy = robot.shoulder_xy()
    dist = math.hypot(ref[0] - sx, ref[1] - sy)
    facing = math.degrees(abs(wrap_angle(math.atan2(ref[1] - sy, ref[0] - sx) - robot.yaw)))
    details = {
        "base": {"x": robot.x, "y": robot.y, "yaw": robot.yaw},
        "distance": round(dist, 3),
        "facing_error_deg": round(facing, 1),
        "waypoints": len(path),
    }
    if dist <= reach and facing < 10.0:
        return Outcome(True, f"at {name}: {dist:.2f} m away, reach {reach:.2f} m", details)
    return Outcome(False, f"stopped {dist:.2f} m from {name} (reach {reach:.2f} m)", details)


def _carry_posture(world: World) -> None:
    """Pull the held object in over the base front, high above table tops, for driving."""
    robot = world.robot
    sx, sy = robot.shoulder_xy()
    fwd = np.array([math.cos(robot.yaw), math.sin(robot.yaw), 0.0])
    orn = _tcp_orientation(world, robot.grasp_mode or "top", fwd)
    robot.move_tcp(np.array([sx, sy, 0.0]) + fwd * 0.35 + np.array([0, 0, 1.05]), orn)


# ----------------------------------------------------------------- opening
def _open(world: World, request: dict[str, Any], joint_type: str, opening: bool = True) -> Outcome:
    """Shared body of open_box_lid / open_drawer / close_drawer: hook the handle, the
    motor drives the joint to its open position (``opening``) or back to its initial,
    closed one, the tool riding on the handle."""
    robot = world.robot
    entity = _entity(world, request)
    verb = "open" if opening else "close"
    art = _articulated(world, entity)
    if art is None or art[1]["joint"]["type"] != joint_type:
        kind = "hinged lid" if joint_type == "revolute" else "drawer"
        raise _Refused(f"{entity.id} has no {kind} to {verb}")
    index, link = art
    joint = link["joint"]
    if robot.held is not None:
        raise _Refused(f"the gripper holds {robot.held}; put it down first", holds=robot.held)
    if bool(world.is_open(entity.id)) == opening:
        return Outcome(
            True,
            f"{entity.id} is already {'open' if opening else 'closed'}",
            {"joint_position": world.joint_position(entity.id)},
        )
    handle = _handle_world(world, entity)
    if handle is None:
        raise _Refused(f"{entity.id} has no handle in the scene file")
    _check_reach(world, entity.id, handle, "'s handle")
    sx, sy = robot.shoulder_xy()
    d = _horizontal_unit(handle - np.array([sx, sy, handle[2]]))
    if joint_type == "revolute":
        # A lid handle is hooked from above.
        orn = _tcp_orientation(world, "top", d)
    else:
        # A drawer handle sits under the cabinet top: come in obliquely (45 degrees down)
        # so the wrist stays clear of the top's front edge.
        orn = tool_orientation(d * math.cos(math.pi / 4) + np.array([0, 0, -0.7071]), [0, 0, -1])
    axis = _tool_axis(orn)
    hook = -axis * 0.02  # the TCP stops 2 cm short of the handle's centre, on its surface
    err = robot.move_tcp(handle + hook - axis * 0.10, orn)
    if err > REACH_TOL:
        return _fail_and_home(
            world, f"the arm cannot reach {entity.id}'s handle (error {err:.3f} m)", error=err
        )
    robot.move_tcp_linear(handle + hook, orn)
    # The tool hooks the handle: the arm now follows the handle while the joint is driven,
    # so arm-link contacts are switched off for the moving link only.
    robot.set_link_collision(entity.uid, index, enabled=False)
    q0 = world.joint_position(entity.id) or 0.0
    q_open = joint["open"] if opening else joint["initial"]  # where the joint is driven
    # Follow the handle only while it moves in a way a top hook can track (a lid past
    # ~70 degrees swings over towards the hinge; the motor finishes that part alone).
    follow_until = q0 + (q_open - q0) * (0.7 if joint_type == "revolute" else 1.0)
    speed = 0.8 if joint_type == "revolute" else 0.15  # rad/s or m/s
    n = max(1, math.ceil(abs(q_open - q0) / (speed * world.dt)))
    following = True
    for k in range(1, n + 1):
        target = q0 + (q_open - q0) * k / n
        world.hold_joint(entity.uid, index, target, joint["drive_force"])
        world.step()
        if following and k % 6 == 0:
            q = world.joint_position(entity.id) or 0.0
            if (q - follow_until) * np.sign(q_open - q0) >= 0:
                following = False
                robot.move_tcp_linear(robot.tcp_pose()[0] + np.array([0, 0, 0.08]), orn)
            else:
                h = _handle_world(world, entity)
                if h is not None:
                    robot._command(robot.solve_ik(h + hook, orn))
    world.hold_joint(entity.uid, index, q_open, joint["drive_force"])
    world.step(120)
    if following:
        robot.move_tcp_linear(robot.tcp_pose()[0] + np.array([0, 0, 0.08]), orn)
    robot.go_home()
    robot.set_link_collision(entity.uid, index, enabled=True)
    q = world.joint_position(entity.id) or 0.0
    if not opening:
        # Closed: the motor keeps it shut with the latch force, as at the start.
        world.hold_joint(entity.uid, index, joint["initial"], joint["hold_force"])
    details = {"joint_position": round(q, 4), "target": q_open}
    threshold = joint["initial"] + joint["open_threshold"] * (joint["open"] - joint["initial"])
    if bool(world.is_open(entity.id)) == opening:
        state = "open" if opening else "closed"
        return Outcome(True, f"{entity.id} is {state} (joint at {q:.2f})", details)
    need = f"needs {threshold:.2f}" if opening else f"must be below {threshold:.2f}"
    return Outcome(False, f"{entity.id} did not {verb}: joint at {q:.2f}, {need}", details)


@register("open_box_lid")
def open_box_lid(world: World, request: dict[str, Any]) -> Outcome:
    """Open a hinged lid: hook the handle from above; the hinge motor swings the lid open."""
    return _open(world, request, "revolute")


@register("open_drawer")
def open_drawer(world: World, request: dict[str, Any]) -> Outcome:
    """Pull a drawer out along its prismatic joint, the tool riding on the handle."""
    return _open(world, request, "prismatic")


@register("close_drawer")
def close_drawer(world: World, request: dict[str, Any]) -> Outcome:
    """Push a drawer back in along its prismatic joint, the tool riding on the handle."""
    return _open(world, request, "prismatic", opening=False)


__all__ = ["PRIMITIVES", "Outcome", "execute", "register"]
