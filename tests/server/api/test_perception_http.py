"""Perception over real HTTP and WebSocket: uvicorn on 127.0.0.1 serving the app with the
perception router, a real knowledge base with the shipped ontology, no mocks."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import websockets
from live_server import LiveServer

from artprof_server.config import Settings


def detection(label: str, x: float = 0.0, *, tracking_id: str = "", size: float = 0.08) -> dict:
    return {
        "id": tracking_id,
        "results": [{"hypothesis": {"class_id": label, "score": 0.9}}],
        "bbox": {
            "center": {
                "position": {"x": x, "y": 0.0, "z": 0.8},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            },
            "size": {"x": size, "y": size, "z": size},
        },
    }


def message(detections: list[dict], sec: int = 1000) -> dict[str, Any]:
    return {
        "header": {"stamp": {"sec": sec, "nanosec": 0}, "frame_id": "map"},
        "detections": detections,
    }


class Server(LiveServer):
    """A real uvicorn serving the app as ``artprof-server`` builds it."""

    def __init__(self, **options: Any) -> None:
        super().__init__(Settings(query_time_limit=2.0, **options))
        self.start()


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    running = Server()
    yield running
    running.stop()


@pytest.fixture
def http(server: Server) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=10) as client:
        yield client


def test_post_detections(server: Server, http: httpx.Client) -> None:
    r = http.post("/detections", json=message([detection("apple", 5.0), detection("gizmo", 6.0)]))
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["perceptions"] == 2
    apple, gizmo = body["objects"]
    assert apple["index"] == 0 and apple["class"] == "http://artprof.org/ontology#Apple"
    assert apple["status"] == "new" and apple["label"] == "apple" and not apple["unknown_label"]
    assert gizmo["unknown_label"] and gizmo["class"] == "http://artprof.org/ontology#Object"
    again = http.post("/detections", json=message([detection("apple", 5.01)], 1001)).json()
    assert again["objects"][0]["object"] == apple["object"]
    assert again["objects"][0]["status"] == "updated"
    # the ingested object answers queries
    q = http.post("/query", json={"query": f"object_size('{apple['object']}', L, W, H)"})
    assert q.status_code == 200, q.text
    assert q.json()["solutions"] == [{"L": 0.08, "W": 0.08, "H": 0.08}]


def _break(data: dict, case: str) -> dict:
    det = data["detections"][2]
    if case == "negative size":
        det["bbox"]["size"]["x"] = -0.1
    elif case == "zero size":
        det["bbox"]["size"]["z"] = 0
    elif case == "quaternion":
        det["bbox"]["center"]["orientation"]["w"] = 0.9
    elif case == "missing":
        del det["bbox"]["center"]["position"]["y"]
    elif case == "score":
        det["results"][0]["hypothesis"]["score"] = 1.2
    return data


CASES = {
    "negative size": "detections.2.bbox.size.x",
    "zero size": "detections.2.bbox.size.z",
    "quaternion": "detections.2.bbox.center.orientation",
    "missing": "detections.2.bbox.center.position.y",
    "score": "detections.2.results.0.hypothesis.score",
    "nan": "detections.2.bbox.center.position.x",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_422_naming_index_and_field_and_changes_nothing(
    server: Server, http: httpx.Client, case: str
) -> None:
    data = message([detection("apple", 20.0), detection("banana", 21.0), detection("cup", 22.0)])
    if case == "nan":
        text = json.dumps(data).replace('"x": 22.0', '"x": NaN')
    else:
        text = json.dumps(_break(data, case))
    before = len(server.services.kb)
    r = http.post("/detections", content=text, headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["error"] == "validation_error"
    locs = [".".join(str(p) for p in e["loc"]) for e in body["details"]["errors"]]
    assert "body." + CASES[case] in locs
    assert CASES[case] in body["message"]
    assert len(server.services.kb) == before


def test_perception_service_registry(server: Server, http: httpx.Client) -> None:
    r = http.post("/perception/services", json={"name": "cam", "url": "http://127.0.0.1:9/x"})
    assert r.status_code == 201 and r.json() == {
        "name": "cam",
        "url": "http://127.0.0.1:9/x",
        "method": "GET",
    }
    assert http.get("/perception/services").json()["services"][0]["name"] == "cam"
    q = http.post("/query", json={"query": "comp_object_detect(artprof:'Fruit', X)"})
    assert q.status_code == 502, q.text
    assert q.json()["error"] == "perception_unavailable"
    assert "cam (http://127.0.0.1:9/x): unreachable" in q.json()["message"]
    assert http.delete("/perception/services/cam").json() == {"removed": "cam"}
    assert http.delete("/perception/services/cam").status_code == 404
    assert http.get("/perception/services").json() == {"services": []}
    bad = http.post("/perception/services", json={"name": "x", "url": "ftp://nope"})
    assert bad.status_code == 400


def test_openapi_documents_the_routes(http: httpx.Client) -> None:
    spec = http.get("/openapi.json").json()
    ops = {op["operationId"] for path in spec["paths"].values() for op in path.values()}
    assert {
        "postDetections",
        "registerPerceptionService",
        "listPerceptionServices",
        "removePerceptionService",
    } <= ops
    assert spec["components"]["schemas"]["Detection3DArray"]["examples"]


def test_websocket_stream_end_to_end(server: Server) -> None:
    async def run() -> list[dict]:
        replies = []
        uri = f"ws://127.0.0.1:{server.port}/detections/stream"
        async with websockets.connect(uri) as ws:
            await ws.send(json.dumps(message([detection("apple", 40.0)], 2000)))
            replies.append(json.loads(await ws.recv()))
            bad = message([detection("apple", 40.0)], 2001)
            bad["detections"][0]["bbox"]["size"]["y"] = -1
            await ws.send(json.dumps(bad))
            replies.append(json.loads(await ws.recv()))
            await ws.send("not json")
            replies.append(json.loads(await ws.recv()))
            await ws.send(json.dumps(message([detection("apple", 40.01)], 2002)))
            replies.append(json.loads(await ws.recv()))
        return replies

    before = len(server.services.kb)
    first, bad, garbage, good = asyncio.run(run())
    assert first["seq"] == 1 and first["ok"] and first["objects"][0]["status"] == "new"
    assert bad["seq"] == 2 and not bad["ok"] and bad["error"] == "validation_error"
    assert bad["details"]["errors"][0]["loc"] == ["detections", 0, "bbox", "size", "y"]
    assert "detections.0.bbox.size.y" in bad["message"]
    assert garbage["seq"] == 3 and not garbage["ok"]
    assert good["seq"] == 4 and good["ok"] and good["objects"][0]["status"] == "updated"
    assert good["objects"][0]["object"] == first["objects"][0]["object"]
    # a new object (6 triples + its 12-triple perception), then one more perception
    assert len(server.services.kb) - before == 18 + 12


def test_the_stream_reply_is_post_detections_answer_with_seq(server: Server) -> None:
    """The stream builds its reply from plain dicts (fast); it must stay the response
    model's shape, field for field, so a client reads both the same way."""
    from artprof_server.api.routes.perception import _response, stream_reply

    both = message([detection("apple", 60.0), detection("gizmo", 61.0, tracking_id="t-9")])
    result = server.services.perception.ingest(both)
    expected = {"seq": 7, "ok": True, **_response(result).model_dump(mode="json", by_alias=True)}
    assert json.loads(stream_reply(7, result)) == expected
    assert {o["unknown_label"] for o in expected["objects"]} == {False, True}


def test_websocket_and_http_need_the_token_when_set() -> None:
    server = Server(api_token="s3cret")
    try:
        assert httpx.post(server.url + "/detections", json=message([])).status_code == 401
        ok = httpx.post(
            server.url + "/detections", json=message([]), headers={"Authorization": "Bearer s3cret"}
        )
        assert ok.status_code == 200

        async def run() -> tuple[int | None, dict]:
            uri = f"ws://127.0.0.1:{server.port}/detections/stream"
            code = None
            try:
                async with websockets.connect(uri) as ws:
                    await ws.recv()
            except websockets.exceptions.ConnectionClosed as exc:
                code = exc.rcvd.code if exc.rcvd else None
            except websockets.exceptions.InvalidStatus as exc:
                code = exc.response.status_code
            async with websockets.connect(
                uri, additional_headers={"Authorization": "Bearer s3cret"}
            ) as ws:
                await ws.send(json.dumps(message([detection("cup", 1.0)])))
                return code, json.loads(await ws.recv())

        code, reply = asyncio.run(run())
        assert code in (403, 4401)
        assert reply["ok"]
    finally:
        server.stop()
