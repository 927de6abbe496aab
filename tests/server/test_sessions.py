"""QueryManager: json_prolog's query / next_solution / finish without HTTP."""

from __future__ import annotations

import threading
import time

import pytest

from artprof_server.access import ANONYMOUS
from artprof_server.config import Settings
from artprof_server.errors import ArtprofError, QueryIdInUse, ResourceLimitExceeded, WrongQueryId
from artprof_server.services import build_services
from artprof_server.sessions import QueryManager


@pytest.fixture(scope="module")
def engine():
    return build_services(Settings(ontology=[])).engine


def test_idle_queries_expire_and_busy_ones_do_not(engine) -> None:
    manager = QueryManager(engine, idle_timeout=0.2)
    manager.open("between(1, 10, X)", "idle")
    manager.open("between(1, 10, X)", "used")
    time.sleep(0.15)
    assert manager.next("used") == [{"X": 1}]  # touching it resets its clock
    time.sleep(0.1)
    assert manager.expire_idle() == 1
    with pytest.raises(WrongQueryId):
        manager.next("idle")
    assert manager.next("used") == [{"X": 2}]


def test_expired_query_is_reaped_by_the_next_open(engine) -> None:
    manager = QueryManager(engine, idle_timeout=0.05)
    manager.open("true", "old")
    time.sleep(0.1)
    manager.open("true", "new")
    assert len(manager) == 1


def test_open_limit_and_id_in_use(engine) -> None:
    manager = QueryManager(engine, max_open=2)
    manager.open("true", "a")
    with pytest.raises(QueryIdInUse):
        manager.open("true", "a")
    manager.open("true", "b")
    with pytest.raises(ResourceLimitExceeded):
        manager.open("true", "c")
    assert manager.finish_all() == 2


def test_an_error_while_solving_finishes_the_query(engine) -> None:
    manager = QueryManager(engine)
    manager.open("X is 1 / 0", "div")
    with pytest.raises(Exception) as info:
        manager.next("div")
    assert info.value.code == "evaluation_error"
    with pytest.raises(WrongQueryId):
        manager.next("div")


def test_run_reports_more(engine) -> None:
    manager = QueryManager(engine, max_solutions=3)
    assert manager.run("between(1, 5, X)") == ([{"X": 1}, {"X": 2}, {"X": 3}], True, [])
    assert manager.run("between(1, 2, X)") == ([{"X": 1}, {"X": 2}], False, [])


def test_each_token_has_its_own_limit_of_open_queries(engine) -> None:
    from artprof_server.access import Role, TokenTable

    table = TokenTable({"one": Role.READ, "two": Role.READ})
    one, two = table.authenticate("one"), table.authenticate("two")
    manager = QueryManager(engine, max_open=5, max_open_per_caller=2)
    first = manager.open("true", caller=one)
    manager.open("true", caller=one)
    with pytest.raises(ResourceLimitExceeded) as info:
        manager.open("true", caller=one)
    assert "this token" in info.value.message and info.value.details["limit"] == 2
    # the other token is not held back by the first one's queries
    second = manager.open("true", caller=two)
    manager.finish(second.id, caller=two)
    # finishing one frees one place for its owner only
    manager.finish(first.id, caller=one)
    manager.open("true", caller=one)
    assert len(manager) == 2
    assert manager.finish_all() == 2
    manager.open("true", caller=one)  # finish_all frees every token's places
    manager.open("true", caller=one)


BOUNDED_GOALS = [
    "X is 1+1",
    "member(X, [a, b, c])",
    "between(1, 5, X)",
    "X = 'ünï', atom_length(X, N)",
    "fail",
]


@pytest.mark.parametrize("goal", BOUNDED_GOALS)
@pytest.mark.parametrize("limit", [None, 1, 2])
def test_run_bounded_answers_as_run(engine, goal, limit) -> None:
    manager = QueryManager(engine)
    assert manager.run_bounded(goal, limit, ANONYMOUS, 0.5) == manager.run(goal, limit)


