"""The hot requests answered without FastAPI's per-request machinery.

A robot asks the same small questions many times a second: ``POST /query``,
``POST /queries/{id}/next`` and ``GET /health``. For those, FastAPI's routing,
dependency resolution, body validation through ``RequestValidationError`` and
``JSONResponse`` rendering cost more than the query itself (bench/README.md). This ASGI
middleware answers exactly those requests itself when they are ordinary — the right
content type, a body the route's own pydantic model accepts, no query string it does not
know — and hands every other request to the FastAPI app untouched (a body it has read
is replayed), so the OpenAPI contract and the error model stay the routes' own:

* the body is validated by the same strict model the route declares; a body that model
  refuses goes to the app, which answers its usual 422;
* a core error becomes the body :func:`~artprof_server.api.errors.error_payload` makes,
  the same function the app's exception handler uses;
* the reply is encoded once, by orjson (``json`` where orjson cannot: integers beyond
  64 bits, which Prolog has).
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Awaitable, Callable, MutableMapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import orjson
from pydantic import ValidationError

from artprof_server.access import Principal, TokenTable
from artprof_server.api.errors import error_payload, unexpected_payload
from artprof_server.api.routes.health import health_payload
from artprof_server.api.routes.queries import next_reply, run_reply
from artprof_server.api.schemas.queries import RunQuery
from artprof_server.errors import ArtprofError, Unauthenticated
from artprof_server.services import Services

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

_JSON_HEADERS = [(b"content-type", b"application/json")]
_NEXT_SUFFIX = "/next"
_QUERIES_PREFIX = "/queries/"


def encode(content: object) -> bytes:
    """JSON as the app's responses write it (compact, UTF-8)."""
    try:
        return orjson.dumps(content)
    except TypeError:  # orjson refuses integers beyond 64 bits; Prolog has them
        return json.dumps(
            content, ensure_ascii=False, allow_nan=False, separators=(",", ":")
        ).encode()


class HotPaths:
    """ASGI middleware: answers the hot requests, passes everything else to ``app``.

    ``caller_of(scope)`` is the request's caller, or None when its bearer token is
    missing or unknown: then the request goes to the app and its own guard answers it
    (401). Every role may use these routes (they need ``read``); the caller decides
    what its goal may do and which open queries are its own.
    """

    def __init__(
        self,
        app: ASGIApp,
        services: Services,
        caller_of: Callable[[Scope], Principal | None],
        workers: int = 16,
    ) -> None:
        self.app = app
        self.services = services
        self.caller_of = caller_of
        # Queries solve in threads (a long one must not hold the event loop; the
        # engine's time limit ends it). A plain executor: anyio's to_thread, which
        # the routes use, spends more per call on its limiter and cancel scopes than
        # a small query takes to solve.
        self.executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="query")

    async def _solve(self, fn: Callable[..., Any], *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self.executor, fn, *args)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and not scope.get("query_string"):
            method, path = scope["method"], scope["path"]
            if method == "GET" and path == "/health":
                await self._health(send)
                return
            caller = self.caller_of(scope) if method == "POST" else None
            if caller is not None:
                if path == "/query":
                    await self._run_query(caller, scope, receive, send)
                    return
                if path.startswith(_QUERIES_PREFIX) and path.endswith(_NEXT_SUFFIX):
                    query_id = path[len(_QUERIES_PREFIX) : -len(_NEXT_SUFFIX)]
                    if query_id and "/" not in query_id:
                        await self._next_solution(caller, query_id, scope, receive, send)
                        return
        await self.app(scope, receive, send)

    async def _health(self, send: Send) -> None:
        await _reply(send, 200, health_payload(self.services).model_dump())

    async def _run_query(
        self, caller: Principal, scope: Scope, receive: Receive, send: Send
    ) -> None:
        body = await _read_body(receive)
        if not _is_json(scope):
            await self.app(scope, _replay(body, receive), send)
            return
        try:
            request = RunQuery.model_validate_json(body)
        except ValidationError:
            await self.app(scope, _replay(body, receive), send)  # the route's own 422
            return
        try:
            answer = await self._solve(
                self.services.queries.run, request.query, request.limit, caller
            )
        except ArtprofError as exc:
            await _reply(send, *error_payload(exc))
            return
        except Exception as exc:  # a bug: answered as the app's handler answers it
            await _reply(send, *unexpected_payload(exc))
            return
        await _reply(send, 200, run_reply(answer))

    async def _next_solution(
        self, caller: Principal, query_id: str, scope: Scope, receive: Receive, send: Send
    ) -> None:
        body = await _read_body(receive)
        if body:  # the route takes no body; let it say so
            await self.app(scope, _replay(body, receive), send)
            return
        try:
            found, warnings = await self._solve(self.services.queries.step, query_id, 1, caller)
        except ArtprofError as exc:
            await _reply(send, *error_payload(exc))
            return
        except Exception as exc:
            await _reply(send, *unexpected_payload(exc))
            return
        await _reply(send, 200, next_reply(found, warnings, many=False))


def _is_json(scope: Scope) -> bool:
    for name, value in scope["headers"]:
        if name == b"content-type":
            return value.split(b";", 1)[0].strip().lower() == b"application/json"
    return False


async def _read_body(receive: Receive) -> bytes:
    chunks = []
    while True:
        message = await receive()
        if message["type"] != "http.request":  # the client went away
            return b"".join(chunks)
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            return b"".join(chunks)


def _replay(body: bytes, receive: Receive) -> Receive:
    """A ``receive`` that gives the app the body this middleware already read, then
    the connection's own messages (its disconnect)."""
    sent = False

    async def replaying() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replaying


async def _reply(send: Send, status: int, content: object) -> None:
    payload = encode(content)
    headers = [*_JSON_HEADERS, (b"content-length", str(len(payload)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": payload})


def bearer_caller(tokens: TokenTable) -> Callable[[Scope], Principal | None]:
    """The caller whose bearer token a request carries, or None (missing or unknown:
    the app's guard answers it, 401 with the app's body)."""

    def caller_of(scope: Scope) -> Principal | None:
        for name, value in scope["headers"]:
            if name == b"authorization":
                if value[:7].lower() != b"bearer ":
                    return None
                try:
                    return tokens.authenticate(value[7:].decode("latin-1").strip() or None)
                except Unauthenticated:
                    return None
        return None

    return caller_of
