"""Cyclic terms (``X = f(X)``, rational trees).

Three things hold:

* where SWI-Prolog gives an answer, this engine gives the same one: ``==``, ``compare/3``,
  ``=``, ``ground/1``, ``term_variables/2``, ``copy_term/2``, ``findall/3`` and
  ``throw/1`` end on rational trees, a cyclic list is a ``type_error(list, _)`` to the list
  built-ins, ``assertz/1`` refuses a cyclic clause, the writer prints
  ``@(Skeleton, Bindings)`` (the differential corpus, corpus/cyclic.txt, checks these
  against SWI-Prolog itself; this file holds the cases without it);
* where SWI-Prolog runs forever too (``flatten/2`` of a cyclic list), the time limit,
  the fast path's budget and ``finish`` stop the walk (finish: tests/server/test_sessions.py);
* no built-in, whatever argument is cyclic, runs past the time limit or fails with an
  internal error (regression: ``assertz/1``, ``print/1``, ``term_string/2``,
  ``rdf_has/3`` ... on a cyclic term walked it forever inside one call, which no limit
  stopped: a worker thread lost for good).
"""

from __future__ import annotations

import queue
import threading
import time

import pytest

from artprof_server.access import ANONYMOUS
from artprof_server.config import Settings
from artprof_server.errors import ArtprofError, QueryTimeout, ResourceLimitExceeded
from artprof_server.query.builtins import CONTROL
from artprof_server.services import build_services
from artprof_server.sessions import QueryManager

TIME_LIMIT = 0.3


@pytest.fixture(scope="module")
def manager() -> QueryManager:
    return build_services(Settings(ontology=[], query_time_limit=TIME_LIMIT)).queries


def answer(manager: QueryManager, goal: str) -> object:
    """The first solution's ``R`` (the cyclic variables of ``goal`` are not in it: an
    answer holding one is refused, JSON has no cycles)."""
    found = manager.run(f"findall(R, ({goal}), [R|_])", limit=1).solutions
    return found[0]["R"] if found else None


@pytest.mark.parametrize(
    ("goal", "expected"),
    [
        ("X = f(X), Y = f(Y), (X == Y -> R = yes ; R = no)", "yes"),
        ("X = f(X), Y = f(f(Y)), (X == Y -> R = yes ; R = no)", "yes"),
        ("X = f(X, a), Y = f(Y, b), compare(R, X, Y)", "<"),
        ("X = f(X, b), Y = f(Y, a), compare(R, X, Y)", ">"),
        ("X = [a|X], Y = [a, b|Y], compare(R, X, Y)", "<"),
        ("X = f(X), Y = f(Y), X = Y, R = unified", "unified"),
        ("X = f(X, a), Y = f(Y, b), (X = Y -> R = yes ; R = no)", "no"),
        ("X = f(X), Y = f(Y), (unify_with_occurs_check(X, Y) -> R = yes ; R = no)", "yes"),
        ("(unify_with_occurs_check(f(X, Y), f(Y, g(X))) -> R = yes ; R = no)", "no"),
        ("X = f(X), (ground(X) -> R = yes ; R = no)", "yes"),
        ("X = f(X, _), (ground(X) -> R = yes ; R = no)", "no"),
        (
            "X = f(g(X, A), B), term_variables(X, V), (V == [A, B] -> R = in_order ; R = V)",
            "in_order",
        ),
        ("X = f(X), (cyclic_term(X) -> R = yes ; R = no)", "yes"),
        ("X = f(a, [b]), (acyclic_term(X) -> R = yes ; R = no)", "yes"),
        ("X = [a|X], (is_list(X) -> R = yes ; R = no)", "no"),
        ("X = [a|X], catch(length(X, _), error(type_error(R, _), _), true)", "list"),
        ("X = [a|X], catch(memberchk(b, X), error(type_error(R, _), _), true)", "list"),
        ("X = [1|X], catch(msort(X, _), error(type_error(R, _), _), true)", "list"),
        ("X = [a|X], catch(atom_codes(_, X), error(type_error(R, _), _), true)", "list"),
        (
            "X = f(X), catch(assertz(p(X)), error(R, _), true)",
            {"term": ["representation_error", "cyclic_term"]},
        ),
        ("X = f(X), term_to_atom(X, A), sub_atom(A, 0, 2, _, R)", "@("),
        ("X = f(X), copy_term(X, Y), (X == Y, cyclic_term(Y) -> R = yes ; R = no)", "yes"),
        ("X = f(X), findall(X, true, [Z]), (Z == X -> R = yes ; R = no)", "yes"),
        ("X = f(X), catch(throw(X), B, true), (B == X -> R = yes ; R = no)", "yes"),
    ],
)
def test_what_swi_prolog_answers(manager: QueryManager, goal: str, expected: object) -> None:
    assert answer(manager, goal) == expected


