"""Schemas of dynamic task planning (/plans)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field
from rdflib.term import Node

from artprof_server.api.schemas.common import WHOLE_FLOAT, StrictModel
from artprof_server.api.schemas.knowledge import TripleIn
from artprof_server.operators.selection import RankedOperator
from artprof_server.perception.messages import Detection3DArray
from artprof_server.planning import results
from artprof_server.planning.state import operator_fields


def _text(node: Node | None) -> str | None:
    return str(node) if node is not None else None


class CreatePlan(StrictModel):
    task: str = Field(description="The task class: a full IRI or prefix:local.")
    object: str | None = Field(
        default=None, description="Override the task's objectActedOn (an individual or class)."
    )
    location: str | None = Field(
        default=None, description="Override the task's toLocation (an individual or class)."
    )
    maxlen: Annotated[int, Field(ge=0, le=20), WHOLE_FLOAT] | None = Field(
        default=None, description="Algorithm 1's MAXLEN (default: the server's)."
    )
    retries: Annotated[int, Field(ge=0, le=100), WHOLE_FLOAT] | None = Field(
        default=None, description="Retries of a failed, still executable action."
    )

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={"examples": [{"task": "artprof:TakeAnAppleToPlate"}]},
    )


class PlanActionOut(BaseModel):
    iri: str | None = Field(description="The action individual (in the plans graph).")
    name: str = Field(description="Its short name, e.g. NavigatingTo_001.")
    type: str = Field(description="The action class.")
    objectActedOn: str | None = None
    toLocation: str | None = None
    depth: int = Field(description="0 for a task step; d+1 for a pre-action of depth d.")
    status: Literal["pending", "issued", "succeeded", "failed", "dropped"] = Field(
        description="dropped: a pre-action not executed because its condition came to hold "
        "meanwhile (the world changed); its reason says why."
    )
    reason: str | None = Field(
        default=None,
        description="Why the action is in the plan (the rule or prior that proposed it) and, "
        "when dropped, why it was dropped.",
    )

    @classmethod
    def of(cls, action: results.ActionSnapshot) -> PlanActionOut:
        return cls(
            iri=_text(action.iri),
            name=action.name,
            type=str(action.cls),
            objectActedOn=_text(action.object_acted_on),
            toLocation=_text(action.to_location),
            depth=action.depth,
            status=action.status,
            reason=action.reason,
        )


class OperatorOut(BaseModel):
    operator: str
    similarity: float
    exact: bool
    serviceName: str | None = None
    serviceReq: str | None = None
    serviceRes: str | None = None
    serviceSrv: str | None = None

    @classmethod
    def of(cls, ranked: RankedOperator | None) -> OperatorOut | None:
        return None if ranked is None else cls.model_validate(operator_fields(ranked))


class PlanCreated(BaseModel):
    id: str
    task: str
    task_instance: str
    maxlen: int
    retries: int
    actions: list[PlanActionOut] = Field(description="The task's own steps (depth 0).")

    @classmethod
    def of(cls, created: results.CreatedPlan) -> PlanCreated:
        return cls(
            id=created.id,
            task=str(created.task),
            task_instance=str(created.task_instance),
            maxlen=created.maxlen,
            retries=created.retries,
            actions=[PlanActionOut.of(a) for a in created.actions],
        )


class NextAction(BaseModel):
    """Either a step to execute (``done`` false) or the end of the plan."""

    done: bool
    status: Literal["running", "succeeded", "failed"]
    step: int | None = Field(default=None, description="Report the result for this number.")
    action: PlanActionOut | None = None
    operator: OperatorOut | None = Field(
        default=None, description="The best operator (similarity model), if any."
    )
    reason: str = Field(description="Why this action is in the plan, or why the plan ended.")
    depth: int | None = None
    attempt: int | None = Field(default=None, description="1, or 2+ for a retry.")

    @classmethod
    def of(cls, state: results.PlanState) -> NextAction:
        step = state.step
        if step is None:
            return cls(done=True, status=state.status, reason=state.reason)
        return cls(
            done=False,
            status=state.status,
            step=step.number,
            action=PlanActionOut.of(step.action),
            operator=OperatorOut.of(step.operator),
            reason=step.reason,
            depth=step.depth,
            attempt=step.attempt,
        )


class ReportResult(StrictModel):
    status: Literal["succeeded", "failed"]
    reason: str | None = Field(
        default=None,
        max_length=2000,
        description="The robot's own account of the outcome (why a step failed); kept in "
        "the plan's history.",
    )
    detections: Detection3DArray | None = Field(
        default=None, description="What the robot sees now (ingested by perception)."
    )
    facts: list[TripleIn] | None = Field(
        default=None,
        max_length=10_000,
        description="The robot's own state, as in POST /triples; each (subject, predicate) "
        "replaces the values it had.",
    )

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "status": "succeeded",
                    "facts": [
                        {
                            "subject": "http://artprof.org/kb/robot/youbot1",
                            "predicate": "artprof:positionX",
                            "object": {"value": 1.7, "datatype": "xsd:double"},
                        }
                    ],
                }
            ]
        },
    )


class HistoryEntry(BaseModel):
    step: int
    action: PlanActionOut
    operator: OperatorOut | None = None
    reason: str
    depth: int
    attempt: int
    status: Literal["succeeded", "failed"]
    outcome_reason: str | None = Field(
        default=None, description="What the robot said about the outcome, if anything."
    )
    issued_at: float
    reported_at: float
    facts: int
    detections: int

    @classmethod
    def of(cls, record: results.StepRecord) -> HistoryEntry:
        return cls(
            step=record.step,
            action=PlanActionOut.of(record.action),
            operator=OperatorOut.of(record.operator),
            reason=record.reason,
            depth=record.depth,
            attempt=record.attempt,
            status=record.status,
            outcome_reason=record.outcome_reason,
            issued_at=record.issued_at,
            reported_at=record.reported_at,
            facts=record.facts,
            detections=record.detections,
        )


class _PlanFields(BaseModel):
    """The fields of a plan's summary, also at the top of its detail."""

    id: str
    task: str
    task_instance: str
    status: Literal["running", "succeeded", "failed"]
    reason: str | None = None
    steps: int = Field(description="Steps issued so far.")
    created: float


