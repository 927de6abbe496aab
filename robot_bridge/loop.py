"""The robot bridge's execution loop: the simulated robot asks the ARTProF server what to
do next, does it, and reports what happened (paper §5, Fig. 11).

One cycle::

    GET  /plans/{id}/next                  → action (type, objectActedOn, toLocation) and
                                              the operator chosen for it (serviceName)
    map the action's role IRIs to scene body ids
    SimRobot.execute(serviceName, {"object": ..., "target": ...})
    SimRobot.perceive()
    POST /plans/{id}/actions/{n}/result    ← status, fresh detections, the robot's state

until the plan is done. The request for a primitive is built only from the step's
knowledge: the operator's ``serviceName`` names the primitive and the action's roles
fill its request (:data:`ROLE_KEYS`); nothing here knows an object or action class.

The bridge talks to the server only through the :mod:`artprof` client. Connection
errors are retried with exponential backoff for a bounded time (:class:`RetryPolicy`);
when the server comes back without the plan (a restart of the in-memory store), the
bridge reports its world again — state, map, a camera frame — and plans anew from
the world as it is now.
"""

from __future__ import annotations

import contextlib
import json
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from artprof import ConflictError, NotFoundError, Prolog, PrologException, TransportError

from .camera_service import CameraService
from .knowledge import ARTPROF, map_message, robot_iri, state_facts, structure_facts
from .sim import Outcome, SimRobot
from .sim.caption import Caption, StepFrames, capture, write_step_picture

T = TypeVar("T")

REPORTED_BY = ARTPROF + "reportedBy"
DETECTION_OF = ARTPROF + "detectionOf"

DEFAULT_TASK = "artprof:TakeAnAppleToPlate"
PERCEPTION_SERVICE = "robot_camera"

ROLE_KEYS: dict[str, str] = {"objectActedOn": "object", "toLocation": "target"}
"""Action role (as ``GET .../next`` names it) → key of the primitive's request."""

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


class BridgeError(RuntimeError):
    """The bridge cannot go on: the server stayed unreachable, or it refused the task."""


@dataclass(frozen=True)
class RetryPolicy:
    """Exponential backoff for connection errors: ``initial`` s, times ``factor`` per
    attempt, at most ``max_delay`` s apart, giving up after ``total`` s of failures."""

    initial: float = 0.05
    factor: float = 2.0
    max_delay: float = 1.0
    total: float = 30.0


@dataclass
class ExecutedStep:
    """One action the robot executed, with body ids in place of IRIs."""

    number: int  # 1-based over the whole run (a run may span several plans)
    plan_id: str
    plan_step: int
    action: str  # local name of the action class
    object: str | None
    target: str | None
    operator: str | None
    service: str | None
    succeeded: bool
    reason: str
    seconds: float
    snapshot: Path | None = None
    details: dict[str, Any] = field(default_factory=dict)
    frames: StepFrames | None = field(default=None, repr=False)  # until captioned

    @property
    def call(self) -> str:
        """``PickingUpAnObject(apple_1)``."""
        args = ", ".join(x for x in (self.object, self.target) if x)
        return f"{self.action}({args})"

    @property
    def label(self) -> str:
        """``PickingUpAnObject(apple_1)``; ``... failed`` when it failed."""
        return self.call + ("" if self.succeeded else " failed")


@dataclass
class RunResult:
    """How a task ended, and what the robot did on the way."""

    scene: str
    status: str  # "succeeded" | "failed"
    reason: str
    steps: list[ExecutedStep]
    plans: list[str]
    seconds: float
    replans: int = 0

    @property
    def succeeded(self) -> bool:
        return self.status == "succeeded"

    @property
    def sequence(self) -> list[str]:
        return [s.label for s in self.steps]