def test_a_cyclic_term_is_written_as_swi_prolog_writes_it(manager: QueryManager) -> None:
    # (variables named _X are not in the answer)
    written = manager.run("_X = f(_Y, 1), _Y = g(_X), term_to_atom(_X, A)").solutions[0]["A"]
    # @(_1,[_1=f(g(_1),1)]) but for the variable's name
    skeleton, _, binding = written.partition(",[")
    name = skeleton.removeprefix("@(")
    assert name.startswith("_")
    assert binding == f"{name}=f(g({name}),1)])"


def test_an_answer_holding_a_cyclic_term_is_refused(manager: QueryManager) -> None:
    with pytest.raises(ResourceLimitExceeded, match="cyclic"):
        manager.run("X = f(X)")


# Walks SWI-Prolog does not end either: the limits stop them.
ENDLESS_WALKS = [
    "X = [a|X], flatten(X, F)",
    "X = [a|X], nth0(I, X, b)",
    "X = [a|X], member(b, X)",
]


@pytest.mark.parametrize("goal", ENDLESS_WALKS)
def test_the_time_limit_stops_it(manager: QueryManager, goal: str) -> None:
    with pytest.raises(QueryTimeout):
        manager.run(goal)


def test_the_bounded_path_gives_it_up(manager: QueryManager) -> None:
    """The fast path's run on the event loop answers None (past its budget): the goal
    then runs in a worker, where only the time limit stops it."""
    assert manager.run_bounded(ENDLESS_WALKS[0], None, ANONYMOUS, 0.002) is None


CYCLIC = "X = f(X, 1), Y = f(f(Y, 1), 1), L = [a|L], M = [a, a|M]"


def every_builtin_with_a_cyclic_argument(manager: QueryManager) -> list[str]:
    """Each built-in with one cyclic argument (a compound or a list) in each position,
    the others unbound; and with two or more arguments, every one cyclic (two equal
    rational trees of different shapes, or a compound and a list, alternating)."""
    table = manager.engine.builtins.table
    goals = []
    for (name, arity), (kind, _) in sorted(table.items()):
        if kind == CONTROL or arity == 0:
            continue
        quoted = "'" + name.replace("\\", "\\\\").replace("'", "\\'") + "'"
        calls = []
        for position in range(arity):
            for cyclic in ("X", "L"):
                args = [f"_A{i}" for i in range(arity)]
                args[position] = cyclic
                calls.append(args)
        if arity >= 2:
            for pair in (("X", "Y"), ("L", "M"), ("X", "L")):
                calls.append([pair[i % 2] for i in range(arity)])
        goals += [f"{CYCLIC}, catch({quoted}({', '.join(args)}), _, true)" for args in calls]
    return goals


def test_no_builtin_runs_past_its_limit_on_a_cyclic_argument(manager: QueryManager) -> None:
    goals = every_builtin_with_a_cyclic_argument(manager)
    assert len(goals) > 900
    todo: queue.Queue[str] = queue.Queue()
    done: queue.Queue[tuple[str, float, BaseException | None]] = queue.Queue()  # (goal, s, crash)

    def work() -> None:
        while True:
            goal = todo.get()
            started = time.monotonic()
            try:
                manager.run(f"findall(x, ({goal}), _)")
                outcome: BaseException | None = None
            except ArtprofError:
                outcome = None  # an error of the query: a clear answer
            except BaseException as exc:  # an internal error: a 500 over HTTP
                outcome = exc
            done.put((goal, time.monotonic() - started, outcome))

    # daemon: a walk that never ends would keep a plain thread (and pytest) alive
    threading.Thread(target=work, daemon=True).start()
    for goal in goals:
        todo.put(goal)
        try:
            # a hundred times the limit: a call that is not back by then never will be
            # (how long each call takes is for bench/, not for a test on a busy machine)
            finished, _, crash = done.get(timeout=100 * TIME_LIMIT)
        except queue.Empty:
            pytest.fail(f"{goal} ran past the time limit and did not come back")
        assert finished == goal
        assert crash is None, f"{goal}: {crash!r}"
