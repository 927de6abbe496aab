"""Query built-ins of perception (docs/contracts.md: ``register(builtins, perception)``:
``build_services`` registers them with the one :class:`Perception` of the server).

Defined here, in Python:

* ``object_pose_at(+Obj, +Time, -Pose)`` — the pose of the object's sighting at or before
  ``Time`` (seconds since the epoch), the latest such one; like KnowRob's previous
  detection. Fails when the object was not seen by then.
* ``object_class(?Obj, ?C)`` — the object's most specific asserted class(es): a direct
  ``rdf:type`` of it that no other direct type of it is a subclass of. With ``Obj``
  unbound, enumerates every individual of ``artprof:Object``.
* ``comp_object_detect(?Class, -Obj)`` — the paper's synchronous perception: call every
  registered perception service now, ingest the answers, and yield each object detected
  in them whose class is ``Class`` or below it (``Class`` unbound: bound to each
  detected object's class). Raises ``PerceptionUnavailable`` when no service answers.

Defined as rules in ``ontology/rules/perception.pl`` over the vocabulary:
``latest_detection/2``, ``object_pose/2``, ``perception_pose/2``, ``object_size/4``.
``Pose`` is ``pose(X, Y, Z, QX, QY, QZ, QW)`` with float arguments.
"""

from __future__ import annotations

from collections.abc import Iterator

from rdflib import URIRef
from rdflib.term import Node

from artprof_server.errors import InstantiationError, QueryTypeError
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.ontology import most_specific_classes
from artprof_server.perception import vocabulary as v
from artprof_server.perception.ingest import Perception
from artprof_server.perception.vocabulary import float_value as _float
from artprof_server.query import Builtins, CallContext, Term
from artprof_server.query.terms import Struct, Var


def pose_term(kb: KnowledgeBase, perception: Node) -> Term | None:
    """``pose(X, Y, Z, QX, QY, QZ, QW)`` of a Perception, or None when a part is missing."""
    values = [_float(kb.value(perception, p), float("nan")) for p in v.POSE_PREDICATES]
    if any(x != x for x in values):  # NaN: the component is missing or not a number
        return None
    return Struct("pose", tuple(values))


def pose_at(kb: KnowledgeBase, obj: Node, time: float) -> Node | None:
    """The object's latest Perception with a timestamp at or before ``time``."""
    best: Node | None = None
    best_ts = float("-inf")
    for perception in kb.subjects(v.DETECTION_OF, obj):
        ts = _float(kb.value(perception, v.TIMESTAMP), float("nan"))
        if ts == ts and best_ts <= ts <= time:
            best, best_ts = perception, ts
    return best


def register(builtins: Builtins, perception: Perception) -> None:
    """Add the perception built-ins to ``builtins``; ``comp_object_detect/2`` calls the
    services of ``perception`` and ingests their answers into it."""

    @builtins.deterministic("object_pose_at", 3)
    def object_pose_at(ctx: CallContext, obj: Term, time: Term, pose: Term) -> bool:
        """object_pose_at(+Obj, +Time, -Pose): the pose seen at or before Time (seconds)."""
        node = ctx.to_node(ctx.deref(obj))
        when = ctx.deref(time)
        if isinstance(when, Var):
            raise InstantiationError("object_pose_at/3: Time must be bound")
        if isinstance(when, bool) or not isinstance(when, int | float):
            raise QueryTypeError(
                f"object_pose_at/3: Time must be a number of seconds, not {when!r}"
            )
        perception = pose_at(ctx.kb, node, float(when))
        if perception is None:
            return False
        found = pose_term(ctx.kb, perception)
        return found is not None and ctx.unify(pose, found)

    @builtins.nondeterministic("object_class", 2)
    def object_class(ctx: CallContext, obj: Term, cls: Term) -> Iterator[None]:
        """object_class(?Obj, ?C): the object's most specific asserted class."""
        target = ctx.deref(obj)
        kb = ctx.kb
        objects = kb.individuals_of(v.OBJECT) if isinstance(target, Var) else [ctx.to_node(target)]
        for node in objects:
            for found in most_specific_classes(
                kb, [t for t in kb.direct_types(node) if isinstance(t, URIRef)]
            ):
                if ctx.unify(obj, ctx.from_node(node)) and ctx.unify(cls, ctx.from_node(found)):
                    yield
                ctx.undo()

    @builtins.nondeterministic("comp_object_detect", 2)
    def comp_object_detect(ctx: CallContext, cls: Term, obj: Term) -> Iterator[None]:
        """comp_object_detect(?Class, -Obj): detect now; objects of Class (or below)."""
        wanted = ctx.deref(cls)
        wanted_node = None if isinstance(wanted, Var) else ctx.to_node(wanted)
        results = perception.services.detect()
        seen: set[URIRef] = set()
        for result in results:
            for outcome in result.objects:
                if outcome.object in seen:
                    continue
                if wanted_node is not None and not ctx.kb.is_subclass_of(outcome.cls, wanted_node):
                    continue
                seen.add(outcome.object)
                if ctx.unify(obj, ctx.from_node(outcome.object)) and (
                    wanted_node is not None or ctx.unify(cls, ctx.from_node(outcome.cls))
                ):
                    yield
                ctx.undo()
