"""prolog.subscribe(goal): live subscriptions from the Python client (sync and async)
against a real server, including a server restart under a subscription."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from live_server import LiveServer

import artprof
from artprof_server.config import Settings

A = "http://artprof.org/ontology#"
GOAL = "rdfs_individual_of(X, artprof:'Apple')"


@pytest.fixture
def fresh(start_server: Callable[..., LiveServer]) -> Iterator[artprof.Prolog]:
    """A client of a server of its own (an empty ABox)."""
    server = start_server()
    with artprof.Prolog(server.url, timeout=10.0) as prolog:
        yield prolog


def settings() -> Settings:
    return Settings(query_time_limit=2.0, api_token=None)


def apple(name: str) -> tuple[str, str, str]:
    return (f"artprof:{name}", "rdf:type", "artprof:Apple")


def test_subscribe_reports_added_and_removed_solutions(fresh: artprof.Prolog) -> None:
    fresh.assert_triples([apple("a1")])
    with fresh.subscribe(GOAL) as apples:
        assert apples.solutions == [{"X": f"{A}a1"}] and apples.holds
        fresh.assert_triples([apple("a2")])
        event = apples.next_event(timeout=5)
        assert event == {"subscription": apples.id, "added": [{"X": f"{A}a2"}], "removed": []}
        fresh.retract_triples([apple("a1")])
        assert apples.next_event(timeout=5)["removed"] == [{"X": f"{A}a1"}]
        assert apples.solutions == [{"X": f"{A}a2"}]
        assert apples.next_event(timeout=0.2) is None  # nothing more happened
    assert apples.next_event(timeout=0.1) is None  # closed


def test_a_once_subscription_ends_the_iteration(fresh: artprof.Prolog) -> None:
    with fresh.subscribe(GOAL, on="true", once=True) as seen:
        assert not seen.holds
        fresh.assert_triples([apple("a1")])
        events = list(seen)  # ends by itself after the one event
    assert events == [{"subscription": seen.id, "holds": True, "ended": True}]
    assert seen.ended and seen.holds


def test_a_bad_goal_is_raised_by_subscribe(fresh: artprof.Prolog) -> None:
    with pytest.raises(artprof.PrologSyntaxError) as syntax:
        fresh.subscribe("rdf(X,")
    assert syntax.value.line == 1
    with pytest.raises(artprof.UnknownPredicateError):
        fresh.subscribe("no_such_predicate(X)")


def test_the_token_is_sent_and_required(start_server: Callable[..., LiveServer]) -> None:
    server = start_server(api_token="s3cret")
    with pytest.raises(artprof.UnauthorizedError):
        artprof.Prolog(server.url).subscribe(GOAL)
    with artprof.Prolog(server.url, token="s3cret") as prolog, prolog.subscribe(GOAL) as s:
        assert s.solutions == []


def test_a_subscription_survives_a_server_restart() -> None:
    """What is guaranteed across a restart: the client reconnects (with backoff) and
    subscribes again; its first event from the new server is a ``lost`` event with the
    new server's state, and its solutions then follow that server's writes. The
    subscription id changes; changes while the server was down are not replayed."""
    first = LiveServer(settings()).start()
    port = first.port
    with artprof.Prolog(first.url, timeout=5.0) as prolog:
        prolog.assert_triples([apple("a1")])
        apples = prolog.subscribe(GOAL, reconnect_timeout=30.0)
        old_id = apples.id
        first.stop()
        second = LiveServer(settings(), port=port).start()
        try:
            prolog.assert_triples([apple("b1")])  # the new server knows only b1
            event = apples.next_event(timeout=20)
            assert event is not None and event["lost"] is True, event
            assert apples.reconnects == 1 and apples.id != old_id
            deadline = time.monotonic() + 10
            while apples.solutions != [{"X": f"{A}b1"}] and time.monotonic() < deadline:
                apples.next_event(timeout=0.5)
            assert apples.solutions == [{"X": f"{A}b1"}]
            prolog.assert_triples([apple("b2")])
            assert apples.next_event(timeout=5)["added"] == [{"X": f"{A}b2"}]
            apples.close()
        finally:
            second.stop()


def test_without_reconnect_a_dropped_socket_is_a_transport_error() -> None:
    server = LiveServer(settings()).start()
    with artprof.Prolog(server.url, timeout=5.0) as prolog:
        apples = prolog.subscribe(GOAL, reconnect=False)
        server.stop()
        with pytest.raises(artprof.TransportError):
            apples.next_event(timeout=10)


def test_async_subscribe(start_server: Callable[..., LiveServer]) -> None:
    server = start_server()

    async def scenario() -> list[dict[str, Any]]:
        async with artprof.AsyncProlog(server.url, timeout=10.0) as prolog:
            async with await prolog.subscribe(GOAL) as apples:
                assert apples.solutions == []
                await prolog.assert_triples([apple("a1")])
                got = [await apples.next_event(timeout=5)]
                await prolog.retract_triples([apple("a1")])
                got.append(await apples.next_event(timeout=5))
                assert await apples.next_event(timeout=0.2) is None
            async with await prolog.subscribe(GOAL, on="toggle", once=True) as toggle:
                await prolog.assert_triples([apple("a3")])
                got += [event async for event in toggle]
            with pytest.raises(artprof.PrologSyntaxError):
                await prolog.subscribe("rdf(X,")
            return got

    got = asyncio.run(scenario())
    assert [sorted(e) for e in got] == [
        ["added", "removed", "subscription"],
        ["added", "removed", "subscription"],
        ["ended", "holds", "subscription"],
    ]
    assert got[0]["added"] == [{"X": f"{A}a1"}] and got[1]["removed"] == [{"X": f"{A}a1"}]
    assert got[2]["holds"] is True
