"""AsyncProlog, the asyncio twin, against the live server (plain asyncio.run, no plugin)."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import TypeVar

import pytest
from client_support import NUMBERS

import artprof

T = TypeVar("T")
ALL_NUMBERS = [{"X": i} for i in range(1, NUMBERS + 1)]


def run(server_url: str, body: Callable[[artprof.AsyncProlog], Awaitable[T]], **kw: int) -> T:
    async def main() -> T:
        async with artprof.AsyncProlog(server_url, timeout=20.0, **kw) as prolog:
            return await body(prolog)

    return asyncio.run(main())


def test_health_once_all(server_url: str) -> None:
    async def body(prolog: artprof.AsyncProlog) -> None:
        assert (await prolog.health())["status"] == "ok"
        assert await prolog.once("clienttest_num(X)") == {"X": 1}
        assert await prolog.once("clienttest_num(0)") == {}
        assert await prolog.all_solutions("clienttest_num(X)") == ALL_NUMBERS
        assert await prolog.all_solutions("clienttest_num(X)", limit=3) == ALL_NUMBERS[:3]

    run(server_url, body)


def test_incremental_in_chunks(server_url: str) -> None:
    async def body(prolog: artprof.AsyncProlog) -> None:
        async with prolog.query("clienttest_num(X)") as q:
            assert [s async for s in q.solutions()] == ALL_NUMBERS
            assert q.finished
        q = await prolog.query("clienttest_num(X)", incremental=False, chunk_size=11)
        assert [s async for s in q.solutions()] == ALL_NUMBERS

    run(server_url, body, chunk_size=9)


def test_finish_and_context_manager(server_url: str) -> None:
    async def body(prolog: artprof.AsyncProlog) -> None:
        q = await prolog.query("clienttest_num(X)")
        await q.finish()
        await q.finish()  # idempotent
        with pytest.raises(artprof.QueryFinishedError):
            q.solutions()
        with pytest.raises(artprof.WrongQueryIdError):
            await prolog.request("POST", f"/queries/{q.id}/next")

        async with prolog.query("clienttest_num(X)") as q2:
            async for solution in q2.solutions():
                assert solution == {"X": 1}
                break
        assert q2.finished
        with pytest.raises(artprof.WrongQueryIdError):
            await prolog.request("POST", f"/queries/{q2.id}/next")

    run(server_url, body)


def test_errors(server_url: str) -> None:
    async def body(prolog: artprof.AsyncProlog) -> None:
        with pytest.raises(artprof.PrologSyntaxError) as syntax:
            await prolog.once("clienttest_num(X")
        assert syntax.value.line == 1 and syntax.value.column is not None
        with pytest.raises(artprof.UnknownPredicateError) as unknown:
            await prolog.all_solutions("clienttest_no_such_predicate(_)")
        assert unknown.value.predicate == "clienttest_no_such_predicate/1"
        with pytest.raises(artprof.WrongQueryIdError):
            await prolog.request("DELETE", "/queries/no-such-query-id")
        with pytest.raises(artprof.QueryTimeoutError):
            await prolog.once("loop")
        q = await prolog.query("loop")
        with pytest.raises(artprof.QueryTimeoutError):
            async for _ in q.solutions():
                pass
        assert q.finished

    run(server_url, body)


def test_concurrent_queries(server_url: str) -> None:
    async def body(prolog: artprof.AsyncProlog) -> None:
        results = await asyncio.gather(
            *(prolog.once(f"clienttest_num({i})") for i in (1, 2, 1000)),
        )
        assert results == [{}, {}, {}]  # ground goals: true, true, false
        firsts = await asyncio.gather(
            *(prolog.all_solutions("clienttest_num(X)", limit=2) for _ in range(4))
        )
        assert firsts == [ALL_NUMBERS[:2]] * 4

    run(server_url, body)


def test_connection_failed() -> None:
    async def main() -> None:
        async with artprof.AsyncProlog("http://127.0.0.1:1", timeout=2.0) as prolog:
            with pytest.raises(artprof.ConnectionFailed):
                await prolog.health()

    asyncio.run(main())