class Bridge:
    """Connects one :class:`SimRobot` to an ARTProF server and runs tasks on it.

    Args:
        client: the :class:`artprof.Prolog` client of the server.
        robot: the simulated robot (the bridge does not close it).
        task: the task class to plan.
        out_dir: where a captioned PNG of each executed step goes (``NN_<Action>.png``,
            ``NN_<Action>_FAILED.png`` for a failed one), also sent to the server for the
            plan's trace; ``None`` for none.
        retry: backoff for connection errors.
        serve_camera: serve the camera as the synchronous perception service.
        max_steps: a run stops (failed) after this many executed steps.
        log: receives one line per event (progress display); ``None`` for silence.
        on_step: called after each step is executed, before it is reported (tests use it
            to disturb the server mid-run).
        camera_address: (host, port, advertised base URL or None) of the camera service
            the server calls for ``comp_object_detect/2``.
    """

    def __init__(
        self,
        client: Prolog,
        robot: SimRobot,
        *,
        task: str = DEFAULT_TASK,
        out_dir: str | Path | None = None,
        retry: RetryPolicy | None = None,
        serve_camera: bool = True,
        camera_address: tuple[str, int, str | None] = ("127.0.0.1", 0, None),
        max_steps: int = 40,
        log: Callable[[str], None] | None = None,
        on_step: Callable[[ExecutedStep], None] | None = None,
    ) -> None:
        self.client = client
        self.robot = robot
        self.task = task
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.retry = retry or RetryPolicy()
        self.max_steps = max_steps
        self.log = log or (lambda line: None)
        self.on_step = on_step
        self.robot_iri = robot_iri(robot)
        # pybullet is not thread-safe: the camera service and the loop share the robot.
        self._sim = threading.RLock()
        self._camera: CameraService | None = None
        self._serve_camera = serve_camera
        self._camera_address = camera_address
        self.iri_of: dict[str, str] = {}  # body id → object IRI (from /detections replies)
        self.body_of: dict[str, str] = {}  # object IRI → body id
        self._reported_holds: str | None = None  # the holds value the server has
        self._owned: set[str] = set()  # objects marked artprof:reportedBy this robot
        self._started = False

    # ------------------------------------------------------------ lifecycle

    def start(self) -> None:
        """Serve the camera, forget what this robot reported in an earlier run, and tell
        the server about the world (map, frame, state)."""
        if self._serve_camera and self._camera is None:
            host, port, advertise = self._camera_address
            self._camera = CameraService(self.perceive, host, port, advertise).start()
        self._call(self._forget_earlier_runs, "forget the knowledge of an earlier run")
        self._call(self._report_world, "report the world")
        self._started = True

    def close(self) -> None:
        """Stop the camera service (the robot and the client belong to the caller)."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    def __enter__(self) -> Bridge:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --------------------------------------------------------------- sensing

    def perceive(self) -> dict[str, Any]:
        """One camera frame (thread-safe: also what the perception service answers)."""
        with self._sim:
            return self.robot.perceive()

    def state(self) -> dict[str, Any]:
        with self._sim:
            return self.robot.state()

    def _ingest(self, message: dict[str, Any]) -> None:
        """POST a Detection3DArray and learn the IRI of each detection's body."""
        reply = self.client.post_detections(message)
        self._learn(message, reply)

    def _learn(self, message: dict[str, Any], reply: dict[str, Any]) -> None:
        detections = message.get("detections", [])
        for obj in reply.get("objects", []):
            index = obj.get("index")
            if isinstance(index, int) and 0 <= index < len(detections):
                body = detections[index].get("id")
                if body:
                    self.iri_of[body] = obj["object"]
                    self.body_of[obj["object"]] = body
        # Mark what this robot reported as its own (artprof:reportedBy), so that its next
        # run can take it back without touching the knowledge others keep on the server.
        new = sorted({o["object"] for o in reply.get("objects", [])} - self._owned)
        if new:
            self.client.assert_triples([(iri, REPORTED_BY, self.robot_iri) for iri in new])
            self._owned.update(new)

    def _forget_earlier_runs(self) -> None:
        """Take back what this robot told the server before — the objects it reported (its
        semantic map and its camera's sightings, with their perception history and the
        links to them) and its own state — in one write: a scene then runs against the
        server as often as wanted, in any order, after any other scene (issue 16)."""
        owner = f"<{REPORTED_BY}> <{self.robot_iri}>"
        found = self.client.sparql(
            "SELECT ?s ?p ?o WHERE { "
            f"{{ ?s {owner} . ?s ?p ?o }} "
            f"UNION {{ ?o {owner} . ?s ?p ?o }} "
            f"UNION {{ ?x {owner} . ?s <{DETECTION_OF}> ?x . ?s ?p ?o }} "
            f"UNION {{ VALUES ?s {{ <{self.robot_iri}> }} ?s ?p ?o }} }}"
        )
        unique: dict[str, tuple[str, str, Any]] = {}
        for binding in found.get("results", {}).get("bindings", []):
            triple = _triple_from_binding(binding)
            unique.setdefault(json.dumps(triple, sort_keys=True), triple)
        if unique:
            with contextlib.suppress(NotFoundError):
                self.client.retract_triples(list(unique.values()))
            self.log(f"  took back {len(unique)} triple(s) this robot reported in an earlier run")
        self._owned.clear()
        self._reported_holds = None

    def _report_world(self) -> None:
        """Map, a first camera frame, the robot's state, and the camera service."""
        self._ingest(map_message(self.robot))
        self._ingest(self.perceive())
        self._replace_facts(
            state_facts(self.robot, self.state(), self.iri_of)
            + structure_facts(self.robot, self.iri_of)
        )
        if self._camera is not None:
            self.client.register_perception_service(PERCEPTION_SERVICE, self._camera.url)

    def _replace_facts(self, facts: list[tuple[str, str, Any]]) -> None:
        """Assert ``facts`` so that each (subject, predicate) has only the new value(s) —
        what a result report does, for the reports outside a plan."""
        pairs = sorted({(s, p) for s, p, _ in facts})
        values = " ".join(f"(<{s}> <{p}>)" for s, p in pairs)
        reply = self.client.sparql(
            f"SELECT ?s ?p ?o WHERE {{ VALUES (?s ?p) {{ {values} }} ?s ?p ?o }}"
        )
        old = [_triple_from_binding(b) for b in reply.get("results", {}).get("bindings", [])]
        if self._reported_holds is not None:
            old.append((self.robot_iri, ARTPROF + "holds", self._reported_holds))
        if old:
            with contextlib.suppress(NotFoundError):
                self.client.retract_triples(old)
        self.client.assert_triples(facts)
        self._reported_holds = _holds(facts)

    # --------------------------------------------------------------- running

    def run(self) -> RunResult:
        """Plan the task and execute it to the end; never raises for a failed step."""
        t0 = time.perf_counter()
        if not self._started:
            self.start()
        steps: list[ExecutedStep] = []
        plans: list[str] = []
        replans = 0
        plan_id = self._call(self._create_plan, "create the plan")
        plans.append(plan_id)
        state = self._next(plan_id)
        while not state.get("done"):
            if len(steps) >= self.max_steps:
                return self._result(
                    "failed", f"stopped after {len(steps)} steps", steps, plans, t0, replans
                )
            step = self._execute(state, plan_id, len(steps) + 1)
            steps.append(step)
            self.log(
                f"  {step.number:2d}. {step.label:<45s} {step.service or '-':<13s} "
                f"{step.seconds * 1000:5.0f} ms  {'' if step.succeeded else step.reason}"
            )
            if self.on_step is not None:
                self.on_step(step)
            try:
                state = self._report(plan_id, state["step"], step)
            except NotFoundError:
                # The plan is gone: the server restarted (empty store) or someone deleted
                # it. Tell the new server what the world is now, and plan from there.
                replans += 1
                self.log("  plan gone on the server: reporting the world again, re-planning")
                self._call(self._report_world, "report the world")
                plan_id = self._call(self._create_plan, "create the plan")
                plans.append(plan_id)
                state = self._next(plan_id)
        return self._result(state["status"], state.get("reason", ""), steps, plans, t0, replans)

    def _result(
        self,
        status: str,
        reason: str,
        steps: list[ExecutedStep],
        plans: list[str],
        t0: float,
        replans: int,
    ) -> RunResult:
        scene = str(self.robot.world.scene["name"])
        self._write_pictures(scene, steps)
        seconds = time.perf_counter() - t0
        return RunResult(scene, status, reason, steps, plans, seconds, replans)

    def _write_pictures(self, scene: str, steps: list[ExecutedStep]) -> None:
        """Caption each step's captured frames (now that N is known), write them as
        ``NN_<Action>.png`` (``NN_<Action>_FAILED.png`` for a failed step) and give each
        to the server for the plan's trace."""
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        for step in steps:
            if step.frames is None:
                continue
            suffix = "" if step.succeeded else "_FAILED"
            name = f"{step.number:02d}_{_UNSAFE.sub('_', step.action)}{suffix}.png"
            caption = Caption(
                scene=scene,
                step=step.number,
                steps=len(steps),
                action=step.call,
                operator=_local(step.operator) if step.operator else None,
                service=step.service,
                succeeded=step.succeeded,
                reason=step.reason,
            )
            step.snapshot = write_step_picture(self.out_dir / name, step.frames, caption)
            step.frames = None  # the pixels are in the file now
            self._send_picture(step.plan_id, step.plan_step, step)

    def _create_plan(self) -> str:
        created = self.client.create_plan(self.task)
        return str(created["id"])

    def _next(self, plan_id: str) -> dict[str, Any]:
        return self._call(lambda: self.client.next_action(plan_id), "ask for the next action")

    def _report(self, plan_id: str, number: int, step: ExecutedStep) -> dict[str, Any]:
        """Report a step's outcome with a fresh frame and the robot's state; the next step."""
        frame = self.perceive()

        def send() -> dict[str, Any]:
            # A frame's new objects get their IRIs here, so the state can name them.
            self._ingest(frame)
            facts = state_facts(self.robot, self.state(), self.iri_of)
            holds = _holds(facts)
            if self._reported_holds is not None and holds != self._reported_holds:
                # "Nothing held" cannot be said as a triple: take the old one back.
                with contextlib.suppress(NotFoundError):
                    self.client.retract_triples(
                        [(self.robot_iri, ARTPROF + "holds", self._reported_holds)]
                    )
            try:
                reply = self.client.report_result(
                    plan_id,
                    number,
                    "succeeded" if step.succeeded else "failed",
                    facts=facts,
                    reason=step.reason or None,
                )
            except ConflictError:
                # The step was already reported: an earlier attempt reached the server but
                # its reply was lost with the connection.
                reply = self.client.next_action(plan_id)
            self._reported_holds = holds
            return reply

        return self._call(send, f"report step {number}")

    def _send_picture(self, plan_id: str, number: int, step: ExecutedStep) -> None:
        """Give the server the step's picture, shown beside the step in the plan's trace.
        A picture is a courtesy: a server that refuses it does not stop the robot."""
        if step.snapshot is None or not step.snapshot.exists():
            return
        try:
            self.client.request(
                "PUT",
                f"/plans/{plan_id}/steps/{number}/picture",
                content=step.snapshot.read_bytes(),
                headers={"Content-Type": "image/png"},
            )
        except (PrologException, TransportError) as exc:
            self.log(f"  the server did not take the picture of step {number}: {exc}")

    # ------------------------------------------------------------- executing

    def _execute(self, state: dict[str, Any], plan_id: str, number: int) -> ExecutedStep:
        """Run the step's primitive; every problem becomes a failed step with a reason."""
        action = state.get("action") or {}
        operator = state.get("operator") or {}
        kind = _local(str(action.get("type", "Action")))
        service = operator.get("serviceName")
        roles: dict[str, str | None] = {}
        request: dict[str, str] = {}
        problem: str | None = None
        for role, key in ROLE_KEYS.items():
            iri = action.get(role)
            if iri is None:
                roles[role] = None
                continue
            body = self._body(iri)
            roles[role] = body if body is not None else _local(iri)
            if body is None:
                problem = problem or f"{role} {iri} is no body this robot knows"
            else:
                request[key] = body
        if not service:
            problem = f"no operator with a serviceName for {kind}"
        t0 = time.perf_counter()
        if problem is not None:
            outcome = Outcome(False, problem)
        else:
            try:
                with self._sim:
                    outcome = self.robot.execute(str(service), request)
            except Exception as exc:  # a primitive's own bug must not kill the loop
                outcome = Outcome(False, f"{service} raised {type(exc).__name__}: {exc}")
        seconds = time.perf_counter() - t0
        step = ExecutedStep(
            number=number,
            plan_id=plan_id,
            plan_step=int(state["step"]),
            action=kind,
            object=roles.get("objectActedOn"),
            target=roles.get("toLocation"),
            operator=operator.get("operator"),
            service=service,
            succeeded=outcome.succeeded,
            reason=outcome.reason,
            seconds=seconds,
            details=dict(outcome.details),
        )
        if self.out_dir is not None:
            # The pixels now, the caption when the run is over (it says "step n of N").
            focus = [body for body in (request.get("object"), request.get("target")) if body]
            with self._sim:
                step.frames = capture(self.robot.world, focus)
        return step

    def _body(self, iri: str) -> str | None:
        """The scene body an object IRI stands for: from the /detections replies, else
        from the object's ``trackingId`` in the knowledge base (the tracking id is the
        body id)."""
        body = self.body_of.get(iri)
        if body is not None:
            return body
        try:
            found = self.client.once(f"rdf('{iri}', artprof:trackingId, literal(Id))")
        except PrologException:
            return None
        value = found.get("Id")
        if isinstance(value, str) and value in self.robot.world.entities:
            self.body_of[iri] = value
            self.iri_of.setdefault(value, iri)
            return value
        return None

    # ------------------------------------------------------------ resilience

    def _call(self, fn: Callable[[], T], what: str) -> T:
        """``fn()``, retrying connection errors with exponential backoff."""
        policy = self.retry
        deadline = time.monotonic() + policy.total
        delay = policy.initial
        while True:
            try:
                return fn()
            except TransportError as exc:
                if time.monotonic() + delay > deadline:
                    raise BridgeError(
                        f"cannot {what}: {self.client.base_url} unreachable for "
                        f"{policy.total:g} s ({exc})"
                    ) from exc
                self.log(f"  server unreachable ({exc.code}); retrying in {delay:.2f} s")
                time.sleep(delay)
                delay = min(delay * policy.factor, policy.max_delay)


def _local(iri: str) -> str:
    return re.split(r"[#/:]", iri)[-1]


def _holds(facts: list[tuple[str, str, Any]]) -> str | None:
    for _, p, o in facts:
        if p == ARTPROF + "holds":
            return str(o)
    return None


def _triple_from_binding(binding: dict[str, Any]) -> tuple[str, str, Any]:
    """A SPARQL JSON result row ``{s, p, o}`` as a client triple."""
    o = binding["o"]
    if o.get("type") == "uri":
        obj: Any = o["value"]
    else:
        obj = {"value": o["value"]}
        if o.get("datatype"):
            obj["datatype"] = o["datatype"]
        if o.get("xml:lang"):
            obj["lang"] = o["xml:lang"]
    return (binding["s"]["value"], binding["p"]["value"], obj)
