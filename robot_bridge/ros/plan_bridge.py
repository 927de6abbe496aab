"""Plan stepping for ROS robots (Algorithm 1 without HTTP code): create, next, report.

The ROS services (``artprof_msgs``: ``CreatePlan``, ``NextAction``, ``ReportResult``;
each step an ``artprof_msgs/PlanStep``) map one to one onto ``POST /plans``,
``GET /plans/{id}/next`` and ``POST /plans/{id}/actions/{step}/result``. Errors are
``ok=false`` with the server's message (unknown task class, a result for a step that is
not the current one, ...); a reply's fields that PlanStep has no slot for are in its
``json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from artprof import Prolog, PrologException

from .prolog_bridge import describe


@dataclass(frozen=True)
class StepFields:
    """The fields of ``artprof_msgs/PlanStep`` (strings empty and numbers 0 when absent)."""

    done: bool
    status: str
    step: int
    action: str
    action_type: str
    object: str
    location: str
    operator: str
    service_name: str
    similarity: float
    reason: str
    depth: int
    attempt: int
    json: str

    @classmethod
    def empty(cls) -> StepFields:
        return cls(False, "", 0, "", "", "", "", "", "", 0.0, "", 0, 0, "")

    @classmethod
    def from_reply(cls, reply: dict[str, Any]) -> StepFields:
        action = reply.get("action") or {}
        operator = reply.get("operator") or {}
        return cls(
            done=bool(reply.get("done")),
            status=str(reply.get("status") or ""),
            step=int(reply.get("step") or 0),
            action=str(action.get("iri") or ""),
            action_type=str(action.get("type") or ""),
            object=str(action.get("objectActedOn") or ""),
            location=str(action.get("toLocation") or ""),
            operator=str(operator.get("operator") or ""),
            service_name=str(operator.get("serviceName") or ""),
            similarity=float(operator.get("similarity") or 0.0),
            reason=str(reply.get("reason") or ""),
            depth=int(reply.get("depth") or 0),
            attempt=int(reply.get("attempt") or 0),
            json=json.dumps(reply),
        )


@dataclass(frozen=True)
class PlanReply:
    ok: bool
    message: str
    plan_id: str
    step: StepFields


def _failure(exc: PrologException, plan_id: str = "") -> PlanReply:
    return PlanReply(False, describe(exc), plan_id, StepFields.empty())


class PlanBridge:
    def __init__(self, prolog: Prolog) -> None:
        self._prolog = prolog

    def create(self, task: str, obj: str, location: str, maxlen: int, retries: int) -> PlanReply:
        """``maxlen``/``retries`` below 0 take the server's defaults; empty
        ``obj``/``location`` keep the task's own."""
        try:
            created = self._prolog.create_plan(
                task,
                object=obj or None,
                location=location or None,
                maxlen=maxlen if maxlen >= 0 else None,
                retries=retries if retries >= 0 else None,
            )
            plan_id = str(created["id"])
            first = self._prolog.next_action(plan_id)
        except PrologException as exc:
            return _failure(exc)
        return PlanReply(True, "", plan_id, StepFields.from_reply(first))

    def next(self, plan_id: str) -> PlanReply:
        try:
            reply = self._prolog.next_action(plan_id)
        except PrologException as exc:
            return _failure(exc, plan_id)
        return PlanReply(True, "", plan_id, StepFields.from_reply(reply))

    def report(
        self,
        plan_id: str,
        step: int,
        succeeded: bool,
        reason: str,
        detections: dict[str, Any] | None,
        facts_json: str,
    ) -> PlanReply:
        facts: list[Any] | None = None
        if facts_json.strip():
            try:
                facts = json.loads(facts_json)
            except json.JSONDecodeError as exc:
                return PlanReply(
                    False, f"facts_json is not JSON: {exc}", plan_id, StepFields.empty()
                )
            if not isinstance(facts, list):
                return PlanReply(
                    False, "facts_json must be a JSON list of triples", plan_id, StepFields.empty()
                )
        try:
            reply = self._prolog.report_result(
                plan_id,
                step,
                "succeeded" if succeeded else "failed",
                detections=detections,
                facts=facts,
                reason=reason or None,
            )
        except (PrologException, ValueError) as exc:
            if isinstance(exc, PrologException):
                return _failure(exc, plan_id)
            return PlanReply(False, str(exc), plan_id, StepFields.empty())
        return PlanReply(True, "", plan_id, StepFields.from_reply(reply))
