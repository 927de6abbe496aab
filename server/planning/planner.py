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

**One transaction per step.** Creating a plan, and each reported result (its
detections, the action's effects, the robot's facts and the next decision), is one
:meth:`KnowledgeBase.atomic` section: one batch in the log, applied whole or not at
all. **Plans are knowledge** (:mod:`.state`): the header and every decision are stored
in the plans graph with the step, so a plan survives a restart on a durable store and
any replica of a shared store can read and step it; the run in memory is only a cache,
rebuilt from the knowledge whenever it is missing or behind (another replica stepped
the plan), and thrown away when a step fails.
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
from typing import Any

from rdflib import RDF, URIRef
from rdflib import Literal as RDFLiteral
from rdflib.term import Node

from artprof_server.errors import Conflict, InvalidInput, NotFound
from artprof_server.kb import Batch, KnowledgeBase, nodes
from artprof_server.kb.ontology import local_name
from artprof_server.namespaces import ARTPROF
from artprof_server.operators.selection import RankedOperator, rank_operators
from artprof_server.perception import Perception
from artprof_server.perception.messages import Detection3DArray
from artprof_server.planning import state
from artprof_server.planning.algorithm import Outcome, PlanResult, PlanRun, Step, plan
from artprof_server.planning.knowledge import KnowledgeDomain, PlanAction, Rules
from artprof_server.planning.results import (
    ActionSnapshot,
    ActionStatus,
    CreatedPlan,
    DeletedPlan,
    IssuedStep,
    PlanDetail,
    PlanState,
    PlanStatus,
    PlanSummary,
    StepOutcome,
    StepRecord,
)
from artprof_server.planning.tasks import read_task, step_roles
from artprof_server.query import Engine, hints

# What the planner asks the rules (ontology/rules/planning.pl).
REQUIRED_RULES = (
    ("unmet_precondition", 2),
    ("pre_action_candidate", 4),
    ("action_effect", 2),
    ("resolve_object", 2),
    ("resolve_choice", 3),
)
RankOperators = Callable[[KnowledgeBase, Node, Node], list[RankedOperator]]


@dataclass(frozen=True, slots=True)
class _Current:
    """The step handed to the robot, waiting for its result (with its live action)."""

    number: int
    step: Step[PlanAction]
    operator: RankedOperator | None
    issued_at: float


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
    current: _Current | None = None
    result: PlanResult[PlanAction] | None = None
    history: list[StepRecord] = field(default_factory=list)
    numbers: itertools.count[int] = field(default_factory=lambda: itertools.count(1))
    created: float = field(default_factory=time.time)
    decisions: int = 0  # decisions stored in the knowledge (and replayed into ``run``)
    # Re-entrant: create() deletes its own plan under this lock when the first decision
    # fails, and delete() takes it so no decision writes after the knowledge is gone.
    lock: threading.RLock = field(default_factory=threading.RLock)

    @property
    def status(self) -> PlanStatus:
        if self.result is None:
            return "running"
        return "succeeded" if self.result.succeeded else "failed"


def _count_detections(detections: Detection3DArray | None) -> int:
    return len(detections.detections) if detections is not None else 0


def found_name(action: PlanAction) -> str:
    """The action's local name (``NavigatingTo_002``), or its class's before it has one."""
    return local_name(action.iri) if action.iri is not None else local_name(action.cls)


