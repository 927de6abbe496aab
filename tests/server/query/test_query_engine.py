"""Solver semantics: control, cut, negation, collectors, limits, laziness, threads."""

from __future__ import annotations

import threading
import time

import pytest
from query_support import ask, col, one

from artprof_server.errors import (
    InstantiationError,
    QueryError,
    QueryTimeout,
    QueryTypeError,
    ResourceLimitExceeded,
    UnknownPredicate,
)
from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.query import Engine

RULES = """
parent(tom, bob).
parent(tom, liz).
parent(bob, ann).
parent(bob, pat).
parent(pat, jim).
ancestor(X, Y) :- parent(X, Y).
ancestor(X, Y) :- parent(X, Z), ancestor(Z, Y).

first_child(P, C) :- parent(P, C), !.
classify(X, small) :- X < 10, !.
classify(X, medium) :- X < 100, !.
classify(_, large).
t(1). t(2). t(3).
cut_in_or(X) :- ( t(X), X >= 2, ! ; X = 99 ).
cut_in_then(X, Y) :- ( t(X) -> t(Y), ! ; true ).
no_cut_leak(X) :- \\+ (t(X), !), true.
no_cut_leak(late).
call_cut(X) :- call((t(X), !)).
call_cut(4).
count(N, N) :- !.
count(I, N) :- I1 is I + 1, count(I1, N).
loop :- loop.
nat(0).
nat(N) :- nat(M), N is M + 1.
len([], 0).
len([_|T], N) :- len(T, M), N is M + 1.
"""


@pytest.fixture
def rules(engine: Engine) -> Engine:
    engine.consult(RULES, "test.pl")
    return engine


def test_backtracking_order(rules: Engine) -> None:
    assert col(rules, "parent(tom, X)") == ["bob", "liz"]
    assert col(rules, "ancestor(tom, X)") == ["bob", "liz", "ann", "pat", "jim"]
    assert col(rules, "ancestor(X, jim)") == ["pat", "tom", "bob"]


def test_conjunction_and_disjunction(rules: Engine) -> None:
    assert col(rules, "(X = 1 ; X = 2 ; X = 3), X > 1") == [2, 3]
    assert col(rules, "(X = a | X = b)") == ["a", "b"]


def test_cut_in_clause_body(rules: Engine) -> None:
    assert col(rules, "first_child(tom, X)") == ["bob"]
    assert [s["C"] for s in ask(rules, "member(X, [5, 50, 500]), classify(X, C)")] == [
        "small",
        "medium",
        "large",
    ]


def test_cut_inside_disjunction_cuts_the_clause(rules: Engine) -> None:
    assert col(rules, "cut_in_or(X)") == [2]


def test_cut_inside_then_branch_is_transparent(rules: Engine) -> None:
    assert ask(rules, "cut_in_then(X, Y)") == [{"X": 1, "Y": 1}]


def test_cut_is_local_in_negation_and_call(rules: Engine) -> None:
    assert col(rules, "no_cut_leak(X)") == ["late"]
    assert col(rules, "call_cut(X)") == [1, 4]
    assert col(rules, "findall(Y, (t(Y), !), L), member(X, L)") == [1]
    assert col(rules, "t(X), once(t(_))") == [1, 2, 3]


def test_if_then_else(rules: Engine) -> None:
    assert col(rules, "( t(2) -> X = yes ; X = no )") == ["yes"]
    assert col(rules, "( t(7) -> X = yes ; X = no )") == ["no"]
    assert col(rules, "( t(X) -> true ; X = none )") == [1]
    assert ask(rules, "( t(7) -> X = yes )") == []
    assert col(rules, "( t(X) *-> true ; X = none )") == [1, 2, 3]
    assert col(rules, "( t(7) *-> X = y ; X = none )") == ["none"]
    # the condition's bindings stay; only its other solutions are cut
    assert col(
        rules, "( member(X-Y, [1-a, 2-b]), X > 1 -> true ; Y = z ), Y = X2, X2 = X2", "Y"
    ) == ["b"]


