"""Rule files: atomic consult, replacement by source, directives, protection."""

from __future__ import annotations

from pathlib import Path

import pytest
from query_support import ask, col

from artprof_server.errors import InvalidInput, QuerySyntaxError, UnknownPredicate, UnknownPrefix
from artprof_server.query import Engine


def test_consult_returns_defined_indicators(engine: Engine) -> None:
    defined = engine.consult("a(1).\na(2).\nb :- a(_).\nc(X) :- a(X), X > 1.", "r.pl")
    assert defined == ["a/1", "b/0", "c/1"]
    assert col(engine, "c(X)") == [2]
    listing = {p["indicator"]: p for p in engine.predicates()}
    assert listing["a/1"]["clauses"] == 2 and listing["a/1"]["sources"] == ["r.pl"]
    assert "member/2" not in listing


def test_syntax_error_applies_nothing(engine: Engine) -> None:
    engine.consult("keep(1).", "k.pl")
    with pytest.raises(QuerySyntaxError) as info:
        engine.consult("keep(2).\nnew(1).\nbroken(:- .\n", "k.pl")
    assert info.value.line == 3
    assert info.value.details["source"] == "k.pl"
    assert col(engine, "keep(X)") == [1]
    assert not engine.is_defined("new", 1)


def test_failing_or_erroring_directive_applies_nothing(engine: Engine) -> None:
    engine.consult("keep(1).", "k.pl")
    with pytest.raises(InvalidInput, match="failed"):
        engine.consult("keep(2).\n:- fail.\n", "k.pl")
    with pytest.raises(Exception, match="directive at line 2"):
        engine.consult("keep(3).\n:- X is foo + 1.\n", "k.pl")
    with pytest.raises(UnknownPredicate):
        engine.consult("keep(4).\n:- undefined_thing.\n", "k.pl")
    assert col(engine, "keep(X)") == [1]


def test_reconsult_replaces_what_the_source_defined(engine: Engine) -> None:
    engine.consult("p(1).\np(2).\nonly_old.", "a.pl")
    engine.consult("p(3).\n", "a.pl")
    assert col(engine, "p(X)") == [3]
    assert not engine.is_defined("only_old", 0)


def test_clauses_accumulate_across_sources(engine: Engine) -> None:
    engine.consult("p(1).", "a.pl")
    engine.consult("p(2).", "b.pl")
    assert col(engine, "p(X)") == [1, 2]
    engine.consult("p(10).", "a.pl")
    assert col(engine, "p(X)") == [2, 10]
    engine.unload("b.pl")
    assert col(engine, "p(X)") == [10]


def test_directives_run_at_consult_time(engine: Engine) -> None:
    text = """
    :- rdf_register_prefix(ex, 'http://example.org/').
    :- dynamic(counter/1).
    thing(ex:widget).
    """
    assert engine.consult(text, "d.pl") == ["thing/1"]
    assert col(engine, "thing(X)") == ["http://example.org/widget"]
    assert ask(engine, "counter(_)") == []
    assert ask(engine, "assertz(counter(1)), counter(X)") == [{"X": 1}]


def test_directive_sees_the_clauses_before_it(engine: Engine) -> None:
    engine.consult("n(1).\nn(2).\n:- aggregate_all(count, n(_), 2).\n", "n.pl")
    assert col(engine, "n(X)") == [1, 2]


def test_unknown_prefix_in_rules(engine: Engine) -> None:
    with pytest.raises(UnknownPrefix) as info:
        engine.consult("ok(1).\nbad(nope:thing).\n", "p.pl")
    assert info.value.details["line"] == 2


def test_redefining_a_builtin_is_refused(engine: Engine) -> None:
    for text in ("member(a, b).", "atom_length(x, 1).", "(foo, bar) :- true.", "rdf(a, b, c)."):
        with pytest.raises(InvalidInput, match="No permission"):
            engine.consult(text, "bad.pl")
    assert not any(p["sources"] == ["bad.pl"] for p in engine.predicates())


def test_invalid_clause_heads(engine: Engine) -> None:
    with pytest.raises(InvalidInput):
        engine.consult("3 :- true.", "h.pl")
    with pytest.raises(InvalidInput):
        engine.consult("X :- true.", "h.pl")


def test_running_query_keeps_its_clauses(engine: Engine) -> None:
    engine.consult("v(1).\nv(2).\nv(3).", "v.pl")
    q = engine.query("v(X)")
    assert q.next_solution()["X"] == 1
    engine.consult("v(10).", "v.pl")
    assert [q.next_solution()["X"], q.next_solution()["X"]] == [2, 3]
    assert q.next_solution() is None
    assert col(engine, "v(X)") == [10]


def test_consult_file(engine: Engine, tmp_path: Path) -> None:
    path = tmp_path / "rules.pl"
    path.write_text("% rules\ngreet(hello).\n", encoding="utf-8")
    assert engine.consult_file(path) == ["greet/1"]
    assert engine.predicates()[0]["sources"] == [str(path)]


def test_first_argument_indexing_keeps_clause_order(engine: Engine) -> None:
    engine.consult(
        "k(a, 1).\nk(X, 2) :- X = b.\nk(a, 3).\nk(f(x), 4).\nk(1, 5).\nk(1.0, 6).", "i.pl"
    )
    assert col(engine, "k(a, N)", "N") == [1, 3]
    assert col(engine, "k(b, N)", "N") == [2]
    assert col(engine, "k(f(_), N)", "N") == [4]
    assert col(engine, "k(1, N)", "N") == [5]
    assert col(engine, "k(1.0, N)", "N") == [6]
    assert col(engine, "k(_, N)", "N") == [1, 2, 3, 4, 5, 6]