class Planner:
    """Every plan of one server. ``engine`` must have ``rules/planning.pl`` consulted.

    ``perception`` (the server's one :class:`Perception`) ingests the detections of
    results; ``rank_operators`` chooses each step's operator (the similarity model of
    :mod:`artprof_server.operators.selection` unless given)."""

    def __init__(
        self,
        kb: KnowledgeBase,
        engine: Engine,
        perception: Perception,
        *,
        max_depth: int = 2,
        retries: int = 3,
        rank_operators: RankOperators = rank_operators,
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
        self.perception = perception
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
    ) -> CreatedPlan:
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
        subject = state.plan_subject(plan_id)
        domain.subjects.add(subject)
        with self.kb.atomic():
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
                    assert action.iri is not None  # materialised: it has its individual
                    batch.add(task_instance, ARTPROF.subAction, action.iri)
                    steps.append(action)
                new = Plan(
                    plan_id,
                    task_iri,
                    task_instance,
                    maxlen,
                    retries,
                    domain,
                    steps,
                    plan(domain, steps, max_depth=maxlen, retries=retries, reason="task step"),
                )
                batch.add(subject, RDF.type, state.PLAN_CLASS)
                batch.add(subject, state.PLAN_HEADER, state.encode(self._header(new, shape.roles)))
            with new.lock:
                error = self._advance(new, None)
                if error is not None:
                    raise error  # the first decision failed: the plan is never made
        with self._lock:
            self._plans[plan_id] = new
        return CreatedPlan(
            id=plan_id,
            task=task_iri,
            task_instance=task_instance,
            maxlen=maxlen,
            retries=retries,
            actions=tuple(self._snapshot(a) for a in steps),
        )

    def _header(self, new: Plan, roles: dict[URIRef, Node]) -> dict[str, Any]:
        return {
            "id": new.id,
            "task": str(new.task),
            "task_instance": str(new.task_instance),
            "roles": state.nodes_to_json(roles),
            "maxlen": new.maxlen,
            "retries": new.retries,
            "created": new.created,
            "steps": [[str(a.cls), state.nodes_to_json(a.roles), a.reason] for a in new.steps],
        }

    def _forget_old_plans(self) -> None:
        ended = [p for p in self._all_plans() if p.status != "running"]
        ended.sort(key=lambda p: p.created)
        for old in ended[: max(0, len(ended) - self.keep_ended)]:
            with contextlib.suppress(NotFound):  # deleted meanwhile by its owner
                self.delete(old.id)

    def next(self, plan_id: str) -> PlanState:
        """The current step, or ``done`` (repeatable: no state changes)."""
        found = self.get_plan(plan_id)
        with found.lock:
            return self._state(found)

    def report(
        self,
        plan_id: str,
        number: int,
        status: StepOutcome,
        *,
        detections: Detection3DArray | None = None,
        facts: list[dict[str, Any]] | None = None,
        reason: str | None = None,
    ) -> PlanState:
        """Apply the robot's result for step ``number`` and decide the next step.
        Conflict when ``number`` is not the current step (or the plan has ended).
        ``reason`` is the robot's account of the outcome, kept in the history."""
        triples = self._facts(facts or [])
        for _attempt in range(3):
            found = self.get_plan(plan_id)
            with found.lock:
                try:
                    return self._step(found, number, status, detections, triples, reason)
                except _SteppedElsewhere:
                    continue  # another replica (or thread) stepped it first: read it again
        raise Conflict(
            f"plan {plan_id} is being stepped elsewhere at the same time; try again",
            plan=plan_id,
            step=number,
        )

    def _step(
        self,
        found: Plan,
        number: int,
        status: StepOutcome,
        detections: Detection3DArray | None,
        triples: list[tuple[Node, Node, Node]],
        reason: str | None,
    ) -> PlanState:
        """One reported result as one transaction: detections, effects, facts, the
        decision and its record in the plans graph."""
        perception = self.perception if detections is not None else None
        ingesting = perception.lock if perception is not None else contextlib.nullcontext()
        error: BaseException | None = None
        try:
            with ingesting, self.kb.atomic():
                if self._stored_decisions(found.id) != found.decisions:
                    raise _SteppedElsewhere
                current = found.current
                if current is None or current.number != number:
                    expected = current.number if current is not None else None
                    raise Conflict(
                        f"plan {found.id}: step {number} is not the current step"
                        + (f" (the current step is {expected})" if expected else " (it has ended)"),
                        plan=found.id,
                        step=number,
                        current=expected,
                    )
                action = current.step.action
                outcome = Outcome.SUCCEEDED if status == "succeeded" else Outcome.FAILED
                if detections is not None:
                    self.perception.ingest(detections)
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
                entry = StepRecord(
                    step=current.number,
                    # the action as reported on: its status is this step's outcome
                    action=self._snapshot(action, status),
                    operator=current.operator,
                    reason=current.step.reason,
                    depth=current.step.depth,
                    attempt=current.step.attempt,
                    status=status,
                    outcome_reason=reason,
                    issued_at=current.issued_at,
                    reported_at=time.time(),
                    facts=len(triples),
                    detections=_count_detections(detections),
                )
                found.history.append(entry)
                error = self._advance(found, outcome, entry)
        except BaseException as exc:
            if not isinstance(exc, Conflict | _SteppedElsewhere):
                # Nothing of the step was applied, but the run in memory moved on: throw
                # it away (the next call rebuilds the plan from the knowledge).
                self._evict(found)
                if perception is not None:
                    perception.resync()
            raise
        if error is not None:
            raise error  # the plan ended with it (stored); the caller sees it too
        return self._state(found)

    def get(self, plan_id: str) -> PlanDetail:
        found = self.get_plan(plan_id)
        with found.lock:
            return PlanDetail(
                summary=self._summary(found),
                maxlen=found.maxlen,
                retries=found.retries,
                actions=tuple(self._snapshot(a) for a in found.steps),
                inserted=tuple(self._snapshot(a) for a in found.domain.actions if a.depth > 0),
                current=self._state(found),
                history=tuple(found.history),
            )

    def summaries(self) -> list[PlanSummary]:
        return [self._summary(p) for p in self._all_plans()]

    def _all_plans(self) -> list[Plan]:
        """Every plan stored in the knowledge (rebuilt where not in memory)."""
        plans = []
        for subject in self.kb.subjects(RDF.type, state.PLAN_CLASS):
            with contextlib.suppress(NotFound):  # deleted meanwhile
                plans.append(self.get_plan(state.plan_id_of(subject)))
        plans.sort(key=lambda p: p.created)
        return plans

    def delete(self, plan_id: str) -> DeletedPlan:
        """Forget the plan and remove its temporary knowledge from the plans graph."""
        found = self.get_plan(plan_id)
        with found.lock:
            found.run.close()
            self._evict(found)
            batch = Batch(graph="plans", remove_from="plans")
            for subject in found.domain.subjects:
                batch.removals.extend(self.kb.triples(subject, None, None))
            summary = self.kb.apply(batch)
        return DeletedPlan(id=plan_id, removed=summary.removed)

    def get_plan(self, plan_id: str) -> Plan:
        """The plan as stored in the knowledge: the one in memory when it is up to date,
        else rebuilt by replaying its stored decisions. NotFound when there is none."""
        subject = state.plan_subject(plan_id)
        with self.kb.lock:
            header = self.kb.value(subject, state.PLAN_HEADER)
            decisions = self.kb.objects(subject, state.PLAN_DECISION)
        if header is None:
            raise NotFound(f"no plan {plan_id}", plan=plan_id)
        with self._lock:
            cached = self._plans.get(plan_id)
        if cached is not None and cached.decisions == len(decisions):
            return cached
        rebuilt = self._restore(
            state.decode(header, f"header of plan {plan_id}"),
            sorted(
                (state.decode(d, f"decision of plan {plan_id}") for d in decisions),
                key=lambda d: int(d["n"]),
            ),
        )
        with self._lock:
            now = self._plans.get(plan_id)
            if now is not None and now.decisions >= rebuilt.decisions:
                return now
            self._plans[plan_id] = rebuilt
        return rebuilt

    def _stored_decisions(self, plan_id: str) -> int:
        return len(self.kb.objects(state.plan_subject(plan_id), state.PLAN_DECISION))

    def _evict(self, found: Plan) -> None:
        with self._lock:
            if self._plans.get(found.id) is found:
                del self._plans[found.id]

    def close(self) -> None:
        """Stop the runs in memory. The plans stay in the knowledge (a durable store
        keeps them for the next start)."""
        with self._lock:
            plans = list(self._plans.values())
            self._plans.clear()
        for found in plans:
            with found.lock:
                found.run.close()

    def _restore(self, header: dict[str, Any], decisions: list[dict[str, Any]]) -> Plan:
        """A plan rebuilt from its stored header and decisions (see :mod:`.state`)."""
        plan_id = str(header["id"])
        domain = KnowledgeDomain(self.kb, self.rules, plan_id)
        domain.subjects.add(state.plan_subject(plan_id))
        task = URIRef(header["task"])
        task_instance = domain.mint(task)
        if str(task_instance) != header["task_instance"]:
            raise state.ReplayMismatch(
                f"plan {plan_id}: its task instance would be {task_instance}, stored "
                f"{header['task_instance']}"
            )
        domain.subjects.add(task_instance)
        scratch = Batch(graph="plans")  # what is materialised is in the knowledge already
        steps: list[PlanAction] = []
        for cls, roles, reason in header["steps"]:
            action = domain.new_action(URIRef(cls), state.nodes_from_json(roles))
            action.reason = reason
            domain.materialise(action, scratch)
            steps.append(action)
        maxlen, retries = int(header["maxlen"]), int(header["retries"])
        restored = Plan(
            plan_id,
            task,
            task_instance,
            maxlen,
            retries,
            domain,
            steps,
            plan(domain, steps, max_depth=maxlen, retries=retries, reason="task step"),
            created=float(header["created"]),
        )
        for decision in decisions:
            if decision.get("history") is not None:
                restored.history.append(state.record_from_json(decision["history"]))
            outcome = decision.get("outcome")
            self._advance(
                restored, Outcome(outcome) if outcome is not None else None, replay=decision
            )
        return restored

    # ----------------------------------------------------------- internals

    def _advance(
        self,
        found: Plan,
        outcome: Outcome | None,
        history: StepRecord | None = None,
        *,
        replay: dict[str, Any] | None = None,
    ) -> BaseException | None:
        """Mark the current action, run Algorithm 1 to its next step, issue it, and
        store the decision (one plans batch). Returns the error that stopped the run
        (stored as the plan's failure; the caller raises it once the step is
        committed). ``replay``: a stored decision to replay instead — its answers feed
        the run and nothing is written."""
        domain = found.domain
        domain.forget()
        batch = Batch(graph="plans", remove_from="plans")
        if found.current is not None and outcome is not None:
            action = found.current.step.action
            action.attempts += 1
            domain.set_status(
                action, "succeeded" if outcome is Outcome.SUCCEEDED else "failed", batch
            )
            if replay is None:
                # The rules deciding the next step read this outcome from the knowledge
                # (opened_by_plan/3: an opening of this plan that succeeded): write it
                # first, in the same transaction as the rest of the step.
                self.kb.apply(batch)
                batch = Batch(graph="plans", remove_from="plans")
        if replay is not None:
            # A decision that ended in an error is not re-run (its answers stop short).
            stopped = replay.get("error") is not None
            domain.trace.start_replay([] if stopped else replay.get("trace", []))
        error: BaseException | None = None
        step: Step[PlanAction] | None = None
        try:
            if replay is not None and replay.get("error") is not None:
                raise _StoredError(str(replay["error"]))
            step = next(found.run) if outcome is None else found.run.send(outcome)
        except StopIteration as stop:
            found.result = stop.value
        except Exception as exc:
            # A rule raised (a time limit, a broken clause added over HTTP): the run is
            # over. The plan fails with the error as its reason; the caller sees it too.
            message = getattr(exc, "message", None) or f"{type(exc).__name__}: {exc}"
            if isinstance(exc, _StoredError):
                message = str(exc)
            else:
                error = exc
            found.result = PlanResult(False, f"planning stopped by an error: {message}")
            found.run.close()
        self._write_dropped(domain, batch)
        decision: dict[str, Any] = {
            "n": found.decisions,
            "outcome": outcome.value if outcome is not None else None,
            "history": state.record_to_json(history) if history is not None else None,
            "error": None,
            "issued": None,
        }
        if step is None:
            found.current = None
            if error is not None and found.result is not None:
                decision["error"] = found.result.reason.removeprefix(
                    "planning stopped by an error: "
                )
        else:
            action = step.action
            if replay is None:
                choices = domain.resolve_roles(action, batch)
                if choices:
                    # The trace says which individual a class-valued role became, and why.
                    step = dataclasses.replace(step, reason=f"{step.reason}; {'; '.join(choices)}")
                operator = self._operator(action)
                issued_at = time.time()
            else:
                issued = replay["issued"]
                action.roles = state.nodes_from_json(issued["roles"])
                step = dataclasses.replace(step, reason=issued["reason"])
                operator = state.operator_from_json(issued["operator"], action.cls)
                issued_at = float(issued["issued_at"])
            domain.set_status(action, "issued", batch)
            found.current = _Current(next(found.numbers), step, operator, issued_at)
            decision["issued"] = {
                "roles": state.nodes_to_json(action.roles),
                "reason": step.reason,
                "operator": state.operator_to_json(operator) if operator is not None else None,
                "issued_at": issued_at,
            }
        found.decisions += 1
        if replay is not None:
            domain.trace.end_replay()
            return None
        decision["trace"] = domain.trace.take_recorded()
        batch.add(state.plan_subject(found.id), state.PLAN_DECISION, state.encode(decision))
        self.kb.apply(batch)
        return error

    def _write_dropped(self, domain: KnowledgeDomain, batch: Batch) -> None:
        """Pre-actions the run dropped during this decision (their condition came to
        hold): status ``dropped``, and their planReason says why."""
        for action in domain.dropped:
            domain.set_status(action, "dropped", batch)
            if action.iri is not None:
                batch.removals.extend(self.kb.triples(action.iri, ARTPROF.planReason, None))
                batch.add(action.iri, ARTPROF.planReason, RDFLiteral(action.reason))
        domain.dropped.clear()

    def _operator(self, action: PlanAction) -> RankedOperator | None:
        target = action.obj if action.obj is not None else action.cls
        try:
            ranked = self._rank(self.kb, action.cls, target)
        except NotFound:
            return None  # no operator: the step goes out without one, the robot fails it
        return ranked[0] if ranked else None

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
            raise hints.unknown_iri(self.kb, node, what)
        return node

    def _snapshot(self, action: PlanAction, status: ActionStatus | None = None) -> ActionSnapshot:
        """The action as it stands (``status``: as reported on, instead of its own)."""
        return ActionSnapshot(
            iri=action.iri,
            name=found_name(action),
            cls=action.cls,
            object_acted_on=action.obj,
            to_location=action.location,
            depth=action.depth,
            status=action.status if status is None else status,
            reason=action.reason or None,
        )

    def _state(self, found: Plan) -> PlanState:
        if found.current is None:
            assert found.result is not None
            return PlanState(status=found.status, reason=found.result.reason)
        current = found.current
        return PlanState(
            status="running",
            reason=current.step.reason,
            step=IssuedStep(
                number=current.number,
                action=self._snapshot(current.step.action),
                operator=current.operator,
                reason=current.step.reason,
                depth=current.step.depth,
                attempt=current.step.attempt,
            ),
        )

    def _summary(self, found: Plan) -> PlanSummary:
        return PlanSummary(
            id=found.id,
            task=found.task,
            task_instance=found.task_instance,
            status=found.status,
            reason=found.result.reason if found.result is not None else None,
            steps=len(found.history) + (found.current is not None),
            created=found.created,
        )


class _SteppedElsewhere(Exception):
    """The plan in memory is behind the stored one (stepped on another replica)."""


class _StoredError(Exception):
    """The error a stored decision ended the plan with (replayed, not raised again)."""
