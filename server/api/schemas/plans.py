"""Schemas of dynamic task planning (/plans)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from artprof_server.api.schemas.common import WHOLE_FLOAT, StrictModel
from artprof_server.api.schemas.knowledge import TripleIn
from artprof_server.perception.messages import Detection3DArray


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


class OperatorOut(BaseModel):
    operator: str
    similarity: float
    exact: bool
    serviceName: str | None = None
    serviceReq: str | None = None
    serviceRes: str | None = None
    serviceSrv: str | None = None


class PlanCreated(BaseModel):
    id: str
    task: str
    task_instance: str
    maxlen: int
    retries: int
    actions: list[PlanActionOut] = Field(description="The task's own steps (depth 0).")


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


class PlanSummary(BaseModel):
    id: str
    task: str
    task_instance: str
    status: Literal["running", "succeeded", "failed"]
    reason: str | None = None
    steps: int = Field(description="Steps issued so far.")
    created: float


class PlanDetail(PlanSummary):
    maxlen: int
    retries: int
    actions: list[PlanActionOut]
    inserted: list[PlanActionOut] = Field(description="Pre-actions inserted so far.")
    current: NextAction
    history: list[HistoryEntry]


class PlanList(BaseModel):
    plans: list[PlanSummary]


class PlanDeleted(BaseModel):
    id: str
    removed: int = Field(description="Triples removed from the plans graph.")


class StepPictureStored(BaseModel):
    plan: str
    step: int
    bytes: int = Field(description="Size of the stored PNG.")
