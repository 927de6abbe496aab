"""library(solution_sequences): limit/2, offset/2, call_nth/2, distinct/1,2, order_by/2
(artprof_server.query.library.solutions). corpus/solution_sequences.txt compares 60
goals with SWI-Prolog itself; these are the cases that need no SWI-Prolog: laziness,
the bindings a solution keeps, and the knowledge base."""

from __future__ import annotations

import pytest
from query_support import ask, col, iri

from artprof_server.errors import InstantiationError, QueryDomainError, QueryTimeout
from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.query import Engine


def test_limit_stops_an_endless_goal_after_its_count(engine: Engine) -> None:
    # lazy: repeat/0 has no end, so collecting its solutions first would never finish
    assert ask(engine, "limit(3, (repeat, X = a))") == [{"X": "a"}] * 3
    assert col(engine, "limit(2, between(1, inf, X))") == [1, 2]
    assert ask(engine, "call_nth(between(1, inf, X), 4)") == [{"X": 4}]
    assert col(engine, "limit(2, distinct(X, (repeat, member(X, [a, b]))))") == ["a", "b"]


def test_a_solution_keeps_what_was_bound_before_the_goals_last_choice(engine: Engine) -> None:
    # regression: a nondeterministic built-in yielding a sub-query's solutions lost, at
    # the second one, the bindings made before the sub-query's last choicepoint
    # (Z^(X = 1, member(Y, [a, b])) gave X = 1, then X unbound)
    expected = [{"X": 1, "Y": "b"}, {"X": 1, "Y": "c"}]
    assert ask(engine, "offset(1, (X = 1, member(Y, [a, b, c])))") == expected
    assert [s["X"] for s in ask(engine, "Z^(X = 1, member(Y, [a, b]))")] == [1, 1]
    assert ask(engine, "call_nth((X = f(W), member(W, [a, b])), N), N == 2") == [
        {"X": {"term": ["f", "b"]}, "W": "b", "N": 2}
    ]


def test_bindings_after_the_built_in_are_undone_on_backtracking(engine: Engine) -> None:
    found = ask(engine, "limit(2, member(X, [a, b, c])), (Y = 1 ; Y = 2)")
    assert [(s["X"], s["Y"]) for s in found] == [("a", 1), ("a", 2), ("b", 1), ("b", 2)]
    assert col(engine, "findall(X-N, call_nth(member(X, [a, b]), N), L)", "L") == [
        [{"term": ["-", "a", 1]}, {"term": ["-", "b", 2]}]
    ]


def test_a_cut_after_the_built_in_drops_its_goal(engine: Engine) -> None:
    assert ask(engine, "limit(5, member(X, [a, b, c])), !") == [{"X": "a"}]
    assert ask(engine, "distinct(X, member(X, [a, a, b])), X == b, !") == [{"X": "b"}]


def test_distinct_compares_witnesses_as_variants(engine: Engine) -> None:
    first, second = col(engine, "distinct(X, member(X, [f(A), f(B), f(a), f(a)]))")
    assert first["term"][0] == "f" and first["term"][1].startswith("_")  # f(A); f(B) is its variant
    assert second == {"term": ["f", "a"]}
    assert col(engine, "distinct(X, member(X, [1, 1.0, 0.0, -0.0, 1]))") == [1, 1.0, 0.0, -0.0]
    # cyclic witnesses have no key: compared one by one, as rational trees
    assert col(engine, "findall(N, distinct(X, (member(N, [1, 2, 3]), X = f(X))), L)", "L") == [[1]]


def test_order_by_sorts_by_its_keys_and_keeps_ties_in_order(engine: Engine) -> None:
    found = ask(engine, "order_by([asc(X), desc(Y)], member(X-Y, [b-1, a-1, b-2, a-3]))")
    assert [(s["X"], s["Y"]) for s in found] == [("a", 3), ("a", 1), ("b", 2), ("b", 1)]
    found = ask(engine, "order_by([desc(X)], member(X-Y, [1-a, 2-b, 1-c]))")
    assert [s["Y"] for s in found] == ["b", "a", "c"]


def test_over_the_knowledge_base(engine: Engine) -> None:
    fruit = "rdfs_individual_of(X, artprof:'Fruit')"
    every = col(engine, fruit)
    assert len(every) >= 2
    assert col(engine, f"limit(1, {fruit})") == every[:1]
    assert col(engine, f"order_by([desc(X)], {fruit})") == sorted(every, reverse=True)
    assert col(engine, f"distinct(X, ({fruit} ; {fruit}))") == every
    assert iri("apple1") in every


@pytest.mark.parametrize(
    ("goal", "error"),
    [
        ("limit(N, true)", InstantiationError),
        ("offset(-1, true)", QueryDomainError),
        ("call_nth(true, 0)", QueryDomainError),
        ("order_by([], true)", QueryDomainError),
        ("order_by([asc(X)|T], true)", InstantiationError),
        ("limit(1, G)", InstantiationError),
    ],
)
def test_bad_arguments(engine: Engine, goal: str, error: type) -> None:
    with pytest.raises(error):
        ask(engine, goal)


def test_order_by_of_an_endless_goal_is_stopped_by_the_time_limit(kb: KnowledgeBase) -> None:
    # order_by/2 needs every solution before its first: an endless goal runs to the
    # limit (as in SWI-Prolog, where it runs out of memory)
    short = Engine(kb, time_limit=0.3)
    with pytest.raises(QueryTimeout):
        ask(short, "order_by([asc(X)], (repeat, X = a))")
