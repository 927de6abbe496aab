"""Which goals the engine can bound before they run (artprof_server.query.cost)."""

from __future__ import annotations

import pytest

from artprof_server.query import Engine

RULES = """
apple(X) :- rdfs_individual_of(X, artprof:'Apple'), X \\== nothing.
fruit_in(X, C) :- rdfs_individual_of(X, C).
count_up(N, N).
count_up(N, M) :- N < M, N1 is N + 1, count_up(N1, M).
every_fruit(L) :- findall(X, rdfs_individual_of(X, artprof:'Fruit'), L).
run_it(G) :- G.
"""

BOUNDED = [
    "X is 1+1",
    "X = f(Y), Y = 2, X == f(2)",
    "rdfs_individual_of(X, artprof:'Fruit')",
    "rdf(artprof:apple1, P, O)",
    "member(X, [a, b, c]), X \\== b",  # a library predicate: its clauses are steps
    "between(1, 1000000000, X), X > 10",  # a generator: one step per solution
    "( atom(a) -> X = 1 ; X = 2 ), \\+ X = 3",
    "apple(X)",
    "count_up(1, 1000000)",  # recursion is steps: the time limit sees it
    "X = findall",  # an atom that is no call of findall/3
    "reverse(X, [1, 2])",  # library clauses over bounded helpers
    "permutation(P, [a, b])",
    "append(L, [[a], [b]])",
]

UNBOUNDED = [
    "findall(X, rdfs_individual_of(X, artprof:'Fruit'), L)",  # one call walks an index
    "numlist(1, 100000000, L)",  # work proportional to a count it is given
    "length(L, 100000000)",
    "atom_codes(A, L)",
    "call(X = 1)",
    "G = true, G",  # a variable in a goal position
    "G = true, call(G)",
    "( true ; G )",
    "rdf(S, P, O)",  # every argument unbound: the whole knowledge base in one call
    "fruit_in(X, artprof:'Apple')",  # in the clause both arguments are variables
    "every_fruit(L)",  # a user predicate that reaches findall/3
    "run_it(true)",  # a clause whose body is a variable
    "assertz(seen(a))",  # writes are never bounded
    "X = f(findall(a, true, L))",  # findall/3 as data still counts (conservative)
]


@pytest.fixture
def engine_with_rules(engine: Engine) -> Engine:
    engine.consult(RULES, "cost_rules.pl")
    return engine


@pytest.mark.parametrize("goal", BOUNDED)
def test_bounded_goals(engine_with_rules: Engine, goal: str) -> None:
    assert engine_with_rules.is_bounded(engine_with_rules.query(goal).goal)


@pytest.mark.parametrize("goal", UNBOUNDED)
def test_unbounded_goals(engine_with_rules: Engine, goal: str) -> None:
    assert not engine_with_rules.is_bounded(engine_with_rules.query(goal).goal)


def test_every_bounded_builtin_is_a_registered_builtin(engine: Engine) -> None:
    """A name in the list that matches nothing would be a typo hiding a slower path (or,
    after a rename, a user predicate of that name treated as a built-in)."""
    from artprof_server.query.cost import BOUNDED_BUILTINS

    missing = sorted(k for k in BOUNDED_BUILTINS if k not in engine.builtins.table)
    assert missing == []
