"""End to end: a real uvicorn on 127.0.0.1, spoken to through the Python client."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

import artprof
from artprof_server.config import Settings

APPLE_NS = "http://artprof.org/kb/e2e/apple_"


def test_incremental_query_survives_concurrent_asserts(live_server) -> None:
    with artprof.Prolog(live_server.url) as prolog:
        prolog.assert_triples((f"{APPLE_NS}{i}", "rdf:type", "artprof:Apple") for i in range(200))
        seen: list[str] = []
        stop = threading.Event()

        def writer() -> None:
            with artprof.Prolog(live_server.url) as other:
                i = 200
                while not stop.is_set() and i < 600:
                    other.assert_triples([(f"{APPLE_NS}{i}", "rdf:type", "artprof:Apple")])
                    i += 1

        thread = threading.Thread(target=writer)
        thread.start()
        try:
            with prolog.query("rdf(X, rdf:type, artprof:'Apple')", chunk_size=7) as q:
                for solution in q.solutions():
                    seen.append(solution["X"])
        finally:
            stop.set()
            thread.join()
        assert len(seen) == len(set(seen)), "a solution was repeated"
        assert {f"{APPLE_NS}{i}" for i in range(200)} <= set(seen)


def test_ten_concurrent_clients_get_their_own_answers(live_server) -> None:
    def client(n: int) -> list[int]:
        with (
            artprof.Prolog(live_server.url) as prolog,
            prolog.query(f"between(1, {n}, X)", chunk_size=3) as q,
        ):
            return [s["X"] for s in q.solutions()]

    with ThreadPoolExecutor(max_workers=10) as pool:
        results = list(pool.map(client, range(10, 20)))
    assert results == [list(range(1, n + 1)) for n in range(10, 20)]


def test_runaway_query_does_not_block_other_clients(live_server_factory) -> None:
    server = live_server_factory(Settings(query_time_limit=5.0))
    with artprof.Prolog(server.url) as prolog:
        prolog.load_rules("spin :- spin.\n", source="spin")
        errors: list[Exception] = []
        runaway_stopped = threading.Event()

        def runaway() -> None:
            with artprof.Prolog(server.url) as other:
                try:
                    other.once("spin")
                except artprof.QueryTimeoutError as exc:
                    errors.append(exc)
                finally:
                    runaway_stopped.set()

        thread = threading.Thread(target=runaway)
        thread.start()
        time.sleep(0.2)
        answers = [prolog.once("X is 6 * 7") for _ in range(20)]
        # all twenty answers came while the runaway was still spinning
        assert not runaway_stopped.is_set()
        thread.join()
        assert answers == [{"X": 42}] * 20
        assert len(errors) == 1 and errors[0].code == "time_limit_exceeded"
        assert prolog.health()["status"] == "ok"


def test_once_without_solution_and_finish_all(live_server) -> None:
    with artprof.Prolog(live_server.url) as prolog:
        assert prolog.once("rdf(X, rdf:type, artprof:'Unicorn')") == {}
        queries = [prolog.query("member(X, [a, b, c])") for _ in range(3)]
        prolog.finish_all()
        with pytest.raises(artprof.WrongQueryIdError):
            list(queries[0].solutions())


def test_syntax_error_reaches_the_client_with_position(live_server) -> None:
    with artprof.Prolog(live_server.url) as prolog:
        with pytest.raises(artprof.PrologSyntaxError) as info:
            prolog.once("member(X, [a,\n b")
        assert info.value.line == 2


def test_disk_store_keeps_what_was_acknowledged_across_a_restart(
    tmp_path, live_server_factory
) -> None:
    settings = Settings(store="disk", store_path=tmp_path, query_time_limit=2.0)
    first = live_server_factory(settings)
    with artprof.Prolog(first.url) as prolog:
        prolog.assert_triples([(f"{APPLE_NS}kept", "rdf:type", "artprof:Apple")])
    first.stop()
    second = live_server_factory(settings)
    with artprof.Prolog(second.url) as prolog:
        assert prolog.all_solutions(f"rdfs_individual_of('{APPLE_NS}kept', artprof:'Fruit')") == [
            {}
        ]


def test_a_walk_over_a_cyclic_term_is_held_to_the_limits(live_server_factory) -> None:
    """Regression: ==/2 on two cyclic terms (X = f(X), Y = f(Y)) walked them forever
    inside one built-in call, which never returned to the machine's limit checks; the
    fast path took the goal for a short read and ran it on the event loop, and the whole
    server stopped answering. Now term walks check the limits as they go: the fast path
    gives the goal up within its budget, a worker stops it at the time limit (400), and
    the server answers meanwhile. (== now compares rational trees and ends, as in
    SWI-Prolog; flatten/2 of a cyclic list is a walk that SWI does not end either.)"""
    server = live_server_factory(Settings(query_time_limit=2.0))
    with artprof.Prolog(server.url) as prolog:
        outcome: list[Exception] = []

        def cyclic() -> None:
            with artprof.Prolog(server.url) as other:
                try:
                    other.once("L = [a|L], flatten(L, F)")
                except artprof.QueryTimeoutError as exc:
                    outcome.append(exc)

        thread = threading.Thread(target=cyclic)
        thread.start()
        time.sleep(0.3)
        answers = [prolog.once("X is 6 * 7") for _ in range(10)]
        healthy = prolog.health()["status"]
        thread.join(timeout=30)
        assert not thread.is_alive(), "the cyclic walk was never stopped"
        assert answers == [{"X": 42}] * 10 and healthy == "ok"
        assert len(outcome) == 1 and outcome[0].code == "time_limit_exceeded"
        assert prolog.once("_X = f(_X), _Y = f(_Y), _X == _Y") == {}


def test_a_lazy_solution_sequence_over_the_protocol(live_server) -> None:
    """limit/2 and call_nth/2 hand their goal's solutions out one at a time: over
    json_prolog's next_solution, one request per solution, each keeps the bindings made
    before the goal's last choice (X = 1 here; a regression of V^Goal, which lost them),
    and limit/2 stops an endless goal."""
    with artprof.Prolog(live_server.url) as prolog:
        goal = "limit(3, (X = 1, between(1, inf, N))), call_nth(member(Y, [a, b]), I)"
        with prolog.query(goal, chunk_size=1) as q:
            found = [(s["X"], s["N"], s["Y"], s["I"]) for s in q.solutions()]
        assert found == [(1, n, y, i) for n in (1, 2, 3) for y, i in (("a", 1), ("b", 2))]
        with prolog.query("Z^(X = 1, member(Y, [a, b]))", chunk_size=1) as q:
            assert [(s["X"], s["Y"]) for s in q.solutions()] == [(1, "a"), (1, "b")]