def test_negation(rules: Engine) -> None:
    assert ask(rules, "\\+ parent(jim, _)") == [{}]
    assert ask(rules, "\\+ parent(tom, _)") == []
    assert ask(rules, "not(parent(jim, _))") == [{}]
    assert col(rules, "t(X), \\+ X = 2") == [1, 3]


def test_true_fail_false(rules: Engine) -> None:
    assert ask(rules, "true") == [{}]
    assert ask(rules, "fail") == []
    assert ask(rules, "false") == []


def test_call_n(rules: Engine) -> None:
    assert col(rules, "call(parent, tom, X)") == ["bob", "liz"]
    assert col(rules, "G = parent(tom), call(G, X)") == ["bob", "liz"]
    assert col(rules, "call(format(atom(X), '~w~w'), [a, b])") == ["ab"]
    assert one(rules, "X = 3, call(plus(1), X, Y)")["Y"] == 4
    with pytest.raises(InstantiationError):
        ask(rules, "call(_)")


def test_findall_forall_aggregate(rules: Engine) -> None:
    assert one(rules, "findall(X-Y, parent(X, Y), L)")["L"][0] == {"term": ["-", "tom", "bob"]}
    assert one(rules, "findall(X, fail, L)")["L"] == []
    assert one(rules, "findall(X, t(X), L, [end])")["L"] == [1, 2, 3, "end"]
    assert ask(rules, "forall(parent(tom, _X), ancestor(tom, _X))") == [{}]
    assert ask(rules, "forall(t(_X), _X < 3)") == []
    assert one(rules, "aggregate_all(count, ancestor(tom, _), N)")["N"] == 5
    assert one(rules, "aggregate_all(count, fail, N)")["N"] == 0
    assert one(rules, "aggregate_all(sum(X), t(X), S)")["S"] == 6
    assert one(rules, "aggregate_all(sum(X), fail, S)")["S"] == 0
    assert one(rules, "aggregate_all(max(X), t(X), S)")["S"] == 3
    assert one(rules, "aggregate_all(min(X * 2), t(X), S)")["S"] == 2
    assert ask(rules, "aggregate_all(max(X), fail, S)") == []
    assert one(rules, "aggregate_all(bag(X), member(X, [c, a, c]), S)")["S"] == ["c", "a", "c"]
    assert one(rules, "aggregate_all(set(X), member(X, [c, a, c]), S)")["S"] == ["a", "c"]
    assert one(rules, "aggregate_all(max(X, Y), member(X-Y, [1-a, 3-b, 2-c]), M)")["M"] == {
        "term": ["max", 3, "b"]
    }
    assert one(rules, "aggregate_all(min(X, Y), member(X-Y, [1-a, 3-b, 0-c]), M)")["M"] == {
        "term": ["min", 0, "c"]
    }


def test_findall_copies_and_keeps_outer_bindings(rules: Engine) -> None:
    found = one(rules, "Y = 1, findall(X-Y-Z, member(X, [a, b]), L)")
    assert found["L"][0]["term"][1] == {"term": ["-", "a", 1]}
    fresh = found["L"][0]["term"][2]
    assert isinstance(fresh, str) and fresh.startswith("_G")


def test_nested_findall(rules: Engine) -> None:
    assert one(rules, "findall(L, (t(X), findall(Y, (t(Y), Y =< X), L)), R)")["R"] == [
        [1],
        [1, 2],
        [1, 2, 3],
    ]


def test_catch_and_throw(rules: Engine) -> None:
    assert one(rules, "catch(throw(oops), E, true)")["E"] == "oops"
    # the ISO error term: error(evaluation_error(zero_divisor), Context)
    assert one(rules, "catch(X is 1 / 0, error(Kind, _), true)")["Kind"] == {
        "term": ["evaluation_error", "zero_divisor"]
    }
    assert col(rules, "catch(member(X, [1, 2]), _, true)") == [1, 2]
    with pytest.raises(QueryError, match="Unhandled exception: boom"):
        ask(rules, "throw(boom)")
    with pytest.raises(QueryError, match="Unhandled exception: a"):
        ask(rules, "catch(throw(a), b, true)")  # the catcher does not unify: a escapes


