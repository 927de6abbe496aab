"""A plan's state as knowledge: what survives a restart and what another replica reads.

Algorithm 1 runs as a generator (:mod:`.algorithm`), which cannot be stored. It is pure,
though: it learns about the world only through the :class:`~.algorithm.Domain` and the
outcomes the robot reports. So a plan is stored as the record of its run: a *header*
(the task, its roles, its depth-0 steps and bounds) and one *decision* per step, each
holding the outcome sent into the run and every answer the Domain gave while the run
decided (the *trace*: ``unmet``, ``achieved``, each ``pre_actions`` candidate taken),
plus what the planner added at issue time (the roles the action resolved to, its
reason and operator) and the step's history entry. Replaying the decisions through a
fresh generator with the recorded answers brings it to exactly the same point, with
the same action IRIs (minting is deterministic), after which it runs live again.

In the ``plans`` graph, beside the plan's actions::

    <http://artprof.org/kb/plan/{id}> a artprof:Plan ;
        artprof:planHeader "{json}" ;
        artprof:planDecision "{json}" , "{json}" ...     # one per decision, "n" 0, 1, ...

A decision is written in the same batch as the step it decides (one transaction), so
the stored state is always that of a whole number of steps, on every replica.
"""

from __future__ import annotations

import json
from collections import deque
from typing import Any

from rdflib import Literal, URIRef
from rdflib.term import Node

from artprof_server.errors import StoreError
from artprof_server.kb.records import term_from_nt, term_to_nt
from artprof_server.namespaces import ARTPROF
from artprof_server.operators.selection import RankedOperator
from artprof_server.planning.results import ActionSnapshot, StepRecord
from artprof_server.planning.tasks import PLAN_NS

PLAN_CLASS = ARTPROF.Plan
PLAN_HEADER = ARTPROF.planHeader
PLAN_DECISION = ARTPROF.planDecision

Entry = list[Any]


def plan_subject(plan_id: str) -> URIRef:
    """The individual that holds a plan's header and decisions."""
    return URIRef(f"{PLAN_NS}{plan_id}")


def plan_id_of(subject: Node) -> str:
    return str(subject)[len(PLAN_NS) :]


def encode(document: dict[str, Any]) -> Literal:
    return Literal(json.dumps(document, separators=(",", ":"), sort_keys=True))


def decode(literal: Node, what: str) -> dict[str, Any]:
    try:
        found = json.loads(str(literal))
    except ValueError as exc:
        raise StoreError(f"the stored {what} is not JSON: {exc}") from exc
    if not isinstance(found, dict):
        raise StoreError(f"the stored {what} is not a JSON object")
    return found


def nodes_to_json(roles: dict[URIRef, Node]) -> list[list[str]]:
    return [[term_to_nt(p), term_to_nt(v)] for p, v in roles.items()]


def nodes_from_json(pairs: list[list[str]]) -> dict[URIRef, Node]:
    roles: dict[URIRef, Node] = {}
    for prop, value in pairs:
        key = term_from_nt(prop)
        assert isinstance(key, URIRef)
        roles[key] = term_from_nt(value)
    return roles


# The stored history and operators use the wire's names (as the HTTP API shows them):
# the records plans already hold keep being read.


def _node_json(node: Node | None) -> str | None:
    return str(node) if node is not None else None


def _iri(text: object) -> URIRef | None:
    return URIRef(str(text)) if text is not None else None


def operator_fields(ranked: RankedOperator) -> dict[str, str | float | bool | None]:
    """A chosen operator, its score and its service, under the keys a plan's record
    stores them and the wire sends them (a ranking of GET /operators, a plan's step)."""
    return {
        "operator": str(ranked.operator),
        "similarity": float(ranked.similarity),
        "exact": bool(ranked.exact),
        "serviceName": ranked.service_name,
        "serviceReq": ranked.service_req,
        "serviceRes": ranked.service_res,
        "serviceSrv": ranked.service_srv,
    }


def operator_to_json(ranked: RankedOperator) -> dict[str, Any]:
    """A step's operator as its plan record stores it: :func:`operator_fields` and what
    the operator is for (read back by :func:`operator_from_json`)."""
    return {
        **operator_fields(ranked),
        "objectActedOn": _node_json(ranked.object_class),
        "action": str(ranked.action),
    }


