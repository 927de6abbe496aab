"""Live subscriptions over HTTP: the ``/events`` WebSocket and Server-Sent Events.

Thin: the subscriptions, their re-evaluation and their bounded queues live in
:mod:`artprof_server.events`. The hub's dispatcher thread calls a subscription's wake
function; here that notes the subscription and sets an asyncio event on the
connection's loop, and the connection drains the queues of the subscriptions that woke
and sends what it finds.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import secrets
from collections.abc import AsyncIterator, Callable
from typing import Annotated, Any

from fastapi import APIRouter, Depends, WebSocket, WebSocketDisconnect, status
from fastapi.sse import EventSourceResponse, ServerSentEvent
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role
from artprof_server.api.deps import CallerDep, ServicesDep, role
from artprof_server.api.routes.perception import WS_UNAUTHORIZED, websocket_refusal
from artprof_server.api.schemas.common import (
    add_component_schemas,
    body_example,
    error_responses,
    model_example,
)
from artprof_server.api.schemas.events import (
    ClientMessage,
    ServerMessage,
    Subscribed,
    SubscribeMessage,
    SubscribeSpec,
    SubscriptionEvent,
    Unsubscribed,
)
from artprof_server.errors import ArtprofError, Conflict, NotFound
from artprof_server.events import Event, EventHub, Subscription
from artprof_server.services import Services

router = APIRouter(tags=["events"])
"""The HTTP routes (Server-Sent Events); the app adds the token check to them."""


def _json_errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """Error responses of the event stream: JSON bodies, not events (FastAPI would file
    a model under the route's own media type)."""
    return {
        code: {
            "description": entry["description"],
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorBody"}}},
        }
        for code, entry in error_responses(*statuses).items()
    }


socket_router = APIRouter(tags=["events"])
"""The WebSocket route; it checks the bearer token itself, like ``/detections/stream``."""

# Why a subscription ended without a final event of its own (no more will come).
_SILENT_ENDS = frozenset({"unsubscribed", "closed", "expired"})


def _hub(services: Services) -> EventHub:
    return services.events


def _subscribed(sub: Subscription) -> dict[str, Any]:
    return {
        "subscribed": sub.id,
        "query": sub.query,
        "on": sub.on,
        "once": sub.once,
        "holds": bool(sub.initial),
        "solutions": sub.initial,
    }


def _waker(on_loop: Callable[[], None]) -> Callable[[], None]:
    """A wake function for the hub's thread: it runs ``on_loop`` on this event loop."""
    loop = asyncio.get_running_loop()

    def wake() -> None:
        # RuntimeError: the loop closed, nobody is listening any more
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(on_loop)

    return wake


def _finished(sub: Subscription, drained: list[Event]) -> bool:
    """Whether a subscription will send nothing more after ``drained``."""
    if sub.ended is None:
        return False
    return sub.ended in _SILENT_ENDS or any(event.get("ended") for event in drained)


def _error(exc: ArtprofError) -> dict[str, Any]:
    return {"error": exc.code, "message": exc.message, "details": exc.details}


@socket_router.websocket("/events")
async def events_socket(websocket: WebSocket) -> None:
    """Live subscriptions on one socket (every message is one JSON text frame).

    Send ``{"subscribe": {"query", "on"?, "once"?}}`` → ``{"subscribed": id, "holds",
    "solutions", ...}``; then events ``{"subscription": id, "added", "removed"}`` (on
    change) or ``{"subscription": id, "holds"}`` (on true / false / toggle), ``"ended":
    true`` on the last one of a once subscription, ``{"subscription", "lost": true,
    "solutions"}`` after an overflow. ``{"unsubscribe": id}`` → ``{"unsubscribed": id}``.
    A bad message gets ``{"error", "message", "details"}`` and the socket stays open;
    closing it ends all its subscriptions. Message models: ``ClientMessage``,
    ``ServerMessage`` in the OpenAPI components.
    """
    refusal = websocket_refusal(websocket, Role.READ, "subscribing to live events")
    if refusal is not None:
        await websocket.close(code=WS_UNAUTHORIZED, reason=refusal)
        return
    await websocket.accept()
    hub = _hub(websocket.app.state.services)
    owner = f"ws-{secrets.token_hex(8)}"
    news = asyncio.Event()
    live: dict[str, Subscription] = {}  # announced to the client: their events may flow
    ready: dict[str, None] = {}  # those of them that woke since the pump last looked
    sending = asyncio.Lock()

    def waker_of(sid: str) -> Callable[[], None]:
        """The wake of one of this socket's subscriptions: its events are waiting."""

        def mark() -> None:
            ready[sid] = None
            news.set()

        return _waker(mark)

    async def send(message: dict[str, Any]) -> None:
        async with sending:
            await websocket.send_text(json.dumps(message))

    async def pump() -> None:
        while True:
            await news.wait()
            news.clear()
            while ready:
                woken = list(ready)
                ready.clear()
                for sid in woken:
                    sub = live.get(sid)
                    if sub is None:
                        continue
                    drained = sub.drain()
                    for event in drained:
                        await send(event)
                    if _finished(sub, drained):
                        live.pop(sid, None)

    pumping = asyncio.create_task(pump())
    try:
        while True:
            text = await websocket.receive_text()
            try:
                message = ClientMessage.model_validate_json(text).root
            except ValidationError as exc:
                where = "; ".join(
                    f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()[:5]
                )
                await send(
                    {
                        "error": "validation_error",
                        "message": f"invalid message: {where}",
                        "details": {"errors": json.loads(exc.json())[:5]},
                    }
                )
                continue
            try:
                if isinstance(message, SubscribeMessage):
                    spec = message.subscribe
                    sub = await run_in_threadpool(
                        hub.subscribe, spec.query, spec.on, spec.once, owner
                    )
                    await send(_subscribed(sub))
                    live[sub.id] = sub
                    sub.attach(waker_of(sub.id))
                else:
                    sid = message.unsubscribe
                    if sid not in live:
                        raise NotFound(
                            f"this socket has no subscription with id {sid!r}", subscription=sid
                        )
                    live.pop(sid)
                    with contextlib.suppress(NotFound):  # it may have just ended by itself
                        hub.unsubscribe(sid)
                    await send({"unsubscribed": sid})
            except ArtprofError as exc:
                await send(_error(exc))
    except WebSocketDisconnect:
        pass
    finally:
        pumping.cancel()
        hub.close_owner(owner)


@router.post(
    "/subscriptions",
    operation_id="createSubscription",
    status_code=status.HTTP_201_CREATED,
    response_model=Subscribed,
    responses=error_responses(400, 401, 403, 422),
    openapi_extra=role(Role.READ) | body_example(model_example(SubscribeSpec)),
)
async def create_subscription(
    body: SubscribeSpec, services: ServicesDep, caller: CallerDep
) -> dict[str, Any]:
    """Open a live subscription for clients without WebSockets; read its events from
    ``subscriptionEvents``. It lasts until ``deleteSubscription``, its ``once`` event,
    or ``ARTPROF_QUERY_IDLE_TIMEOUT`` seconds with no event stream reading it. Events
    that happen before the stream is opened wait in its queue."""
    sub = await run_in_threadpool(_hub(services).subscribe, body.query, body.on, body.once)
    sub.principal = caller.owner
    return _subscribed(sub)


def _stream_subscription(hub: EventHub, subscription_id: str, caller: str) -> Subscription:
    """A subscription the caller made by createSubscription (a WebSocket's own, and
    another token's, are not reachable here: NotFound)."""
    sub = hub.get(subscription_id)
    if sub.owner is not None or sub.principal != caller:
        raise NotFound(f"no subscription with id {subscription_id!r}", subscription=subscription_id)
    return sub


async def _unread_subscription(
    subscription_id: str, services: ServicesDep, caller: CallerDep
) -> Subscription:
    sub = _stream_subscription(_hub(services), subscription_id, caller.owner)
    if sub.detached_since is None:
        raise Conflict(
            f"subscription {subscription_id!r} already has an event stream",
            subscription=subscription_id,
        )
    return sub


@router.get(
    "/subscriptions/{subscription_id}/events",
    operation_id="subscriptionEvents",
    response_class=EventSourceResponse,
    responses=_json_errors(401, 403, 404, 409, 422),
    openapi_extra=role(Role.READ),
)
async def subscription_events(
    sub: Annotated[Subscription, Depends(_unread_subscription)],
    services: ServicesDep,
) -> AsyncIterator[SubscriptionEvent]:
    """The subscription's events as Server-Sent Events: each ``data`` is one
    ``SubscriptionEvent`` as JSON, ``event`` its kind (``change``, ``holds``, ``lost``,
    ``ended``). The stream ends after the last event of a once subscription or when the
    subscription is deleted; one stream per subscription at a time."""
    news = asyncio.Event()
    sub.attach(_waker(news.set))
    try:
        while True:
            await news.wait()
            news.clear()
            drained = sub.drain()
            for event in drained:
                yield ServerSentEvent(raw_data=json.dumps(event), event=_kind(event))  # type: ignore[misc]
            if _finished(sub, drained):
                return
    finally:
        sub.detach()
        if sub.ended is not None:
            _hub(services).discard_ended(sub.id)


def document_events(document: dict[str, Any]) -> None:
    """Finish the OpenAPI document for live subscriptions: put the ``/events``
    WebSocket's message models into its components (OpenAPI has no WebSocket
    operations; the models are the contract), and file FastAPI's OpenAPI 3.2
    ``itemSchema`` of the event stream as ``x-itemSchema`` beside a 3.1 ``schema``, so
    that the document stays valid OpenAPI 3.1."""
    for item in document.get("paths", {}).values():
        for operation in item.values():
            for response in operation.get("responses", {}).values():
                media = response.get("content", {}).get("text/event-stream")
                if media is not None and "itemSchema" in media:
                    media["x-itemSchema"] = media.pop("itemSchema")
                    media["schema"] = {
                        "type": "string",
                        "description": "Server-Sent Events; each event's data is one "
                        "SubscriptionEvent as JSON (see x-itemSchema).",
                    }
    add_component_schemas(
        document, [(ClientMessage, "validation"), (ServerMessage, "serialization")]
    )


def _kind(event: Event) -> str:
    if "lost" in event:
        return "lost"
    if "error" in event:
        return "ended"
    return "change" if "added" in event else "holds"


@router.delete(
    "/subscriptions/{subscription_id}",
    operation_id="deleteSubscription",
    response_model=Unsubscribed,
    responses=error_responses(401, 403, 404, 422),
    openapi_extra=role(Role.READ),
)
def delete_subscription(
    subscription_id: str, services: ServicesDep, caller: CallerDep
) -> Unsubscribed:
    """End a subscription (its event stream, if one is open, ends too)."""
    hub = _hub(services)
    _stream_subscription(hub, subscription_id, caller.owner)
    sub = hub.unsubscribe(subscription_id)
    sub.wake()
    return Unsubscribed(unsubscribed=subscription_id)
