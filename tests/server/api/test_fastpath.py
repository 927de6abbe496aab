"""The fast path for the hot requests answers exactly as the routes do.

Every case runs twice over the same services: through the app with
:class:`~artprof_server.api.fastpath.HotPaths` in front and through the app without it,
and the two replies must be equal (status, JSON body, content type).
"""

from __future__ import annotations

from collections.abc import AsyncIterator

import httpx
import pytest
from pydantic import SecretStr

from artprof_server.api.app import create_app
from artprof_server.config import Settings
from artprof_server.services import build_services

QUERY_CASES = [
    {"json": {"query": "X is 1+1"}},
    {"json": {"query": "member(X, [a, b, c])", "limit": 2}},
    {"json": {"query": "X is 2**100"}},  # beyond 64 bits: orjson cannot, json can
    {"json": {"query": "X = 'ünïcödé', Y = \"str\", Z = f(1, [2.5])"}},
    {"json": {"query": "rdfs_subclass_of(artprof:'Apple', X), X == artprof:'Fruit'"}},
    {"json": {"query": "fail"}},
    {"json": {"query": "X = foo("}},  # syntax error: line and column
    {"json": {"query": "no_such_predicate(X)"}},
    {"json": {"query": "X is foo + 1"}},  # type error while solving
    {"json": {"query": 42}},  # wrong type: the route's 422
    {"json": {"query": "true", "limit": "3"}},
    {"json": {"query": "true", "extra": 1}},
    {"json": {"query": ""}},
    {"json": {}},
    {"content": b"{not json", "headers": {"content-type": "application/json"}},
    {"content": b'{"query": "true"}', "headers": {"content-type": "text/plain"}},
    {"content": b""},
    # a key given twice: the request limits' 400, not the last key's answer
    {
        "content": b'{"query": "true", "query": "fail"}',
        "headers": {"content-type": "application/json"},
    },
    {
        "content": b'{"query": "true", "limit": 1, "limit": 2}',
        "headers": {"content-type": "application/json"},
    },
    # colons and escaped quotes inside the goal are no keys
    {"json": {"query": "X = 'a:b', Y = \"c\\\":d\", Z = 'e\\'':'"}},
    {
        "content": b'{"query" : "X = \\"q\\"" , "limit":1}',
        "headers": {"content-type": "application/json"},
    },
    # bounded, answered on the event loop with its warning (an IRI nobody mentions)
    {"json": {"query": "rdfs_individual_of(X, artprof:'Aple')"}},
    # bounded, but past the event loop's budget: run again in a worker, the same answer
    {"json": {"query": "between(1, 30000, X), X >= 30000"}},
    {"json": {"query": "between(1, 30000, X), X >= 30000", "limit": 1}},
    # a goal beyond the hot body limit: the application's path, the same answer
    {"json": {"query": "X = '" + "a" * 70_000 + "'"}},
]


@pytest.fixture
async def clients(settings: Settings) -> AsyncIterator[tuple[httpx.AsyncClient, httpx.AsyncClient]]:
    services = build_services(settings)
    fast = create_app(settings, services)
    plain = create_app(settings.model_copy(update={"hot_paths": False}), services)
    async with (
        httpx.AsyncClient(transport=httpx.ASGITransport(app=fast), base_url="http://t") as a,
        httpx.AsyncClient(transport=httpx.ASGITransport(app=plain), base_url="http://t") as b,
    ):
        yield a, b
    services.close()


def reply(response: httpx.Response) -> tuple[int, object, str]:
    return response.status_code, response.json(), response.headers["content-type"]


@pytest.mark.parametrize("case", QUERY_CASES, ids=[str(c)[:60] for c in QUERY_CASES])
async def test_run_query_answers_as_the_route(clients, case) -> None:
    fast, plain = clients
    assert reply(await fast.post("/query", **case)) == reply(await plain.post("/query", **case))


async def test_a_body_without_a_length_takes_the_application_path(clients) -> None:
    async def chunks() -> AsyncIterator[bytes]:
        yield b'{"query": '
        yield b'"X is 6*7"}'

    headers = {"content-type": "application/json"}  # chunked: no content-length
    answers = [reply(await c.post("/query", content=chunks(), headers=headers)) for c in clients]
    assert (
        answers[0]
        == answers[1]
        == (200, {"solutions": [{"X": 42}], "more": False}, "application/json")
    )