def operator_from_json(stored: dict[str, Any] | None, action: URIRef) -> RankedOperator | None:
    """The stored operator of a step whose action class is ``action`` (records written
    before the operator's own object class and action were stored have neither: the
    object class is then unknown and the action is the step's)."""
    if stored is None:
        return None
    return RankedOperator(
        operator=URIRef(stored["operator"]),
        object_class=_iri(stored.get("objectActedOn")),
        similarity=float(stored["similarity"]),
        exact=bool(stored["exact"]),
        service_name=stored.get("serviceName"),
        service_req=stored.get("serviceReq"),
        service_res=stored.get("serviceRes"),
        service_srv=stored.get("serviceSrv"),
        action=_iri(stored.get("action")) or action,
    )


def action_to_json(action: ActionSnapshot) -> dict[str, Any]:
    return {
        "iri": _node_json(action.iri),
        "name": action.name,
        "type": str(action.cls),
        "objectActedOn": _node_json(action.object_acted_on),
        "toLocation": _node_json(action.to_location),
        "depth": action.depth,
        "status": action.status,
        "reason": action.reason,
    }


def action_from_json(stored: dict[str, Any]) -> ActionSnapshot:
    return ActionSnapshot(
        iri=_iri(stored.get("iri")),
        name=str(stored["name"]),
        cls=URIRef(stored["type"]),
        object_acted_on=_iri(stored.get("objectActedOn")),
        to_location=_iri(stored.get("toLocation")),
        depth=int(stored["depth"]),
        status=stored["status"],
        reason=stored.get("reason"),
    )


def record_to_json(record: StepRecord) -> dict[str, Any]:
    """A history entry as stored with its decision."""
    return {
        "step": record.step,
        "action": action_to_json(record.action),
        "operator": operator_to_json(record.operator) if record.operator is not None else None,
        "reason": record.reason,
        "depth": record.depth,
        "attempt": record.attempt,
        "status": record.status,
        "outcome_reason": record.outcome_reason,
        "issued_at": record.issued_at,
        "reported_at": record.reported_at,
        "facts": record.facts,
        "detections": record.detections,
    }


def record_from_json(stored: dict[str, Any]) -> StepRecord:
    action = action_from_json(stored["action"])
    return StepRecord(
        step=int(stored["step"]),
        action=action,
        operator=operator_from_json(stored.get("operator"), action.cls),
        reason=str(stored["reason"]),
        depth=int(stored["depth"]),
        attempt=int(stored["attempt"]),
        status=stored["status"],
        outcome_reason=stored.get("outcome_reason"),
        issued_at=float(stored["issued_at"]),
        reported_at=float(stored["reported_at"]),
        facts=int(stored["facts"]),
        detections=int(stored["detections"]),
    )


class ReplayMismatch(StoreError):
    """A stored trace does not fit the run replaying it (the rules' code changed, or the
    record is damaged): the plan cannot be restored as it was."""


class Trace:
    """The Domain answers of a plan's run: recorded while it runs live, handed back in
    the same order while it replays."""

    def __init__(self) -> None:
        self.recorded: list[Entry] = []
        self._replay: deque[Entry] | None = None

    @property
    def replaying(self) -> bool:
        return self._replay is not None

    def record(self, entry: Entry) -> None:
        self.recorded.append(entry)

    def take_recorded(self) -> list[Entry]:
        """The answers of the decision that just ran (and start a new one)."""
        taken, self.recorded = self.recorded, []
        return taken

    def start_replay(self, entries: list[Entry]) -> None:
        self._replay = deque(entries)

    def end_replay(self) -> None:
        left = self._replay
        self._replay = None
        if left:
            raise ReplayMismatch(
                f"the stored plan trace has {len(left)} answer(s) the replayed run did not "
                f"ask for (next: {left[0][0]!r})"
            )

    def peek(self) -> str | None:
        assert self._replay is not None
        return self._replay[0][0] if self._replay else None

    def take(self, kind: str) -> Entry:
        assert self._replay is not None
        if not self._replay:
            raise ReplayMismatch(f"the stored plan trace ended where the run asked {kind!r}")
        entry = self._replay.popleft()
        if entry[0] != kind:
            raise ReplayMismatch(
                f"the stored plan trace answers {entry[0]!r} where the run asked {kind!r}"
            )
        return entry