def test_uncaught_throw_with_other_ball(rules: Engine) -> None:
    with pytest.raises(QueryError):
        ask(rules, "catch(throw(a), b, true)")


def test_user_recursion(rules: Engine) -> None:
    assert one(rules, "len([a, b, c], N)")["N"] == 3
    # a generous limit: this checks deep recursion, not speed (it timed out under load)
    with rules.query("numlist(1, 20000, L), len(L, N)", time_limit=60) as q:
        solution = q.next_solution()
    assert solution is not None and solution["N"] == 20000


def test_count_to_200000_without_python_recursion(rules: Engine) -> None:
    q = rules.query("count(0, 200000)", time_limit=60)
    assert q.next_solution() == {}
    q.close()


def test_deep_non_tail_recursion(rules: Engine) -> None:
    q = rules.query("numlist(1, 100000, L), len(L, N)", time_limit=60)
    assert q.next_solution()["N"] == 100000
    q.close()


def test_infinite_loop_hits_time_limit_and_engine_survives(rules: Engine) -> None:
    started = time.monotonic()
    q = rules.query("loop", time_limit=0.5)
    with pytest.raises(QueryTimeout, match=r"0\.5 s"):
        q.next_solution()
    assert 0.45 < time.monotonic() - started < 3.0
    assert q.closed
    assert q.next_solution() is None
    assert col(rules, "t(X)") == [1, 2, 3]


def test_time_limit_counts_per_next_solution(rules: Engine) -> None:
    q = rules.query("nat(X), X mod 20000 =:= 0", time_limit=5)
    assert q.next_solution()["X"] == 0
    with pytest.raises(QueryTimeout):
        q.next_solution(time_limit=0.05)
    assert q.closed


def test_trail_limit() -> None:
    # The trail limit is under test, not the time limit: a loaded machine must not turn
    # this into a timeout.
    engine = Engine(KnowledgeBase(), max_trail=1000, time_limit=120)
    with pytest.raises(ResourceLimitExceeded, match="1000"):
        engine.solutions("between(1, 3, _), numlist(1, 5000, L), length(L2, 5000), L2 = L")
    engine.consult("grow(N) :- N > 0, N1 is N - 1, grow(N1), true.\ngrow(0).", "g.pl")
    with pytest.raises(ResourceLimitExceeded):
        engine.solutions("grow(100000) ; true")


def test_lazy_solutions_from_an_infinite_generator(rules: Engine) -> None:
    started = time.monotonic()
    q = rules.query("between(1, inf, X)")
    assert [q.next_solution()["X"] for _ in range(3)] == [1, 2, 3]
    assert time.monotonic() - started < 1.0
    q.close()
    q.close()  # idempotent
    q = rules.query("nat(X)")
    assert [q.next_solution()["X"] for _ in range(4)] == [0, 1, 2, 3]
    q.close()


def test_solution_excludes_underscore_variables(rules: Engine) -> None:
    assert ask(rules, "_X = 1, Y = 2, _ = 3") == [{"Y": 2}]


def test_solutions_stay_valid_after_backtracking(rules: Engine) -> None:
    q = rules.query("member(X, [f(A), g(B)])")
    first = q.next_solution()
    second = q.next_solution()
    assert first["X"].name == "f" and second["X"].name == "g"
    q.close()


def test_unknown_predicate_detected_at_query_creation(engine: Engine) -> None:
    with pytest.raises(UnknownPredicate) as info:
        engine.query("member(X, [1]), no_such_predicate(X)")
    assert info.value.indicator == "no_such_predicate/1"
    with pytest.raises(UnknownPredicate, match="member/3"):
        engine.query("member(X, [1], Y)")
    with pytest.raises(UnknownPredicate, match="nope/0"):
        engine.query("findall(X, (true ; \\+ nope), L)")
    with pytest.raises(UnknownPredicate, match="nope/2"):
        engine.query("maplist(nope, [1], L)")
    with pytest.raises(UnknownPredicate, match="nope/3"):
        engine.query("call(nope, a, b, c)")


def test_unknown_predicate_at_run_time(engine: Engine) -> None:
    with pytest.raises(UnknownPredicate, match="foo/1"):
        engine.solutions("G = foo(1), call(G)")


