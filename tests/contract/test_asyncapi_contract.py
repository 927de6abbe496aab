"""The committed AsyncAPI document (client/asyncapi.json) is the contract of the server's
message channels: the ``/events`` and ``/detections/stream`` WebSockets and the
Server-Sent Events of ``/subscriptions/{subscription_id}/events``.

It must equal what the code generates now, refer only to what it holds, describe the
frames a real server sends (and those it takes), and be valid AsyncAPI by the official
parser (@asyncapi/parser, installed from client/examples/ts's lock file).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from document_support import assert_committed_is_current
from jsonschema import Draft202012Validator
from live_server import LiveServer
from system_requirements import in_ci, require_program
from websockets.sync.client import connect

from artprof_server.api.asyncapi import asyncapi_document
from artprof_server.api.openapi import render_document

sys.path.insert(0, str(Path(__file__).parents[1] / "server" / "perception"))
sys.path.insert(0, str(Path(__file__).parents[1] / "generated_clients"))
from generated_support import load_generate_clients
from perception_support import detection, message

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "client" / "asyncapi.json"
REGENERATE = (
    "run `.venv/bin/python scripts/export_openapi.py` and commit client/asyncapi.json "
    "(and client/openapi.json)"
)
APPLES = "rdfs_individual_of(X, artprof:'Apple')"

# The operation ids clients and docs refer to, with their channel and action.
STABLE_OPERATIONS = {
    "receiveEventsMessage": ("/events", "receive"),
    "sendEventsMessage": ("/events", "send"),
    "receiveDetections": ("/detections/stream", "receive"),
    "sendSubscriptionEvents": ("/subscriptions/{subscription_id}/events", "send"),
}

# Run by node with @asyncapi/parser: exit 1 and print the errors (severity 0).
PARSE_SCRIPT = """\
import { readFileSync } from "node:fs";
import { Parser } from "@asyncapi/parser";

