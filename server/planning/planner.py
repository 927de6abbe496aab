"""The planner service: independent plans, each one Algorithm-1 run over the knowledge.

Life of a plan (the HTTP layer maps each method to one route):

1. :meth:`Planner.create` reads the task class (:mod:`.tasks`), writes the task instance
   and its step actions to the ``plans`` graph under ``http://artprof.org/kb/plan/<id>/``
   and starts the run, which decides the first step at once.
2. :meth:`Planner.next` returns the current step (the same one until a result comes)
   or, when the run has ended, ``done`` with the status and the reason.
3. :meth:`Planner.report` takes the robot's result for the current step: detections are
   ingested (perception), the action's effects (``action_effect/2``) are applied when
   it succeeded, then the robot's facts (they win: each reported (subject, predicate)
   replaces the values it had); then the run decides the next step.
4. :meth:`Planner.delete` removes the plan and all of its temporary knowledge.

Plans share nothing but the knowledge base: each has its own action individuals,
counters, run and lock, so two plans at once do not interfere. Calls on one plan are
serialised by its lock.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from rdflib import RDF, URIRef
from rdflib import Literal as RDFLiteral
from rdflib.term import Node

from artprof_server.errors import Conflict, InvalidInput, NotFound
from artprof_server.kb import Batch, KnowledgeBase, nodes
from artprof_server.namespaces import ARTPROF
from artprof_server.planning.algorithm import Outcome, PlanResult, PlanRun, Step, plan
from artprof_server.planning.knowledge import KnowledgeDomain, PlanAction, Rules, local_name
from artprof_server.planning.tasks import read_task, step_roles

PlanStatus = Literal["running", "succeeded", "failed"]
# What the planner asks the rules (ontology/rules/planning.pl).
REQUIRED_RULES = (
    ("unmet_precondition", 2),
    ("pre_action_candidate", 4),
    ("action_effect", 2),
    ("resolve_object", 2),
    ("resolve_choice", 3),
)
RankOperators = Callable[[KnowledgeBase, Node, Node], list[Any]]


@dataclass
class IssuedStep:
    """A step handed to the robot, waiting for its result."""

    number: int
    step: Step[PlanAction]
    operator: dict[str, Any] | None
    issued_at: float = field(default_factory=time.time)


@dataclass
class Plan:
    id: str
    task: URIRef
    task_instance: URIRef
    maxlen: int
    retries: int
    domain: KnowledgeDomain
    steps: list[PlanAction]
    run: PlanRun[PlanAction]
    current: IssuedStep | None = None
    result: PlanResult[PlanAction] | None = None
    history: list[dict[str, Any]] = field(default_factory=list)
    numbers: itertools.count[int] = field(default_factory=lambda: itertools.count(1))
    created: float = field(default_factory=time.time)
    # Re-entrant: create() deletes its own plan under this lock when the first decision
    # fails, and delete() takes it so no decision writes after the knowledge is gone.
    lock: threading.RLock = field(default_factory=threading.RLock)

    @property
    def status(self) -> PlanStatus:
        if self.result is None:
            return "running"
        return "succeeded" if self.result.succeeded else "failed"


def _ranked_operator(ranked: Any) -> dict[str, Any]:
    return {
        "operator": str(ranked.operator),
        "similarity": float(ranked.similarity),
        "exact": bool(ranked.exact),
        "serviceName": ranked.service_name,
        "serviceReq": ranked.service_req,
        "serviceRes": ranked.service_res,
        "serviceSrv": ranked.service_srv,
    }


def _count_detections(detections: Any) -> int:
    if detections is None:
        return 0
    if isinstance(detections, dict):
        return len(detections.get("detections") or [])
    return len(getattr(detections, "detections", ()) or ())


def found_name(action: PlanAction) -> str:
    """The action's local name (``NavigatingTo_002``), or its class's before it has one."""
    return local_name(action.iri) if action.iri is not None else local_name(action.cls)


class Planner:
    """Every plan of one server. ``engine`` must have ``rules/planning.pl`` consulted.

    ``perception`` ingests the detections of results (an object with
    ``ingest(message)``; default: the Perception built for ``kb``, or a new one);
    ``rank_operators`` is ``artprof_server.operators.selection.rank_operators`` unless
    given."""

    def __init__(
        self,
        kb: KnowledgeBase,
        engine: Any,
        *,
        max_depth: int = 2,
        retries: int = 3,
        perception: Any | None = None,
        settings: Any | None = None,
        rank_operators: RankOperators | None = None,
        keep_ended: int = 100,
    ) -> None:
        self.kb = kb
        self.rules = Rules(engine, kb)
        # Ended plans kept for their history; the oldest beyond this are forgotten (with
        # their temporary knowledge) when a new plan is made, so a robot that runs for
        # days does not fill the memory with finished plans.
        self.keep_ended = keep_ended
        self.max_depth = max_depth
        self.retries = retries
        self._perception = perception
        self._settings = settings
        self._rank = rank_operators
        self._plans: dict[str, Plan] = {}
        self._lock = threading.Lock()

    # ------------------------------------------------------------- plans

    def create(
        self,
        task: str | URIRef,
        *,
        obj: str | None = None,
        location: str | None = None,
        maxlen: int | None = None,
        retries: int | None = None,
    ) -> dict[str, Any]:
        """Instantiate ``task`` and decide the first step. NotFound for an unknown task
        IRI; InvalidInput for a class that is not a task or an invalid override."""
        for name, arity in REQUIRED_RULES:
            if not self.rules.engine.is_defined(name, arity):
                raise InvalidInput(
                    f"the planning rules are not loaded: {name}/{arity} is undefined "
                    "(consult ontology/rules/planning.pl)",
                    predicate=f"{name}/{arity}",
                )
        task_iri = self._iri(task, "task")
        shape = read_task(self.kb, task_iri)
        if obj is not None:
            shape.roles[ARTPROF.objectActedOn] = self._known(obj, "object")
        if location is not None:
            shape.roles[ARTPROF.toLocation] = self._known(location, "location")
        maxlen = self.max_depth if maxlen is None else maxlen
        retries = self.retries if retries is None else retries
        if maxlen < 0 or retries < 0:
            raise InvalidInput("maxlen and retries must be >= 0")
        self._forget_old_plans()
        plan_id = uuid.uuid4().hex[:12]
        domain = KnowledgeDomain(self.kb, self.rules, plan_id)
        with self.kb.transaction("plans") as batch:
            task_instance = domain.mint(task_iri)
            domain.subjects.add(task_instance)
            batch.add(task_instance, RDF.type, task_iri)
            for prop, value in shape.roles.items():
                batch.add(task_instance, prop, value)
            steps: list[PlanAction] = []
            for cls in shape.steps:
                action = domain.new_action(cls, step_roles(self.kb, cls, shape.roles))
                action.reason = f"step {len(steps) + 1} of {local_name(task_iri)}"
                domain.materialise(action, batch)
                batch.add(task_instance, ARTPROF.subAction, action.iri)
                steps.append(action)
        run = plan(domain, steps, max_depth=maxlen, retries=retries, reason="task step")
        new = Plan(plan_id, task_iri, task_instance, maxlen, retries, domain, steps, run)
        with new.lock:
            with self._lock:
                self._plans[plan_id] = new
            try:
                self._advance(new, None)
            except BaseException:
                self.delete(plan_id)
                raise
        return {
            "id": plan_id,
            "task": str(task_iri),
            "task_instance": str(task_instance),
            "maxlen": maxlen,
            "retries": retries,
            "actions": [self._action_json(a) for a in steps],
        }

    def _forget_old_plans(self) -> None:
        with self._lock:
            ended = [p for p in self._plans.values() if p.status != "running"]
        ended.sort(key=lambda p: p.created)
        for old in ended[: max(0, len(ended) - self.keep_ended)]:
            with contextlib.suppress(NotFound):  # deleted meanwhile by its owner
                self.delete(old.id)

    def next(self, plan_id: str) -> dict[str, Any]:
        """The current step, or ``done`` (repeatable: no state changes)."""
        found = self.get_plan(plan_id)
        with found.lock:
            return self._state(found)

    def report(
        self,
        plan_id: str,
        number: int,
        status: Literal["succeeded", "failed"],
        *,
        detections: Any | None = None,
        facts: list[dict[str, Any]] | None = None,
        reason: str | None = None,
    ) -> dict[str, Any]:
        """Apply the robot's result for step ``number`` and decide the next step.
        Conflict when ``number`` is not the current step (or the plan has ended).
        ``reason`` is the robot's account of the outcome, kept in the history."""
        found = self.get_plan(plan_id)
        with found.lock:
            current = found.current
            if current is None or current.number != number:
                expected = current.number if current is not None else None
                raise Conflict(
                    f"plan {plan_id}: step {number} is not the current step"
                    + (f" (the current step is {expected})" if expected else " (it has ended)"),
                    plan=plan_id,
                    step=number,
                    current=expected,
                )
            triples = self._facts(facts or [])
            action = current.step.action
            outcome = Outcome.SUCCEEDED if status == "succeeded" else Outcome.FAILED
            if detections is not None:
                self._ingest(detections)
            batch = Batch(graph="abox")
            if outcome is Outcome.SUCCEEDED:
                deletions, additions = found.domain.effects(action)
                for pattern in deletions:
                    for t in self.kb.triples(*pattern):
                        batch.remove(*t)
                batch.additions.extend(additions)
            # Robot-reported facts win: each reported (s, p) replaces its old values,
            # and an effect on the same (s, p) is dropped.
            reported = dict.fromkeys((t[0], t[1]) for t in triples)
            for s, p in reported:
                for t in self.kb.triples(s, p, None):
                    batch.remove(*t)
            batch.additions = [t for t in batch.additions if (t[0], t[1]) not in reported]
            batch.additions.extend(triples)
            self.kb.apply(batch)
            found.history.append(
                {
                    "step": current.number,
                    # the action as reported on: its status is this step's outcome
                    "action": {**self._action_json(action), "status": status},
                    "operator": current.operator,
                    "reason": current.step.reason,
                    "depth": current.step.depth,
                    "attempt": current.step.attempt,
                    "status": status,
                    "outcome_reason": reason,
                    "issued_at": current.issued_at,
                    "reported_at": time.time(),
                    "facts": len(triples),
                    "detections": _count_detections(detections),
                }
            )
            self._advance(found, outcome)
            return self._state(found)

    def get(self, plan_id: str) -> dict[str, Any]:
        found = self.get_plan(plan_id)
        with found.lock:
            return {
                **self._summary(found),
                "maxlen": found.maxlen,
                "retries": found.retries,
                "actions": [self._action_json(a) for a in found.steps],
                "inserted": [self._action_json(a) for a in found.domain.actions if a.depth > 0],
                "current": self._state(found),
                "history": list(found.history),
            }

    def list(self) -> list[dict[str, Any]]:
        with self._lock:
            plans = list(self._plans.values())
        return [self._summary(p) for p in plans]

    def delete(self, plan_id: str) -> dict[str, Any]:
        """Forget the plan and remove its temporary knowledge from the plans graph."""
        with self._lock:
            found = self._plans.pop(plan_id, None)
        if found is None:
            raise NotFound(
                f"no plan {plan_id} on this server (a plan lives in the memory of the server "
                "that created it: with several replicas, send its requests there)",
                plan=plan_id,
            )
        with found.lock:
            found.run.close()
            batch = Batch(graph="plans", remove_from="plans")
            for subject in found.domain.subjects:
                batch.removals.extend(self.kb.triples(subject, None, None))
            summary = self.kb.apply(batch)
        return {"id": plan_id, "removed": summary.removed}

    def get_plan(self, plan_id: str) -> Plan:
        with self._lock:
            found = self._plans.get(plan_id)
        if found is None:
            raise NotFound(
                f"no plan {plan_id} on this server (a plan lives in the memory of the server "
                "that created it: with several replicas, send its requests there)",
                plan=plan_id,
            )
        return found

    def close(self) -> None:
        for summary in self.list():
            with contextlib.suppress(NotFound):
                self.delete(summary["id"])

    # ----------------------------------------------------------- internals

    def _advance(self, found: Plan, outcome: Outcome | None) -> None:
        """Mark the current action, run Algorithm 1 to its next step, issue it."""
        domain = found.domain
        domain.forget()
        batch = Batch(graph="plans", remove_from="plans")
        if found.current is not None and outcome is not None:
            action = found.current.step.action
            action.attempts += 1
            domain.set_status(
                action, "succeeded" if outcome is Outcome.SUCCEEDED else "failed", batch
            )
        try:
            step = next(found.run) if outcome is None else found.run.send(outcome)
        except StopIteration as stop:
            found.result = stop.value
            found.current = None
            self._write_dropped(domain, batch)
            self.kb.apply(batch)
            return
        except Exception as exc:
            # A rule raised (a time limit, a broken clause added over HTTP): the run is
            # over. The plan fails with the error as its reason; the caller sees it too.
            message = getattr(exc, "message", None) or f"{type(exc).__name__}: {exc}"
            found.result = PlanResult(False, f"planning stopped by an error: {message}")
            found.current = None
            self._write_dropped(domain, batch)
            self.kb.apply(batch)
            raise
        self._write_dropped(domain, batch)
        action = step.action
        choices = domain.resolve_roles(action, batch)
        if choices:
            # The trace says which individual a class-valued role became, and why.
            step = dataclasses.replace(step, reason=f"{step.reason}; {'; '.join(choices)}")
        domain.set_status(action, "issued", batch)
        self.kb.apply(batch)
        found.current = IssuedStep(next(found.numbers), step, self._operator(action))

    def _write_dropped(self, domain: KnowledgeDomain, batch: Batch) -> None:
        """Pre-actions the run dropped during this decision (their condition came to
        hold): status ``dropped``, and their planReason says why."""
        for action in domain.dropped:
            domain.set_status(action, "dropped", batch)
            if action.iri is not None:
                batch.removals.extend(self.kb.triples(action.iri, ARTPROF.planReason, None))
                batch.add(action.iri, ARTPROF.planReason, RDFLiteral(action.reason))
        domain.dropped.clear()

    def _operator(self, action: PlanAction) -> dict[str, Any] | None:
        rank = self._rank
        if rank is None:
            from artprof_server.operators.selection import rank_operators as rank

            self._rank = rank
        target = action.obj if action.obj is not None else action.cls
        try:
            ranked = rank(self.kb, action.cls, target)
        except NotFound:
            return None  # no operator: the step goes out without one, the robot fails it
        return _ranked_operator(ranked[0]) if ranked else None

    def _ingest(self, detections: Any) -> None:
        perception = self._perception
        if perception is None:
            from artprof_server.perception import Perception

            perception = Perception.of(self.kb)
            if perception is None:
                if self._settings is None:
                    from artprof_server.config import Settings

                    self._settings = Settings()
                perception = Perception(self.kb, self._settings)
            self._perception = perception
        perception.ingest(detections)

    def _facts(self, facts: list[dict[str, Any]]) -> list[tuple[Node, Node, Node]]:
        prefixes = self.kb.prefixes
        out = []
        for i, fact in enumerate(facts):
            obj = fact["object"]
            out.append(
                nodes.triple(
                    fact["subject"],
                    fact["predicate"],
                    obj if isinstance(obj, str) else dict(obj),
                    prefixes,
                    index=i,
                )
            )
        return out

    def _iri(self, text: str | URIRef, what: str) -> URIRef:
        if isinstance(text, URIRef):
            return text
        node = nodes.resource(text, self.kb.prefixes, where=what)
        if not isinstance(node, URIRef):
            raise InvalidInput(f"{what} must be an IRI, not {text!r}")
        return node

    def _known(self, text: str, what: str) -> URIRef:
        node = self._iri(text, what)
        if not self.kb.triples(node, None, None):
            raise NotFound(f"unknown {what} {node}", iri=str(node))
        return node

    def _action_json(self, action: PlanAction) -> dict[str, Any]:
        return {
            "iri": str(action.iri) if action.iri is not None else None,
            "name": found_name(action),
            "type": str(action.cls),
            "objectActedOn": str(action.obj) if action.obj is not None else None,
            "toLocation": str(action.location) if action.location is not None else None,
            "depth": action.depth,
            "status": action.status,
            "reason": action.reason or None,
        }

    def _state(self, found: Plan) -> dict[str, Any]:
        if found.current is None:
            assert found.result is not None
            return {"done": True, "status": found.status, "reason": found.result.reason}
        current = found.current
        return {
            "done": False,
            "status": "running",
            "step": current.number,
            "action": self._action_json(current.step.action),
            "operator": current.operator,
            "reason": current.step.reason,
            "depth": current.step.depth,
            "attempt": current.step.attempt,
        }

    def _summary(self, found: Plan) -> dict[str, Any]:
        return {
            "id": found.id,
            "task": str(found.task),
            "task_instance": str(found.task_instance),
            "status": found.status,
            "reason": found.result.reason if found.result is not None else None,
            "steps": len(found.history) + (found.current is not None),
            "created": found.created,
        }
