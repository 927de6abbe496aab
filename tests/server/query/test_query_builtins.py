"""The built-in registration API other packages use (docs/contracts.md)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from query_support import ask, col, iri, one
from rdflib import URIRef

from artprof_server.errors import InstantiationError, InvalidTerm, PerceptionUnavailable, QueryError
from artprof_server.namespaces import ARTPROF
from artprof_server.query import Atom, Builtins, CallContext, Engine, Struct, Term


def test_deterministic_builtin(engine: Engine) -> None:
    @engine.builtins.deterministic("object_similarity", 3)
    def object_similarity(ctx: CallContext, a: Term, b: Term, s: Term) -> bool:
        node_a = ctx.to_node(ctx.deref(a))
        node_b = ctx.to_node(b)
        assert isinstance(node_a, URIRef)
        return ctx.unify(s, 0.95 if node_a != node_b else 1.0)

    assert one(engine, "object_similarity(artprof:apple1, artprof:banana1, S)")["S"] == 0.95
    with pytest.raises(InstantiationError):
        engine.solutions("object_similarity(_, artprof:banana1, S)")
    with pytest.raises(InvalidTerm):
        engine.solutions("object_similarity(f(x), artprof:banana1, S)")


def test_nondeterministic_builtin_with_contract_style_undo(engine: Engine) -> None:
    ranking = [(ARTPROF.pick_top, 0.9), (ARTPROF.pick_side, 0.7)]

    @engine.builtins.nondeterministic("select_operator", 4)
    def select_operator(
        ctx: CallContext, action: Term, obj: Term, op: Term, score: Term
    ) -> Iterator[None]:
        for operator, value in ranking:
            if ctx.unify(op, ctx.from_node(operator)) and ctx.unify(score, value):
                yield
            ctx.undo()

    assert ask(engine, "select_operator(pick, apple, Op, S)") == [
        {"Op": iri("pick_top"), "S": 0.9},
        {"Op": iri("pick_side"), "S": 0.7},
    ]
    assert col(engine, "select_operator(pick, apple, Op, 0.7)", "Op") == [iri("pick_side")]
    assert one(engine, "once(select_operator(pick, apple, Op, _))")["Op"] == iri("pick_top")


def test_generator_without_undo_is_fine(engine: Engine) -> None:
    @engine.builtins.nondeterministic("pairs_of", 2)
    def pairs_of(ctx: CallContext, a: Term, b: Term) -> Iterator[None]:
        for x, y in [(1, "one"), (2, "two")]:
            # one unification per candidate: atomic, so a failed candidate binds nothing
            if ctx.unify(Struct("-", (a, b)), Struct("-", (x, Atom(y)))):
                yield

    assert ask(engine, "pairs_of(X, Y)") == [{"X": 1, "Y": "one"}, {"X": 2, "Y": "two"}]
    assert ask(engine, "pairs_of(X, two)") == [{"X": 2}]


def test_python_values_convert_to_terms(engine: Engine) -> None:
    @engine.builtins.deterministic("py_values", 1)
    def py_values(ctx: CallContext, out: Term) -> bool:
        return ctx.unify(out, [1, 2.5, True, Atom("a"), "text", {"k": 1}, ARTPROF.apple1])

    assert one(engine, "py_values(X)")["X"] == [
        1,
        2.5,
        "true",
        "a",
        "text",
        [{"term": ["-", "k", 1]}],
        iri("apple1"),
    ]

    @engine.builtins.deterministic("py_back", 1)
    def py_back(ctx: CallContext, t: Term) -> bool:
        return ctx.to_python(t) == ["a", 1, ("f", "x"), None]

    assert ask(engine, "py_back([a, 1, f(x), _])") == [{}]


def test_builtin_calling_back_into_prolog(engine: Engine) -> None:
    engine.consult("score(a, 1).\nscore(b, 5).\nscore(c, 3).", "s.pl")

    @engine.builtins.deterministic("best_score", 1)
    def best_score(ctx: CallContext, out: Term) -> bool:
        from artprof_server.query import Var

        k, v = Var("K"), Var("V")
        best = None
        for _ in ctx.solve(Struct("score", (k, v))):
            value = ctx.to_python(v)
            if best is None or value > best[1]:
                best = (ctx.to_python(k), value)
        return best is not None and ctx.unify(out, Atom(best[0]))

    assert one(engine, "best_score(X)")["X"] == "b"


def test_registration_rules(engine: Engine) -> None:
    b: Builtins = engine.builtins
    b.deterministic("twice", 1)(lambda ctx, x: True)
    with pytest.raises(ValueError, match="already registered"):
        b.deterministic("twice", 1)(lambda ctx, x: False)
    b.deterministic("twice", 1, replace=True)(lambda ctx, x: False)
    assert ask(engine, "twice(1)") == []
    with pytest.raises(ValueError, match="control construct"):
        b.deterministic(",", 2, replace=True)(lambda ctx, a, c: True)
    assert b.is_builtin("atom_length", 2) and "twice/1" in b.indicators()
    assert engine.is_defined("member", 2) and not b.is_builtin("member", 2)


def test_registered_after_rules_refer_to_it(engine: Engine) -> None:
    engine.builtins.deterministic("late_pred", 1)(lambda ctx, x: ctx.unify(x, 42))
    engine.consult("uses_late(X) :- late_pred(X).", "l.pl")
    assert one(engine, "uses_late(X)")["X"] == 42


def test_builtin_errors(engine: Engine) -> None:
    @engine.builtins.deterministic("camera", 1)
    def camera(ctx: CallContext, x: Term) -> bool:
        raise PerceptionUnavailable("no camera")

    @engine.builtins.deterministic("buggy", 0)
    def buggy(ctx: CallContext) -> bool:
        raise KeyError("oops")

    with pytest.raises(PerceptionUnavailable):
        engine.solutions("camera(X)")
    with pytest.raises(QueryError, match="KeyError"):
        engine.solutions("buggy")
    assert (
        one(engine, "catch(camera(_), error(perception_unavailable, M), true)")["M"] == "no camera"
    )


def test_check_time_and_kb_access(engine: Engine) -> None:
    @engine.builtins.deterministic("fruit_count", 1)
    def fruit_count(ctx: CallContext, n: Term) -> bool:
        ctx.check_time()
        return ctx.unify(n, len(ctx.kb.individuals_of(ARTPROF.Fruit)))

    assert one(engine, "fruit_count(N)")["N"] == 3
