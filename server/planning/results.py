"""What the planner answers: frozen snapshots of a plan, in the domain's own terms.

Each :class:`~.planner.Planner` method returns one of these (never a wire-shaped dict);
``artprof_server.api.schemas.plans`` maps them to the JSON of the HTTP API, once, and
:mod:`.state` stores the history entries in the plans graph. Python names are
snake_case; the wire keeps its published names (docs/contracts.md, "Wire names").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rdflib import URIRef
from rdflib.term import Node

from artprof_server.operators.selection import RankedOperator

PlanStatus = Literal["running", "succeeded", "failed"]
ActionStatus = Literal["pending", "issued", "succeeded", "failed", "dropped"]
StepOutcome = Literal["succeeded", "failed"]


@dataclass(frozen=True, slots=True)
class ActionSnapshot:
    """A plan action as it stands: the individual (None before it is materialised),
    its short name (``NavigatingTo_002``), class, roles, depth, status and why it is in
    the plan."""

    iri: URIRef | None
    name: str
    cls: URIRef
    object_acted_on: Node | None
    to_location: Node | None
    depth: int
    status: ActionStatus
    reason: str | None


@dataclass(frozen=True, slots=True)
class IssuedStep:
    """The step handed to the robot, waiting for its result: report it by ``number``."""

    number: int
    action: ActionSnapshot
    operator: RankedOperator | None
    reason: str
    depth: int
    attempt: int


@dataclass(frozen=True, slots=True)
class PlanState:
    """The current step (``step``), or the end of the plan (``step`` None) with its
    status and reason."""

    status: PlanStatus
    reason: str
    step: IssuedStep | None = None

    @property
    def done(self) -> bool:
        return self.step is None


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One executed step of a plan's history: what was issued and what the robot
    reported (``outcome_reason``: its own account; ``facts`` and ``detections``: how
    many it sent)."""

    step: int
    action: ActionSnapshot
    operator: RankedOperator | None
    reason: str
    depth: int
    attempt: int
    status: StepOutcome
    outcome_reason: str | None
    issued_at: float
    reported_at: float
    facts: int
    detections: int


@dataclass(frozen=True, slots=True)
class CreatedPlan:
    id: str
    task: URIRef
    task_instance: URIRef
    maxlen: int
    retries: int
    actions: tuple[ActionSnapshot, ...]


@dataclass(frozen=True, slots=True)
class PlanSummary:
    id: str
    task: URIRef
    task_instance: URIRef
    status: PlanStatus
    reason: str | None
    steps: int
    created: float


@dataclass(frozen=True, slots=True)
class PlanDetail:
    summary: PlanSummary
    maxlen: int
    retries: int
    actions: tuple[ActionSnapshot, ...]
    inserted: tuple[ActionSnapshot, ...]
    current: PlanState
    history: tuple[StepRecord, ...]


@dataclass(frozen=True, slots=True)
class DeletedPlan:
    id: str
    removed: int