const { document, diagnostics } = await new Parser().parse(readFileSync(process.argv[2], "utf8"));
const errors = diagnostics.filter((d) => d.severity === 0);
for (const d of errors) console.log(JSON.stringify({ code: d.code, message: d.message, path: d.path }));
process.exit(errors.length > 0 || document === undefined ? 1 : 0);
"""


@pytest.fixture(scope="module")
def committed() -> dict[str, Any]:
    assert COMMITTED.exists(), f"client/asyncapi.json is missing: {REGENERATE}"
    document: dict[str, Any] = json.loads(COMMITTED.read_text(encoding="utf-8"))
    return document


def pointer(document: dict[str, Any], ref: str) -> Any:
    """What a local ``$ref`` (``#/a/b``) points at; KeyError when nothing."""
    assert ref.startswith("#/"), f"{ref} is not a reference inside the document"
    value: Any = document
    for part in ref[2:].split("/"):
        value = value[part.replace("~1", "/").replace("~0", "~")]
    return value


def refs(value: Any) -> Iterator[str]:
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "$ref" and isinstance(item, str):
                yield item
            else:
                yield from refs(item)
    elif isinstance(value, list):
        for item in value:
            yield from refs(item)


def resolved(document: dict[str, Any], value: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in value:
        value = pointer(document, value["$ref"])
    return value


def operation_payloads(
    document: dict[str, Any], operation_id: str, *, reply: bool = False
) -> dict[str, dict[str, Any]]:
    """The payload schemas of an operation's messages (or of its reply's), by message
    name, found as a reader of the document finds them: operation, channel, message."""
    operation = document["operations"][operation_id]
    source = operation["reply"] if reply else operation
    payloads = {}
    for entry in source["messages"]:
        found = resolved(document, entry)
        payloads[found["name"]] = found["payload"]
    return payloads


def validator(document: dict[str, Any], payload: dict[str, Any]) -> Draft202012Validator:
    # The payload's references are to the document's own components.
    return Draft202012Validator({**payload, "components": document["components"]})


def check(document: dict[str, Any], payload: dict[str, Any], value: Any) -> None:
    errors = sorted(validator(document, payload).iter_errors(value), key=str)
    assert not errors, f"{value} does not match {payload}: {errors[0].message}"


def test_committed_document_is_current() -> None:
    assert_committed_is_current(
        COMMITTED, render_document(asyncapi_document()), "asyncapi_document()", REGENERATE
    )


def test_the_server_serves_the_committed_document_without_a_token(
    live_server: LiveServer,
) -> None:
    reply = httpx.get(f"{live_server.url}/asyncapi.json", timeout=120)
    assert reply.status_code == 200
    assert reply.headers["content-type"] == "application/json"
    assert reply.text == COMMITTED.read_text(encoding="utf-8")
    spec = httpx.get(f"{live_server.url}/openapi.json", timeout=120).json()
    assert "/asyncapi.json" not in spec["paths"]


def test_every_reference_resolves_inside_the_document(committed: dict[str, Any]) -> None:
    broken = []
    for ref in set(refs(committed)):
        try:
            pointer(committed, ref)
        except (KeyError, TypeError, AssertionError):
            broken.append(ref)
    assert broken == []
    payloads = [m["payload"] for m in committed["components"]["messages"].values()]
    assert len(payloads) == 6
    for payload in payloads:  # each one of the components' schemas, by reference
        assert set(payload) == {"$ref"} and payload["$ref"].startswith("#/components/schemas/")


def test_schemas_are_the_openapi_documents(committed: dict[str, Any]) -> None:
    """One source of truth: each schema is the OpenAPI document's, unchanged."""
    openapi = json.loads((ROOT / "client" / "openapi.json").read_text(encoding="utf-8"))
    schemas = openapi["components"]["schemas"]
    differ = [n for n, s in committed["components"]["schemas"].items() if schemas.get(n) != s]
    assert differ == []


def test_schema_examples_validate(committed: dict[str, Any]) -> None:
    """An example the schema refuses would teach clients the wrong shape."""
    examples = [
        (name, example)
        for name, schema in committed["components"]["schemas"].items()
        for example in schema.get("examples", [])
    ]
    assert {"StreamAccepted", "StreamRefused"} <= {name for name, _ in examples}
    for name, example in examples:
        check(committed, {"$ref": f"#/components/schemas/{name}"}, example)


def test_stable_operations_and_roles(committed: dict[str, Any]) -> None:
    found = {
        op_id: (resolved(committed, op["channel"])["address"], op["action"])
        for op_id, op in committed["operations"].items()
    }
    assert found == STABLE_OPERATIONS
    roles = {op_id: op["x-artprof-role"] for op_id, op in committed["operations"].items()}
    assert roles == {
        "receiveEventsMessage": "read",
        "sendEventsMessage": "read",
        "receiveDetections": "write",
        "sendSubscriptionEvents": "read",
    }

    def schemes(server: str) -> list[tuple[str, str]]:
        found = [resolved(committed, s) for s in committed["servers"][server]["security"]]
        return sorted((s["type"], s.get("scheme") or f"{s['in']}:{s['name']}") for s in found)

    # the sockets take the token as a header or ?token=; the event stream as a header
    assert schemes("ws") == [("http", "bearer"), ("httpApiKey", "query:token")]
    assert schemes("http") == [("http", "bearer")]


def test_the_events_socket_frames_validate(
    committed: dict[str, Any], live_server: LiveServer
) -> None:
    (takes,) = operation_payloads(committed, "receiveEventsMessage").values()
    (sends,) = operation_payloads(committed, "sendEventsMessage").values()
    sent = [
        {"subscribe": {"query": APPLES}},
        {"subscribe": {"query": APPLES, "on": "toggle", "once": True}},
    ]
    for client_message in sent:
        check(committed, takes, client_message)
    assert list(validator(committed, takes).iter_errors({"subscribe": {"query": 7}}))
    httpx.delete(f"{live_server.url}/graphs/abox", timeout=10).raise_for_status()
    received: list[dict[str, Any]] = []
    with connect(live_server.url.replace("http://", "ws://") + "/events") as ws:

        def ask(value: dict[str, Any]) -> dict[str, Any]:
            ws.send(json.dumps(value))
            reply: dict[str, Any] = json.loads(ws.recv(timeout=5))
            received.append(reply)
            return reply

        ids = [ask(m)["subscribed"] for m in sent]
        r = httpx.post(f"{live_server.url}/detections", json=message([detection("apple")], 5.0))
        assert r.status_code == 200
        for _ in range(2):  # change; holds + ended (once)
            received.append(json.loads(ws.recv(timeout=5)))
        received.append(ask({"unsubscribe": ids[0]}))
        received.append(ask({"subscribe": {"query": "foo("}}))  # an error body
    kinds = {tuple(sorted(m)) for m in received}
    assert len(kinds) == 5, kinds  # subscribed, change, holds+ended, unsubscribed, error
    for server_message in received:
        check(committed, sends, server_message)


def test_the_detection_stream_frames_validate(
    committed: dict[str, Any], live_server: LiveServer
) -> None:
    (takes,) = operation_payloads(committed, "receiveDetections").values()
    replies = operation_payloads(committed, "receiveDetections", reply=True)
    assert set(replies) == {"streamAccepted", "streamRefused"}
    good = message([detection("apple", 1.0), detection("cup", 2.0)], 7.0)
    bad = message([detection("apple")], 8.0)
    bad["detections"][0]["bbox"]["size"]["x"] = "wide"
    check(committed, takes, good)
    assert list(validator(committed, takes).iter_errors(bad))
    with connect(live_server.url.replace("http://", "ws://") + "/detections/stream") as ws:
        frames = []
        for value in (good, bad):
            ws.send(json.dumps(value))
            frames.append(json.loads(ws.recv(timeout=10)))
        ws.send("{not json")
        frames.append(json.loads(ws.recv(timeout=10)))
    accepted, refused, unparsable = frames
    assert (accepted["ok"], refused["ok"], unparsable["ok"]) == (True, False, False)
    assert len(accepted["objects"]) == 2
    check(committed, replies["streamAccepted"], accepted)
    for frame in (refused, unparsable):
        check(committed, replies["streamRefused"], frame)
    # The two shapes exclude each other: a reader can tell which one came.
    assert list(validator(committed, replies["streamRefused"]).iter_errors(accepted))
    assert list(validator(committed, replies["streamAccepted"]).iter_errors(refused))


def test_the_server_sent_events_validate(
    committed: dict[str, Any], live_server: LiveServer
) -> None:
    (sends,) = operation_payloads(committed, "sendSubscriptionEvents").values()
    channel = committed["channels"]["subscriptionEvents"]
    assert resolved(committed, channel["servers"][0])["protocol"] == "http"
    message_ = resolved(committed, channel["messages"]["subscriptionEvent"])
    assert message_["contentType"] == "text/event-stream"
    http = httpx.Client(base_url=live_server.url, timeout=10)
    with http:
        http.delete("/graphs/abox").raise_for_status()
        r = http.post("/subscriptions", json={"query": APPLES, "on": "toggle"})
        assert r.status_code == 201, r.text
        sid = r.json()["subscribed"]
        events: list[tuple[str, Any]] = []
        path = channel["address"].replace("{subscription_id}", sid)
        with http.stream("GET", path) as stream:
            assert stream.headers["content-type"].startswith(message_["contentType"])
            lines = stream.iter_lines()

            def next_event() -> None:
                kind = ""
                for line in lines:
                    if line.startswith("event: "):
                        kind = line.removeprefix("event: ")
                    elif line.startswith("data: "):
                        events.append((kind, json.loads(line.removeprefix("data: "))))
                        return

            assert http.post("/detections", json=message([detection("apple")], 9.0)).is_success
            next_event()
            http.delete("/graphs/abox").raise_for_status()
            next_event()
            assert http.delete(f"/subscriptions/{sid}").is_success  # ends the stream
    assert events == [
        ("holds", {"subscription": sid, "holds": True}),
        ("holds", {"subscription": sid, "holds": False}),
    ]
    for _, data in events:
        check(committed, sends, data)


def test_the_document_is_valid_asyncapi() -> None:
    node = require_program("node", "nodejs")
    generate = load_generate_clients()
    try:
        home = generate.ts_packages()
    except generate.ToolUnavailable as exc:
        if in_ci():  # there the lock must install (.ci/run installs it first)
            raise
        pytest.skip(f"@asyncapi/parser cannot be installed: {exc}")
    # node resolves a bare import from the script's folder upwards: put it beside the
    # installed node_modules (NODE_PATH does not apply to ES modules).
    script = home / f"parse-asyncapi-{time.monotonic_ns()}.mjs"
    script.write_text(PARSE_SCRIPT, encoding="utf-8")
    try:
        done = subprocess.run(
            [node, str(script), str(COMMITTED)], capture_output=True, text=True, timeout=120
        )
    finally:
        script.unlink()
    assert done.returncode == 0, f"@asyncapi/parser found errors:\n{done.stdout}\n{done.stderr}"