def test_dynamic_predicates_fail_quietly(engine: Engine) -> None:
    engine.consult(":- dynamic(seen/1).", "d.pl")
    assert engine.solutions("seen(X)") == []


def test_error_closes_the_query(engine: Engine) -> None:
    q = engine.query("member(X, [1, a]), Y is X + 1")
    assert q.next_solution()["Y"] == 2
    with pytest.raises(QueryTypeError):
        q.next_solution()
    assert q.closed


def test_type_errors_for_goals(engine: Engine) -> None:
    with pytest.raises(QueryTypeError):
        engine.solutions("X = 1, call(X)")


def test_concurrent_queries_in_threads(rules: Engine) -> None:
    errors: list[BaseException] = []
    results: dict[int, list[object]] = {}

    def work(i: int) -> None:
        try:
            for _ in range(20):
                found = rules.solutions(f"ancestor(tom, X), Y = {i}")
                assert [s["Y"] for s in found] == [i] * 5
            q = rules.query(f"between(1, inf, X), X mod {i + 2} =:= 0")
            results[i] = [q.next_solution()["X"] for _ in range(3)]
            q.close()
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert results[0] == [2, 4, 6]
    assert results[3] == [5, 10, 15]


def test_interleaved_queries_in_one_thread(rules: Engine) -> None:
    a = rules.query("t(X)")
    b = rules.query("parent(tom, X)")
    assert a.next_solution()["X"] == 1
    assert b.next_solution()["X"].name == "bob"
    assert a.next_solution()["X"] == 2
    assert b.next_solution()["X"].name == "liz"
    assert b.next_solution() is None
    assert a.next_solution()["X"] == 3
    a.close()


def test_query_iteration_and_run(rules: Engine) -> None:
    with rules.query("t(X)") as q:
        assert [s["X"] for s in q] == [1, 2, 3]
    assert len(rules.run("t(X)")) == 3


def test_lambda_and_maplist(engine: Engine) -> None:
    assert one(engine, "maplist([X, Y]>>(Y is X * 2), [1, 2, 3], L)")["L"] == [2, 4, 6]
    assert one(engine, "N = 10, maplist([X, Y]>>(Y is X + N), [1], L)")["L"] == [11]
    assert one(engine, "foldl([X, A0, A]>>(A is A0 + X), [1, 2, 3], 0, S)")["S"] == 6
    assert one(engine, "include([X]>>(X > 1), [1, 2, 3], L)")["L"] == [2, 3]
    assert one(engine, "exclude([X]>>(X > 1), [1, 2, 3], L)")["L"] == [1]
    found = one(engine, "partition([X]>>(X > 1), [1, 2, 3], I, E)")
    assert (found["I"], found["E"]) == ([2, 3], [1])
    assert ask(engine, "maplist(=(a), [a, a])") == [{}]


def test_cyclic_terms_do_not_hang(engine: Engine) -> None:
    with pytest.raises(ResourceLimitExceeded, match="cyclic"):
        engine.solutions("X = f(X)")
    with pytest.raises(ResourceLimitExceeded):
        engine.solutions("X = [a|X], copy_term(X, Y)")
    # the unification ends (rational trees); the answer holds a cyclic term
    with pytest.raises(ResourceLimitExceeded, match="cyclic"):
        engine.solutions("X = f(X), Y = f(Y), X = Y", time_limit=0.5)
    assert engine.solutions("true") == [{}]


@pytest.mark.parametrize(
    "goal",
    ["bagof(X, G^member(X, G), L)", "aggregate_all(count, member(x, G), N)"],
)
def test_a_built_in_collecting_cheap_solutions_keeps_the_time_limit(goal: str) -> None:
    # regression (issue 12 held-out run): each solution took fewer steps than the
    # machine's check interval, so a collecting built-in never saw the deadline
    engine = Engine(KnowledgeBase(), time_limit=0.5)
    started = time.monotonic()
    with pytest.raises(QueryTimeout):
        engine.run(goal)
    assert time.monotonic() - started < 30  # the limit, not forever