async def test_on_a_log_store_the_hot_paths_report_the_position(tmp_path) -> None:
    settings = Settings(store="sqlite", store_path=tmp_path / "kb.sqlite3", query_time_limit=1.0)
    services = build_services(settings)
    apps = [
        create_app(settings, services),
        create_app(settings.model_copy(update={"hot_paths": False}), services),
    ]
    try:
        for app in apps:
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://t") as c:
                for answer in (
                    await c.get("/health"),
                    await c.post("/query", json={"query": "true"}),
                ):
                    assert answer.status_code == 200
                    assert int(answer.headers["ARTProF-Log-Position"]) == services.kb.store.position
                wait = {"ARTProF-Read-After": "soon"}
                refused = await c.post("/query", json={"query": "true"}, headers=wait)
                assert refused.status_code == 400 and refused.json()["details"] == {
                    "header": "ARTProF-Read-After"
                }
    finally:
        services.close()


async def test_big_integers_survive_the_encoder(clients) -> None:
    fast, _ = clients
    body = (await fast.post("/query", json={"query": "X is 2**100"})).json()
    assert body["solutions"] == [{"X": 2**100}]


async def test_next_solution_answers_as_the_route(clients) -> None:
    fast, plain = clients
    goal = {"query": "member(X, [1, 2, 3])", "mode": "incremental"}
    opened = [(await c.post("/queries", json=goal)).json()["id"] for c in (fast, plain)]
    for _ in range(4):  # three solutions, then NO_SOLUTION
        answers = [
            reply(await c.post(f"/queries/{q}/next"))
            for c, q in zip((fast, plain), opened, strict=True)
        ]
        assert answers[0] == answers[1]
    for path in ["/queries/nope/next", f"/queries/{opened[0]}/next?n=2", "/queries//next"]:
        fast_reply, plain_reply = await fast.post(path), await plain.post(path)
        assert fast_reply.status_code == plain_reply.status_code
        assert (
            fast_reply.json()["error" if fast_reply.status_code >= 400 else "status"]
            == (plain_reply.json()["error" if plain_reply.status_code >= 400 else "status"])
        )


async def test_an_error_while_stepping_is_answered_as_the_route(clients) -> None:
    fast, plain = clients
    goal = {"query": "member(X, [1, a]), Y is X + 1", "mode": "incremental"}
    ids = [(await c.post("/queries", json=goal)).json()["id"] for c in (fast, plain)]
    first = [
        reply(await c.post(f"/queries/{q}/next")) for c, q in zip((fast, plain), ids, strict=True)
    ]
    assert first[0] == first[1]
    second = [
        reply(await c.post(f"/queries/{q}/next")) for c, q in zip((fast, plain), ids, strict=True)
    ]
    assert second[0] == second[1] and second[0][0] == 400


async def test_health_answers_as_the_route(clients) -> None:
    fast, plain = clients
    assert reply(await fast.get("/health")) == reply(await plain.get("/health"))


async def test_with_a_token_the_guard_still_decides() -> None:
    settings = Settings(query_time_limit=1.0, api_token=SecretStr("s3cret"))
    app = create_app(settings)
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://t") as c:
        body = {"query": "X is 1+1"}
        assert (await c.post("/query", json=body)).status_code == 401
        wrong = {"authorization": "Bearer s3cre"}
        assert (await c.post("/query", json=body, headers=wrong)).status_code == 401
        for scheme in ("Bearer", "bearer"):
            right = {"authorization": f"{scheme} s3cret"}
            answer = await c.post("/query", json=body, headers=right)
            assert answer.status_code == 200 and answer.json()["solutions"] == [{"X": 2}]
        assert (await c.get("/health")).status_code == 200
    app.state.services.close()


def test_slow_bounded_queries_leave_health_answering(live_server_factory) -> None:
    """Bounded goals that outrun the event loop's budget (~0.3 s of steps each on a
    quiet machine) move to a worker: /health, probed beside them, keeps answering."""
    from adversary import health_probed

    server = live_server_factory(Settings(query_time_limit=30.0))
    goal = {"query": "between(1, 100000, X), X >= 100000"}
    with health_probed(server.url):
        replies = [httpx.post(server.url + "/query", json=goal, timeout=60) for _ in range(3)]
    assert [r.json() for r in replies] == [{"solutions": [{"X": 100000}], "more": False}] * 3
