"""Cyclic terms (``X = f(X)``): every built-in that walks a term is held to the running
step's limits, so a walk that never ends is stopped by the time limit, by the fast
path's budget and by ``finish`` (regression: each of these goals ran forever; finish:
tests/server/test_sessions.py)."""

from __future__ import annotations

import pytest

from artprof_server.access import ANONYMOUS
from artprof_server.config import Settings
from artprof_server.errors import QueryTimeout
from artprof_server.services import build_services
from artprof_server.sessions import QueryManager

ENDLESS_WALKS = [
    "X = f(X), Y = f(Y), X == Y",
    "X = f(X), Y = f(Y), X \\== Y",
    "X = f(X), Y = f(Y), compare(O, X, Y)",
    "X = f(X), Y = f(Y), X @< Y",
    "X = [a|X], length(X, N)",
    "X = [a|X], memberchk(b, X)",
    "X = f(X), ground(X)",
    "X = f(X), term_variables(X, V)",
    "X = [a|X], flatten(X, F)",
]


@pytest.fixture(scope="module")
def manager() -> QueryManager:
    return build_services(Settings(ontology=[], query_time_limit=0.5)).queries


@pytest.mark.parametrize("goal", ENDLESS_WALKS)
def test_the_time_limit_stops_it(manager: QueryManager, goal: str) -> None:
    with pytest.raises(QueryTimeout):
        manager.run(goal)


@pytest.mark.parametrize("goal", ENDLESS_WALKS[:3])
def test_the_bounded_path_gives_it_up(manager: QueryManager, goal: str) -> None:
    """The fast path's run on the event loop answers None (past its budget): the goal
    then runs in a worker, where only the time limit stops it."""
    assert manager.run_bounded(goal, None, ANONYMOUS, 0.002) is None
