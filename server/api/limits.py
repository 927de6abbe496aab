"""Request limits enforced before any route (or the fast path) sees a request.

:class:`RequestLimits` is the outermost ASGI middleware. It reads a request body up to
``max_body_bytes`` (a ``Content-Length`` above it is refused before a byte is read; a
chunked body is counted as it arrives) and answers ``413 payload_too_large`` beyond it.
A JSON body is then checked once for what Python's and pydantic's parsers let through
silently: a key given twice in one object (the last one would win), a ``400
invalid_json`` naming the key. The body it read is handed on unchanged. (``NaN`` and
``Infinity``, which JSON does not have either, are refused where they would land, so
that the error names the field: every model's float fields and every literal written
to the knowledge base, ``artprof_server.kb.nodes``.)
"""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from artprof_server.api.errors import error_payload
from artprof_server.errors import ArtprofError, InvalidJson, PayloadTooLarge

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    seen: dict[str, Any] = {}
    for key, value in pairs:
        if key in seen:
            raise InvalidJson(
                f"the key {key[:80]!r} appears twice in one JSON object", key=key[:80]
            )
        seen[key] = value
    return seen


def check_json(body: bytes) -> None:
    """Raise InvalidJson for a duplicate key; other syntax errors are left to the route
    (its own 422 names where the JSON broke)."""
    if b'"' not in body:
        return  # no keys at all
    try:
        json.loads(body, object_pairs_hook=_unique_keys)
    except (ValueError, RecursionError):
        return  # not JSON at all: the route answers it


def _is_json(scope: Scope) -> bool:
    for name, value in scope["headers"]:
        if name == b"content-type":
            media: bytes = value.split(b";", 1)[0].strip().lower()
            return media == b"application/json" or media.endswith(b"+json")
    return False


def _content_length(scope: Scope) -> int | None:
    for name, value in scope["headers"]:
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None


class RequestLimits:
    """ASGI middleware: the body size limit and the JSON checks (module docstring)."""

    def __init__(self, app: ASGIApp, max_body_bytes: int) -> None:
        self.app = app
        self.max_body_bytes = max_body_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        try:
            declared = _content_length(scope)
            if declared is not None and declared > self.max_body_bytes:
                raise self._too_large()
            body, rest = await self._read(receive)
            if body and _is_json(scope):
                check_json(body)
        except ArtprofError as refused:
            await _refuse(send, refused)
            return
        await self.app(scope, _replay(body, rest), send)

    def _too_large(self) -> PayloadTooLarge:
        return PayloadTooLarge(
            f"the request body is larger than {self.max_body_bytes} bytes (ARTPROF_MAX_BODY_BYTES)",
            limit=self.max_body_bytes,
        )

    async def _read(self, receive: Receive) -> tuple[bytes, Receive]:
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return b"".join(chunks), receive
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body_bytes:
                raise self._too_large()
            chunks.append(chunk)
            if not message.get("more_body", False):
                return b"".join(chunks), receive


def _replay(body: bytes, receive: Receive) -> Receive:
    """The app's ``receive``: the body read here, then the connection's own messages."""
    sent = False

    async def replaying() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replaying


async def _refuse(send: Send, refused: ArtprofError) -> None:
    status, body = error_payload(refused)
    payload = json.dumps(body).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(payload)).encode()),
        # the rest of an unread body is not wanted: do not keep the connection for it
        (b"connection", b"close"),
    ]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": payload})
