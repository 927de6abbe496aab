"""The ``/events`` messages a real server sends (and those a client sends) validate
against the shapes the committed OpenAPI document declares (``ClientMessage``,
``ServerMessage``, ``SubscriptionEvent``): the document is the contract for the socket
too, not only for the HTTP routes."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import httpx
import pytest
from jsonschema import Draft202012Validator
from live_server import LiveServer
from websockets.sync.client import connect

sys.path.insert(0, str(Path(__file__).parents[1] / "server" / "perception"))
from perception_support import detection, message

COMMITTED = Path(__file__).resolve().parents[2] / "client" / "openapi.json"


def validator(name: str) -> Draft202012Validator:
    spec = json.loads(COMMITTED.read_text(encoding="utf-8"))
    schema = {"$ref": f"#/components/schemas/{name}", "components": spec["components"]}
    return Draft202012Validator(schema)


def valid(name: str, value: dict[str, Any]) -> None:
    errors = sorted(validator(name).iter_errors(value), key=str)
    assert not errors, f"{value} is not a {name}: {errors[0].message}"


def test_every_message_on_a_real_socket_has_a_declared_shape(live_server: LiveServer) -> None:
    sent = [
        {"subscribe": {"query": "rdfs_individual_of(X, artprof:'Apple')"}},
        {"subscribe": {"query": "rdfs_individual_of(X, artprof:'Apple')", "on": "toggle"}},
        {
            "subscribe": {
                "query": "rdfs_individual_of(X, artprof:'Apple')",
                "on": "true",
                "once": True,
            }
        },
    ]
    for client_message in sent:
        valid("ClientMessage", client_message)
    httpx.delete(f"{live_server.url}/graphs/abox", timeout=10).raise_for_status()
    received: list[dict[str, Any]] = []
    with connect(live_server.url.replace("http://", "ws://") + "/events") as ws:

        def ask(value: dict[str, Any]) -> dict[str, Any]:
            ws.send(json.dumps(value))
            reply = json.loads(ws.recv(timeout=5))
            received.append(reply)
            return reply

        ids = [ask(m)["subscribed"] for m in sent]
        r = httpx.post(f"{live_server.url}/detections", json=message([detection("apple")], 5.0))
        assert r.status_code == 200
        for _ in range(3):  # change, holds (toggle), holds + ended (once)
            received.append(json.loads(ws.recv(timeout=5)))
        received.append(ask({"unsubscribe": ids[0]}))
        received.append(ask({"unsubscribe": "no-such-id"}))
        received.append(ask({"subscribe": {"query": "foo("}}))
    kinds = {tuple(sorted(m)) for m in received}
    assert len(kinds) >= 5, kinds  # subscribed, change, holds, ended, unsubscribed, error
    for server_message in received:
        valid("ServerMessage", server_message)


@pytest.mark.parametrize(
    "bad",
    [
        {"subscribe": {"query": "true", "on": "sometimes"}},
        {"unsubscribe": 7},
        {"hello": "world"},
    ],
)
def test_the_declared_client_shapes_refuse_what_the_server_refuses(bad: dict[str, Any]) -> None:
    assert list(validator("ClientMessage").iter_errors(bad))