def test_run_bounded_leaves_unbounded_goals_to_run(engine) -> None:
    manager = QueryManager(engine)
    assert manager.run_bounded("findall(X, member(X, [a]), L)", None, ANONYMOUS, 0.5) is None
    assert manager.run_bounded("X is 1+1", None, ANONYMOUS, 0.0) is None  # the caller gave none
    assert manager.run_bounded("true, " * 1000 + "true", None, ANONYMOUS, 0.5) is None  # long text


def test_run_bounded_past_its_budget_changes_nothing_and_run_answers(engine) -> None:
    manager = QueryManager(engine)
    goal = "between(1, 200000, X), X >= 200000"
    assert manager.run_bounded(goal, None, ANONYMOUS, 0.002) is None
    assert manager.run(goal)[:2] == ([{"X": 200000}], False)
    assert len(manager) == 0


def test_run_bounded_raises_the_query_errors_run_raises(engine) -> None:
    manager = QueryManager(engine)
    for goal in ["X is foo + 1", "X = f("]:
        with pytest.raises(ArtprofError) as bounded:
            manager.run_bounded(goal, None, ANONYMOUS, 0.5)
        with pytest.raises(ArtprofError) as threaded:
            manager.run(goal)
        assert type(bounded.value) is type(threaded.value)
        assert bounded.value.details == threaded.value.details


def test_run_bounded_never_waits_for_a_write(engine) -> None:
    """While another thread applies a write (holds the knowledge base's lock), the bounded
    path steps aside at once instead of blocking its caller (the event loop)."""
    manager = QueryManager(engine)
    held, release = threading.Event(), threading.Event()

    def writer() -> None:
        with engine.kb.lock:
            held.set()
            release.wait(10)

    thread = threading.Thread(target=writer)
    thread.start()
    try:
        assert held.wait(10)
        started = time.monotonic()
        assert manager.run_bounded("X is 1+1", None, ANONYMOUS, 0.5) is None
        assert time.monotonic() - started < 1.0
    finally:
        release.set()
        thread.join()
    assert manager.run_bounded("X is 1+1", None, ANONYMOUS, 0.5) == ([{"X": 2}], False, [])


@pytest.mark.parametrize(
    "goal",
    [
        "between(1, inf, X), X < 0",
        # one built-in call that never ends (a walk over a cyclic list): regression too
        "X = [a|X], flatten(X, F)",
    ],
    ids=["steps", "one-endless-call"],
)
def test_finishing_a_query_while_its_step_runs_cancels_the_step(goal: str) -> None:
    """Regression: finish closed the query under a step running in another request;
    the machine lost its choicepoints and the step answered "no more solutions" (an
    empty list) for a goal that had not failed. Now the step is cancelled and its
    request told the query was finished; finish does not wait for it."""
    engine = build_services(Settings(ontology=[], query_time_limit=60.0)).engine
    manager = QueryManager(engine)
    session = manager.open(goal)  # runs until stopped
    outcome: list[object] = []

    def step() -> None:
        try:
            outcome.append(manager.next(session.id))
        except ArtprofError as exc:
            outcome.append(exc)

    stepping = threading.Thread(target=step)
    stepping.start()
    deadline = time.monotonic() + 10
    while not session.lock.locked() and time.monotonic() < deadline:
        time.sleep(0.001)
    time.sleep(0.05)  # well inside the machine
    manager.finish(session.id)
    stepping.join(timeout=10)  # long before the 60 s time limit
    assert not stepping.is_alive(), "the step went on after its query was finished"
    assert len(outcome) == 1 and isinstance(outcome[0], WrongQueryId), outcome
    assert "finished while this step ran" in str(outcome[0])
    assert session.query.closed and engine.memory.total() == 0
    with pytest.raises(WrongQueryId):
        manager.next(session.id)
