"""The hot requests answered without FastAPI's per-request machinery.

A robot asks the same small questions many times a second: ``POST /query``,
``POST /queries/{id}/next`` and ``GET /health``. For those, FastAPI's routing,
dependency resolution, body validation through ``RequestValidationError`` and
``JSONResponse`` rendering cost more than the query itself (bench/README.md). This ASGI
layer sits in front of the whole FastAPI application (its middleware included) and
answers exactly those requests itself when they are ordinary — the right content type, a
small body with a ``Content-Length`` that the route's own pydantic model accepts, no
query string it does not know — and hands every other request to the application
untouched (a body it has read is replayed), so the OpenAPI contract and the error model
stay the routes' own:

* the body is validated by the same strict model the route declares; a body that model
  refuses, a key given twice, a body over :data:`HOT_BODY_LIMIT` or without a length go
  to the application, whose request limits and route answer as usual (413, 400, 422);
* on a log store the answer waits for ``ARTProF-Read-After`` and reports the log
  position as the application's own middleware does (the same
  :class:`~artprof_server.api.consistency.ReadYourWrites`);
* a core error becomes the body :func:`~artprof_server.api.errors.error_payload` makes,
  the same function the app's exception handler uses;
* the reply is encoded once, by orjson (``json`` where orjson cannot: integers beyond
  64 bits, which Prolog has).
"""

from __future__ import annotations

import asyncio
import json
import re
from collections.abc import Awaitable, Callable, MutableMapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import orjson
from pydantic import ValidationError

from artprof_server.access import Principal, TokenTable
from artprof_server.api.consistency import ReadYourWrites
from artprof_server.api.errors import error_payload, unexpected_payload
from artprof_server.api.routes.health import health_payload
from artprof_server.api.routes.queries import next_reply, run_reply
from artprof_server.api.schemas.queries import RunQuery
from artprof_server.errors import ArtprofError, Unauthenticated
from artprof_server.kb.log import LogStore
from artprof_server.services import Services

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

