"""Operator selection (§4.2 with the similarity fallback of §4.3).

An *operator* is an ``artprof:Algorithm`` individual with ``artprof:operatorAction`` (an
action class), ``artprof:objectActedOn`` (an object class) and the service strings. For an
action and an object (a class or a detected individual):

* the **candidates** are the operators whose operatorAction is the action class or one of
  its subclasses (:func:`operators_for`);
* a candidate is **exact** when its objectActedOn is the object's class or a superclass
  of it (for an individual: of any of its types). An operator without objectActedOn is
  exact for every object, and the least specific of all;
* exact candidates rank first, the most specific first (the smallest subclass distance
  from the object's class to the operator's class); their ``similarity`` is 1.0;
* the others follow by SIM(operator's object class, object), highest first;
* ties are broken by the operator's IRI, so the ranking is deterministic.

An operator listing several objectActedOn classes is ranked once, by its best class.
Operator records and class features are cached per ``kb.schema_generation``: an operator added
as triples is used by the next call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rdflib.term import Node

from artprof_server.errors import NotFound
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.ontology import is_class_or_has_superclass, named_types
from artprof_server.namespaces import ARTPROF
from artprof_server.operators._kbutil import (
    class_distances,
    kb_cache,
    require_known,
    schema_cache,
    show,
    string,
)
from artprof_server.operators.similarity import (
    DEFAULT_MODEL,
    TargetScorer,
    load_model,
    object_features,
)

__all__ = [
    "OperatorRecord",
    "RankedOperator",
    "operator_records",
    "operators_for",
    "rank_operators",
    "select_operator",
]


@dataclass(frozen=True)
class OperatorRecord:
    """What the KB says about one operator for one of its object classes."""

    operator: Node
    action: Node
    object_class: Node | None
    service_name: str | None
    service_req: str | None
    service_res: str | None
    service_srv: str | None


@dataclass(frozen=True, slots=True)
class RankedOperator:
    """One operator in a ranking for (action, object).

    ``similarity`` is 1.0 for an exact operator, else SIM(object_class, object);
    ``action`` is the operator's own operatorAction (the requested class or a subclass).
    """

    operator: Node
    object_class: Node | None
    similarity: float
    exact: bool
    service_name: str | None
    service_req: str | None
    service_res: str | None
    service_srv: str | None
    action: Node


def _service(kb: KnowledgeBase, op: Node, prop: Node) -> str | None:
    values = sorted(str(v) for v in kb.objects(op, prop) if string(v) is not None)
    return values[0] if values else None


def operator_records(kb: KnowledgeBase, action: Node) -> tuple[OperatorRecord, ...]:
    """Every (operator, object class) whose operator is an artprof:Algorithm with
    operatorAction ``action`` or a subclass of it, sorted by operator IRI (cached per
    generation). Raises NotFound for an action the KB knows nothing about."""
    cache = schema_cache(kb)
    key = ("operator-records", action)
    found: tuple[OperatorRecord, ...] | None = cache.get(key)
    if found is not None:
        return found
    require_known(kb, action, "action")
    records: list[OperatorRecord] = []
    for sub in sorted(kb.subclasses_of(action), key=str):
        for op in kb.subjects(ARTPROF.operatorAction, sub):
            if not kb.is_individual_of(op, ARTPROF.Algorithm):
                continue
            services = (
                _service(kb, op, ARTPROF.serviceName),
                _service(kb, op, ARTPROF.serviceReq),
                _service(kb, op, ARTPROF.serviceRes),
                _service(kb, op, ARTPROF.serviceSrv),
            )
            classes: list[Node | None] = sorted(kb.objects(op, ARTPROF.objectActedOn), key=str)
            for cls in classes or [None]:
                records.append(OperatorRecord(op, sub, cls, *services))
    records.sort(key=lambda r: (str(r.operator), str(r.object_class)))
    found = tuple(dict.fromkeys(records))
    cache[key] = found
    return found


def operators_for(kb: KnowledgeBase, action: Node) -> list[Node]:
    """The operators (Algorithm individuals) of ``action`` or any subclass of it, sorted
    by IRI; empty when there are none. NotFound for an unknown action."""
    return list(dict.fromkeys(r.operator for r in operator_records(kb, action)))


def _object_classes(kb: KnowledgeBase, obj: Node) -> dict[Node, int]:
    """The object's classes with their distance from it (its own class or direct types
    at 0), cached per schema generation for a class, per generation for an individual."""
    obj_is_class = is_class_or_has_superclass(kb, obj)
    cache = schema_cache(kb) if obj_is_class else kb_cache(kb)
    key = ("object-classes", obj)
    found = cache.get(key)
    if found is None:
        start = [obj] if obj_is_class else named_types(kb, obj)
        found = class_distances(kb, start)
        cache[key] = found
    return found


def _candidate_keys(
    kb: KnowledgeBase, action: Node, records: tuple[OperatorRecord, ...], model: Node
) -> tuple[tuple[str | float | None, ...] | None, ...]:
    """The similarity feature keys of each record's object class (None for a record
    without one), cached per generation."""
    cache = schema_cache(kb)
    key = ("candidate-keys", action, model)
    found = cache.get(key)
    if found is None:
        found = tuple(
            None
            if r.object_class is None
            else object_features(kb, r.object_class, model, check=False).keys
            for r in records
        )
        cache[key] = found
    return found


def rank_operators(
    kb: KnowledgeBase, action: Node, obj: Node, model: Node = DEFAULT_MODEL
) -> list[RankedOperator]:
    """The operators of ``action`` ranked for ``obj``, best first (see the module doc).

    Raises NotFound for an unknown action or object, and ``NotFound("no operator for
    action ...")`` when the action has no operators at all; InvalidInput when the
    similarity model data is missing or broken (only consulted for non-exact operators).
    """
    records = operator_records(kb, action)
    require_known(kb, obj, "object")
    if not records:
        raise NotFound(f"no operator for action {show(action)}", iri=str(action))
    distances = _object_classes(kb, obj)
    scorer: TargetScorer | None = None
    candidate_keys: tuple[tuple[str | float | None, ...] | None, ...] = ()
    # (exact rank 0/1, specificity or -similarity, operator IRI, similarity, record index)
    scored: dict[Node, tuple[int, float, str, float, int]] = {}
    for index, record in enumerate(records):
        cls = record.object_class
        if cls is None or cls in distances:
            entry = (0, float(distances[cls]) if cls is not None else math.inf, "", 1.0, index)
        else:
            if scorer is None:
                scorer = TargetScorer(load_model(kb, model), object_features(kb, obj, model))
                candidate_keys = _candidate_keys(kb, action, records, model)
            keys = candidate_keys[index]
            assert keys is not None
            sim = scorer(keys)
            entry = (1, -sim, "", sim, index)
        previous = scored.get(record.operator)
        if previous is None or entry[:2] < previous[:2]:
            scored[record.operator] = entry
    ordered = sorted(
        (rank, order, str(op), sim, index) for op, (rank, order, _, sim, index) in scored.items()
    )
    ranking: list[RankedOperator] = []
    for rank, _, _, sim, index in ordered:
        record = records[index]
        ranking.append(
            RankedOperator(
                operator=record.operator,
                object_class=record.object_class,
                similarity=sim,
                exact=rank == 0,
                service_name=record.service_name,
                service_req=record.service_req,
                service_res=record.service_res,
                service_srv=record.service_srv,
                action=record.action,
            )
        )
    return ranking


def select_operator(
    kb: KnowledgeBase, action: Node, obj: Node, model: Node = DEFAULT_MODEL
) -> RankedOperator:
    """The best operator of ``action`` for ``obj`` (the head of :func:`rank_operators`)."""
    return rank_operators(kb, action, obj, model)[0]