class PlanSummary(_PlanFields):
    @classmethod
    def of(cls, summary: results.PlanSummary) -> PlanSummary:
        return cls.model_validate(summary_fields(summary))


def summary_fields(summary: results.PlanSummary) -> dict[str, object]:
    return {
        "id": summary.id,
        "task": str(summary.task),
        "task_instance": str(summary.task_instance),
        "status": summary.status,
        "reason": summary.reason,
        "steps": summary.steps,
        "created": summary.created,
    }


class PlanDetail(_PlanFields):
    maxlen: int
    retries: int
    actions: list[PlanActionOut]
    inserted: list[PlanActionOut] = Field(description="Pre-actions inserted so far.")
    current: NextAction
    history: list[HistoryEntry]

    @classmethod
    def of(cls, detail: results.PlanDetail) -> PlanDetail:
        return cls.model_validate(
            {
                **summary_fields(detail.summary),
                "maxlen": detail.maxlen,
                "retries": detail.retries,
                "actions": [PlanActionOut.of(a) for a in detail.actions],
                "inserted": [PlanActionOut.of(a) for a in detail.inserted],
                "current": NextAction.of(detail.current),
                "history": [HistoryEntry.of(h) for h in detail.history],
            }
        )


class PlanList(BaseModel):
    plans: list[PlanSummary]


class PlanDeleted(BaseModel):
    id: str
    removed: int = Field(description="Triples removed from the plans graph.")

    @classmethod
    def of(cls, deleted: results.DeletedPlan) -> PlanDeleted:
        return cls(id=deleted.id, removed=deleted.removed)


class StepPictureStored(BaseModel):
    plan: str
    step: int
    bytes: int = Field(description="Size of the stored PNG.")