_JSON_HEADERS = [(b"content-type", b"application/json")]
# A hot request's body is a goal, a few hundred bytes: larger ones take the application's
# path, whose limits read and check any size.
HOT_BODY_LIMIT = 64 * 1024
_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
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
    """ASGI layer: answers the hot requests, passes everything else to ``app``.

    ``caller_of(scope)`` is the request's caller, or None when its bearer token is
    missing or unknown: then the request goes to the app and its own guard answers it
    (401). Every role may use these routes (they need ``read``); the caller decides
    what its goal may do and which open queries are its own. ``max_body_bytes`` is the
    application's body limit (a hot body is at most the smaller of it and
    :data:`HOT_BODY_LIMIT`); ``log_store`` is set on a log store, for read-your-writes.
    """

    def __init__(
        self,
        app: ASGIApp,
        services: Services,
        caller_of: Callable[[Scope], Principal | None],
        *,
        max_body_bytes: int,
        log_store: LogStore | None = None,
        read_after_timeout: float = 5.0,
        bounded_query_budget: float = 0.0,
        workers: int = 16,
    ) -> None:
        self.app = app
        self.services = services
        self.caller_of = caller_of
        self.body_limit = min(HOT_BODY_LIMIT, max_body_bytes)
        self.bounded_query_budget = bounded_query_budget
        # Queries solve in threads (a long one must not hold the event loop; the
        # engine's time limit ends it). A plain executor, and the result handed back to
        # the loop with one call_soon_threadsafe: anyio's to_thread (the routes') and
        # run_in_executor (future chaining) each cost more per call than a small query
        # takes to solve.
        self.executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="query")
        self._answer: ASGIApp = self._answer_hot
        if log_store is not None:
            self._answer = ReadYourWrites(self._answer_hot, log_store, read_after_timeout)

    async def _solve(self, fn: Callable[..., Any], *args: Any) -> Any:
        loop = asyncio.get_running_loop()
        settled: asyncio.Future[Any] = loop.create_future()

        def work() -> None:
            try:
                result = fn(*args)
            except BaseException as exc:  # handed to the awaiting request, as it is
                loop.call_soon_threadsafe(_fail, settled, exc)
            else:
                loop.call_soon_threadsafe(_succeed, settled, result)

        self.executor.submit(work)
        return await settled

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and not scope.get("query_string") and self._is_hot(scope):
            await self._answer(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _is_hot(self, scope: Scope) -> bool:
        method: str = scope["method"]
        path: str = scope["path"]
        if method == "GET":
            return path == "/health"
        if method != "POST" or (path != "/query" and not _is_next(path)):
            return False
        length = _content_length(scope)
        return length is not None and length <= self.body_limit

    async def _answer_hot(self, scope: Scope, receive: Receive, send: Send) -> None:
        path = scope["path"]
        if path == "/health":
            await _reply(send, 200, health_payload(self.services).model_dump())
            return
        caller = self.caller_of(scope)
        body = await _read_body(receive)
        if caller is None:  # the app's guard answers it (401, its own body)
            await self.app(scope, _replay(body, receive), send)
        elif path == "/query":
            await self._run_query(caller, body, scope, receive, send)
        else:
            query_id = path[len(_QUERIES_PREFIX) : -len(_NEXT_SUFFIX)]
            await self._next_solution(caller, query_id, body, scope, receive, send)

    async def _run_query(
        self, caller: Principal, body: bytes, scope: Scope, receive: Receive, send: Send
    ) -> None:
        request = _run_query_request(scope, body)
        if request is None:  # the app's limits and route answer it
            await self.app(scope, _replay(body, receive), send)
            return
        queries = self.services.queries
        try:
            # A bounded goal answers here, without the hand-off to a thread, when it
            # finishes within the budget; otherwise (None) a worker runs it from the start.
            answer = (
                queries.run_bounded(request.query, request.limit, caller, budget)
                if (budget := self.bounded_query_budget) > 0
                else None
            )
            if answer is None:
                answer = await self._solve(queries.run, request.query, request.limit, caller)
        except ArtprofError as exc:
            await _reply(send, *error_payload(exc))
            return
        except Exception as exc:  # a bug: answered as the app's handler answers it
            await _reply(send, *unexpected_payload(exc))
            return
        await _reply(send, 200, run_reply(answer))

    async def _next_solution(
        self,
        caller: Principal,
        query_id: str,
        body: bytes,
        scope: Scope,
        receive: Receive,
        send: Send,
    ) -> None:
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


def _succeed(settled: asyncio.Future[Any], result: Any) -> None:
    if not settled.done():  # the request may have been cancelled (client gone)
        settled.set_result(result)


def _fail(settled: asyncio.Future[Any], exc: BaseException) -> None:
    if not settled.done():
        settled.set_exception(exc)


def _is_next(path: str) -> bool:
    if not (path.startswith(_QUERIES_PREFIX) and path.endswith(_NEXT_SUFFIX)):
        return False
    query_id = path[len(_QUERIES_PREFIX) : -len(_NEXT_SUFFIX)]
    return bool(query_id) and "/" not in query_id


def _content_length(scope: Scope) -> int | None:
    for name, value in scope["headers"]:
        if name == b"content-length":
            return int(value) if value.isdigit() else None
    return None


def _run_query_request(scope: Scope, body: bytes) -> RunQuery | None:
    """The body as the route's model, or None when the application must answer it: not
    JSON, refused by the model, or a key given twice (which the model would not see:
    the last one wins in JSON parsers)."""
    if not _is_json(scope):
        return None
    try:
        request = RunQuery.model_validate_json(body)
    except ValidationError:
        return None
    # The model took an object of scalars (str, int, null): each key is followed by the
    # only colon outside strings, so more colons than keys means a repeated key.
    if _JSON_STRING.sub(b"", body).count(b":") != len(request.model_fields_set):
        return None
    return request


def _is_json(scope: Scope) -> bool:
    for name, value in scope["headers"]:
        if name == b"content-type":
            media: bytes = value.split(b";", 1)[0].strip().lower()
            return media == b"application/json"
    return False


async def _read_body(receive: Receive) -> bytes:
    chunks: list[bytes] = []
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
