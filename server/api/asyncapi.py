"""The AsyncAPI 3.0 document of the server's message channels (``client/asyncapi.json``,
served at ``GET /asyncapi.json``): the ``/events`` and ``/detections/stream``
WebSockets and the Server-Sent Events of ``/subscriptions/{subscription_id}/events``.

OpenAPI has no way to describe a socket's messages; this document does. The application
it describes is the server: it *receives* what clients send and *sends* what they read.
Its schemas are the OpenAPI document's components (generated from the routes' own
request and message models), copied, so the two cannot disagree.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from artprof_server import __version__
from artprof_server.access import Role
from artprof_server.api.deps import ROLE_EXTENSION
from artprof_server.api.openapi import openapi_document, render_document
from artprof_server.api.routes.perception import STREAM_ROLE, WS_UNAUTHORIZED
from artprof_server.api.schemas.events import ClientMessage, ServerMessage, SubscriptionEvent
from artprof_server.api.schemas.perception import StreamAccepted, StreamRefused
from artprof_server.perception import Detection3DArray

ASYNCAPI_VERSION = "3.0.0"
# The example host of the servers: the server's default --host and --port.
DEFAULT_HOST = "127.0.0.1:8000"
SCHEMAS = "#/components/schemas/"
# The role the socket and the stream of live subscriptions need (as POST /subscriptions).
EVENTS_ROLE = Role.READ

# The payloads' models: their schemas, and those they refer to, are copied from the
# OpenAPI document's components (document_events, document_stream put them there).
PAYLOADS: tuple[type[BaseModel], ...] = (
    ClientMessage,
    ServerMessage,
    SubscriptionEvent,
    Detection3DArray,
    StreamAccepted,
    StreamRefused,
)

_TOKENS = (
    "Only when the server has tokens (ARTPROF_TOKENS, ARTPROF_API_TOKEN); without them "
    "every client may connect."
)


def _refs(value: Any) -> Iterator[str]:
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "$ref" and isinstance(item, str):
                yield item
            else:
                yield from _refs(item)
    elif isinstance(value, list):
        for item in value:
            yield from _refs(item)


def _schemas(openapi: dict[str, Any]) -> dict[str, Any]:
    """The payloads' schemas and all they refer to, as the OpenAPI document has them:
    one generation of the models, so the two documents cannot disagree."""
    components: dict[str, Any] = openapi["components"]["schemas"]
    wanted = [model.__name__ for model in PAYLOADS]
    found: dict[str, Any] = {}
    while wanted:
        name = wanted.pop()
        if name in found:
            continue
        if name not in components:
            raise LookupError(f"the OpenAPI document has no schema {name!r} (document_events?)")
        found[name] = components[name]
        wanted += [ref.removeprefix(SCHEMAS) for ref in _refs(found[name])]
    return found


def _message(name: str, title: str, summary: str, model: type[BaseModel]) -> dict[str, Any]:
    return {
        "name": name,
        "title": title,
        "summary": summary,
        "contentType": "application/json",
        "payload": {"$ref": SCHEMAS + model.__name__},
    }


def _messages() -> dict[str, Any]:
    subscription_event = _message(
        "subscriptionEvent",
        "A live subscription's event, as one Server-Sent Event",
        "One Server-Sent Event: its data field is one SubscriptionEvent as JSON (the "
        "payload), its event field the event's kind: change (added/removed solutions), "
        "holds (the goal started or stopped having solutions), lost (the queue "
        "overflowed; the whole current state) or ended (the goal failed with an error).",
        SubscriptionEvent,
    )
    # The stream is text/event-stream; the payload schema is that of each event's data.
    subscription_event["contentType"] = "text/event-stream"
    return {
        "clientMessage": _message(
            "clientMessage",
            "A message to the /events socket",
            "Open a subscription ({subscribe}) or end one ({unsubscribe}); one JSON "
            "message per text frame.",
            ClientMessage,
        ),
        "serverMessage": _message(
            "serverMessage",
            "A message from the /events socket",
            "The answer to a client message (subscribed, unsubscribed, or an error body: "
            "the socket stays open), or a subscription's event (a SubscriptionEvent).",
            ServerMessage,
        ),
        "detection3DArray": _message(
            "detection3DArray",
            "One camera frame's detections",
            "A vision_msgs/Detection3DArray as JSON in one text or binary frame, as the "
            "body of POST /detections; applied whole or not at all.",
            Detection3DArray,
        ),
        "streamAccepted": _message(
            "streamAccepted",
            "The frame was ingested",
            'What POST /detections answers, with "seq" (the frame\'s number) and "ok": true.',
            StreamAccepted,
        ),
        "streamRefused": _message(
            "streamRefused",
            "The frame was refused",
            'The error body of POST /detections, with "seq" and "ok": false; nothing of '
            "the frame was applied and the connection stays open.",
            StreamRefused,
        ),
        "subscriptionEvent": subscription_event,
    }


def _security_schemes() -> dict[str, Any]:
    return {
        "bearerToken": {
            "type": "http",
            "scheme": "bearer",
            "description": "Authorization: Bearer <token>, as on the HTTP routes. " + _TOKENS,
        },
        "tokenQuery": {
            "type": "httpApiKey",
            "in": "query",
            "name": "token",
            "description": "?token=<token> on a WebSocket's URL, for clients that cannot "
            "set headers (a browser's WebSocket). " + _TOKENS,
        },
    }


def _servers() -> dict[str, Any]:
    return {
        "ws": {
            "host": DEFAULT_HOST,
            "protocol": "ws",
            "title": "The knowledge server's WebSockets",
            "description": "The server's address (127.0.0.1:8000 is its default "
            "--host and --port); wss behind a TLS proxy. A refused token (unknown, or "
            "its role too low) ends the connection before any message: the server closes "
            f"it with code {WS_UNAUTHORIZED} and the reason before accepting it, which "
            "uvicorn sends as an HTTP 403 answer to the handshake.",
            "security": [
                {"$ref": "#/components/securitySchemes/bearerToken"},
                {"$ref": "#/components/securitySchemes/tokenQuery"},
            ],
        },
        "http": {
            "host": DEFAULT_HOST,
            "protocol": "http",
            "title": "The knowledge server's HTTP routes",
            "description": "The same address; the event stream is a GET request answered "
            "with text/event-stream (https behind a TLS proxy). A refused token is a 401 "
            "or 403 JSON error body, as on every HTTP route (see the OpenAPI document).",
            "security": [{"$ref": "#/components/securitySchemes/bearerToken"}],
        },
    }


def _socket_bindings() -> dict[str, Any]:
    """The WebSocket handshake: a GET whose token may come as a header or a query."""
    return {
        "ws": {
            "bindingVersion": "0.1.0",
            "method": "GET",
            "headers": {
                "type": "object",
                "properties": {
                    "Authorization": {"type": "string", "description": "Bearer <token>"}
                },
            },
            "query": {
                "type": "object",
                "properties": {
                    "token": {"type": "string", "description": "The token, without a header"}
                },
            },
        }
    }


def _channels() -> dict[str, Any]:
    def ref(name: str) -> dict[str, str]:
        return {"$ref": "#/components/messages/" + name}

    return {
        "events": {
            "address": "/events",
            "title": "Live subscriptions on a WebSocket",
            "description": "Subscribe to Prolog goals and get the changes of their "
            "solutions pushed; closing the socket ends all its subscriptions.",
            "servers": [{"$ref": "#/servers/ws"}],
            "messages": {
                "clientMessage": ref("clientMessage"),
                "serverMessage": ref("serverMessage"),
            },
            "bindings": _socket_bindings(),
        },
        "detectionsStream": {
            "address": "/detections/stream",
            "title": "Detections on a WebSocket",
            "description": "Each frame is one Detection3DArray, answered by one frame; "
            "seq counts the frames received on the connection from 1.",
            "servers": [{"$ref": "#/servers/ws"}],
            "messages": {
                "detection3DArray": ref("detection3DArray"),
                "streamAccepted": ref("streamAccepted"),
                "streamRefused": ref("streamRefused"),
            },
            "bindings": _socket_bindings(),
        },
        "subscriptionEvents": {
            "address": "/subscriptions/{subscription_id}/events",
            "title": "A live subscription's events as Server-Sent Events",
            "description": "GET it (an EventSource) after POST /subscriptions; one stream "
            "per subscription at a time (409 for a second one). It ends after the last "
            "event of a once subscription or when the subscription is deleted.",
            "servers": [{"$ref": "#/servers/http"}],
            "parameters": {
                "subscription_id": {"description": "The id POST /subscriptions answered."}
            },
            "messages": {"subscriptionEvent": ref("subscriptionEvent")},
        },
    }


def _operation(
    action: str, channel: str, messages: list[str], needed: Role, summary: str
) -> dict[str, Any]:
    return {
        "action": action,
        "channel": {"$ref": "#/channels/" + channel},
        "summary": summary,
        "messages": [{"$ref": f"#/channels/{channel}/messages/{m}"} for m in messages],
        # The role a token needs, as the OpenAPI document's operations say it.
        ROLE_EXTENSION: needed.value,
    }


def _operations() -> dict[str, Any]:
    ingest = _operation(
        "receive",
        "detectionsStream",
        ["detection3DArray"],
        STREAM_ROLE,
        "Ingest detections: each frame one message, as POST /detections (the write role).",
    )
    ingest["reply"] = {
        "channel": {"$ref": "#/channels/detectionsStream"},
        "messages": [
            {"$ref": "#/channels/detectionsStream/messages/streamAccepted"},
            {"$ref": "#/channels/detectionsStream/messages/streamRefused"},
        ],
    }
    sse = _operation(
        "send",
        "subscriptionEvents",
        ["subscriptionEvent"],
        EVENTS_ROLE,
        "Stream a subscription's events (the read role, the token that created it).",
    )
    sse["bindings"] = {"http": {"bindingVersion": "0.3.0", "method": "GET"}}
    return {
        "receiveEventsMessage": _operation(
            "receive",
            "events",
            ["clientMessage"],
            EVENTS_ROLE,
            "Take subscribe and unsubscribe messages (the read role).",
        ),
        "sendEventsMessage": _operation(
            "send",
            "events",
            ["serverMessage"],
            EVENTS_ROLE,
            "Answer them, and push each subscription's events.",
        ),
        "receiveDetections": ingest,
        "sendSubscriptionEvents": sse,
    }


def asyncapi_document(openapi: dict[str, Any] | None = None) -> dict[str, Any]:
    """The AsyncAPI 3.0.0 document of the server's WebSocket and Server-Sent Events
    channels, its schemas taken from ``openapi`` (by default the contract's OpenAPI
    document). It does not depend on settings: security is documented as it applies
    when tokens are configured."""
    if openapi is None:
        openapi = openapi_document()
    return {
        "asyncapi": ASYNCAPI_VERSION,
        "id": "urn:artprof:knowledge-server",
        "info": {
            "title": "ARTProF knowledge server: message channels",
            "version": __version__,
            "description": "The messages of the server's live subscriptions (WebSocket "
            "/events, Server-Sent Events /subscriptions/{subscription_id}/events) and of "
            "its detection stream (WebSocket /detections/stream). The HTTP routes are in "
            "the OpenAPI document (/openapi.json); the schemas here are the same models.",
        },
        "defaultContentType": "application/json",
        "servers": _servers(),
        "channels": _channels(),
        "operations": _operations(),
        "components": {
            "schemas": _schemas(openapi),
            "messages": _messages(),
            "securitySchemes": _security_schemes(),
        },
    }


def write_asyncapi(path: str | Path) -> None:
    """Write the current AsyncAPI document to ``path`` (the contracts' one serialisation)."""
    Path(path).write_text(render_document(asyncapi_document()), encoding="utf-8")
