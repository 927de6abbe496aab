"""Query predicates for operators and similarity (registered with :func:`register`).

* ``get_operator(+Action, +Object, -Operator)`` -- §4.2: the exact operator of the
  action for the object if there is one, else the operator of the most similar object
  class (the head of the ranking; deterministic).
* ``select_operator(+Action, +Object, -Operator, -Score)`` -- every operator of the
  action, best first (exact ones score 1.0, the others their similarity).
* ``object_similarity(+A, +B, -S)`` -- SIM(A, B) of two object classes or individuals.
* ``object_features(+Object, -Features)`` -- the similarity features of an object as a
  list of ``Name-Value`` pairs (``category-'http://...#Apple'``, ``volume-0.000512``; sizes
  in SI; ``unknown`` when the feature has no value).

Actions and objects are IRIs (atoms). An IRI the knowledge base knows nothing about
raises NotFound (a typo is an error, not a silent failure); an action without any
operator simply fails. Unbound inputs raise an instantiation error.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

from artprof_server.errors import NotFound
from artprof_server.operators.selection import RankedOperator, rank_operators
from artprof_server.operators.similarity import load_model, object_features, similarity_value

if TYPE_CHECKING:
    from artprof_server.query.builtins import Builtins, CallContext
    from artprof_server.query.terms import Term

__all__ = ["register"]


def _ranking(ctx: CallContext, action: Term, obj: Term) -> list[RankedOperator]:
    node_action = ctx.to_node(ctx.deref(action))
    node_obj = ctx.to_node(ctx.deref(obj))
    try:
        return rank_operators(ctx.kb, node_action, node_obj)
    except NotFound as exc:
        if exc.message.startswith("no operator for action"):
            return []
        raise


def register(builtins: Builtins) -> None:
    """Add ``get_operator/3``, ``select_operator/4``, ``object_similarity/3`` and
    ``object_features/2`` to a query engine's registry."""
    from artprof_server.query.terms import Atom

    unknown = Atom("unknown")

    @builtins.deterministic("get_operator", 3)
    def get_operator(ctx: CallContext, action: Term, obj: Term, op: Term) -> bool:
        ranking = _ranking(ctx, action, obj)
        return bool(ranking) and ctx.unify(op, ctx.from_node(ranking[0].operator))

    @builtins.nondeterministic("select_operator", 4)
    def select_operator(
        ctx: CallContext, action: Term, obj: Term, op: Term, score: Term
    ) -> Iterator[None]:
        for ranked in _ranking(ctx, action, obj):
            if ctx.unify(op, ctx.from_node(ranked.operator)) and ctx.unify(
                score, float(ranked.similarity)
            ):
                yield
            ctx.undo()

    @builtins.deterministic("object_similarity", 3)
    def object_similarity(ctx: CallContext, a: Term, b: Term, s: Term) -> bool:
        node_a = ctx.to_node(ctx.deref(a))
        node_b = ctx.to_node(ctx.deref(b))
        return ctx.unify(s, float(similarity_value(ctx.kb, node_a, node_b)))

    @builtins.deterministic("object_features", 2)
    def object_features_(ctx: CallContext, obj: Term, features: Term) -> bool:
        node = ctx.to_node(ctx.deref(obj))
        model = load_model(ctx.kb)
        found = object_features(ctx.kb, node)
        pairs = {
            Atom(feature.name): unknown if value is None else value
            for feature, value in zip(model.features, found.values, strict=True)
        }
        return ctx.unify(features, pairs)
