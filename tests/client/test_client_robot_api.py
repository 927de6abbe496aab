"""The client's perception, plan, operator and similarity calls (sync and async twins)
against a real server of their own (they write the ABox, which the shared client-test
server must not see)."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from live_server import running_server

import artprof
from artprof_server.config import Settings

A = "http://artprof.org/ontology#"
TASK = "artprof:TakeAnAppleToPlate"


def detection(body: str, label: str, x: float, y: float, size: float) -> dict[str, Any]:
    return {
        "id": body,
        "results": [{"hypothesis": {"class_id": label, "score": 0.9}}],
        "bbox": {
            "center": {"position": {"x": x, "y": y, "z": 0.75}},
            "size": {"x": size, "y": size, "z": size},
        },
    }


FRAME = {
    "header": {"stamp": {"sec": 1_700_000_000, "nanosec": 0}, "frame_id": "map"},
    "detections": [
        detection("apple_1", "apple", 0.4, 0.1, 0.08),
        detection("plate_1", "plate", 2.0, 1.5, 0.22),
    ],
}
ROBOT = "http://artprof.org/kb/robot/youbot1"
FACTS = [
    (ROBOT, "rdf:type", A + "YouBot"),
    (ROBOT, A + "positionX", 0.0),
    (ROBOT, A + "positionY", 0.0),
    (ROBOT, A + "armReach", 0.6),
]


@pytest.fixture(scope="module")
def url() -> Iterator[str]:
    with running_server(Settings(query_time_limit=5.0)) as live:
        yield live.url


@pytest.fixture
def prolog(url: str) -> Iterator[artprof.Prolog]:
    with artprof.Prolog(url) as client:
        for plan in client.list_plans():
            client.delete_plan(plan["id"])
        client.clear_graph("abox")
        yield client


def test_the_new_routes_are_served(url: str) -> None:
    document = httpx.get(url + "/openapi.json", timeout=10).json()
    served = {
        (method, re.sub(r"\{[^}]*\}", "{}", path))
        for path, operations in document["paths"].items()
        for method in operations
    }
    used = {
        ("post", "/detections"),
        ("post", "/perception/services"),
        ("post", "/plans"),
        ("get", "/plans"),
        ("get", "/plans/{}"),
        ("get", "/plans/{}/next"),
        ("post", "/plans/{}/actions/{}/result"),
        ("delete", "/plans/{}"),
        ("get", "/operators"),
        ("get", "/similarity"),
        ("delete", "/graphs/{}"),
    }
    assert used - served == set()


def test_detections_name_each_object(prolog: artprof.Prolog) -> None:
    reply = prolog.post_detections(FRAME)
    objects = {o["index"]: o for o in reply["objects"]}
    assert objects[0]["class"] == A + "Apple" and objects[0]["status"] == "new"
    assert objects[1]["class"] == A + "Plate"
    again = prolog.post_detections(FRAME)
    assert [o["object"] for o in again["objects"]] == [objects[0]["object"], objects[1]["object"]]
    assert {o["status"] for o in again["objects"]} == {"updated"}


def test_a_plan_step_by_step(prolog: artprof.Prolog) -> None:
    prolog.post_detections(FRAME)
    prolog.assert_triples(FACTS)
    created = prolog.create_plan(TASK)
    assert [a["type"] for a in created["actions"]] == [
        A + "PickingUpAnObject",
        A + "PuttingDownAnObject",
    ]
    step = prolog.next_action(created["id"])
    assert step["done"] is False and step["step"] == 1
    assert step["operator"]["serviceName"] == "pick_top"
    with pytest.raises(artprof.ConflictError):
        prolog.report_result(created["id"], 2, "succeeded")
    apple = prolog.post_detections(FRAME)["objects"][0]["object"]
    after = prolog.report_result(created["id"], 1, "succeeded", facts=[(ROBOT, A + "holds", apple)])
    assert after["step"] == 2 and after["action"]["type"] == A + "NavigatingTo"
    plan = prolog.get_plan(created["id"])
    assert [h["status"] for h in plan["history"]] == ["succeeded"]
    assert [p["id"] for p in prolog.list_plans()] == [created["id"]]
    assert prolog.delete_plan(created["id"])["id"] == created["id"]
    with pytest.raises(artprof.NotFoundError):
        prolog.next_action(created["id"])


def test_plan_errors_and_argument_checks(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.NotFoundError):
        prolog.create_plan("artprof:NoSuchTask")
    with pytest.raises(artprof.NotFoundError):
        prolog.get_plan("nope")
    with pytest.raises(ValueError):
        prolog.report_result("p", 0, "succeeded")
    with pytest.raises(ValueError):
        prolog.report_result("p", 1, "maybe")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        prolog.create_plan(TASK, maxlen=-1)


def test_operators_and_similarity(prolog: artprof.Prolog) -> None:
    ranking = prolog.operators("artprof:PickingUpAnObject", "artprof:Apple")
    best = ranking["operators"][0]
    assert best["operator"] == A + "pickingUpOrange" and not best["exact"]
    sim = prolog.similarity("artprof:Apple", "artprof:Orange")
    assert 0.5 < sim["similarity"] < 1.0
    assert {f["feature"] for f in sim["features"]}
    with pytest.raises(artprof.NotFoundError):
        prolog.similarity("artprof:NoSuchThing", "artprof:Orange")


def test_clear_graph_and_perception_service(prolog: artprof.Prolog) -> None:
    prolog.post_detections(FRAME)
    assert prolog.clear_graph("abox")["removed"] > 0
    assert prolog.all_solutions("rdf(O, artprof:trackingId, _)") == []
    service = prolog.register_perception_service("cam", "http://127.0.0.1:9/detections")
    assert service["name"] == "cam" and service["method"] == "GET"


async def test_the_async_twin(url: str) -> None:
    async with artprof.AsyncProlog(url) as prolog:
        for plan in await prolog.list_plans():
            await prolog.delete_plan(plan["id"])
        await prolog.clear_graph("abox")
        await prolog.post_detections(FRAME)
        await prolog.assert_triples(FACTS)
        created = await prolog.create_plan(TASK, retries=1)
        assert created["retries"] == 1
        step = await prolog.next_action(created["id"])
        after = await prolog.report_result(created["id"], step["step"], "failed")
        assert after["attempt"] == 2
        assert (await prolog.get_plan(created["id"]))["history"][0]["status"] == "failed"
        ranking = await prolog.operators("artprof:PickingUpAnObject", "artprof:Cup")
        assert ranking["operators"][0]["exact"]
        assert (await prolog.similarity("artprof:Cup", "artprof:Cup"))["similarity"] > 0.99
        await prolog.register_perception_service("cam", "http://127.0.0.1:9/x")
        await prolog.delete_plan(created["id"])
        with pytest.raises(artprof.NotFoundError):
            await prolog.next_action(created["id"])


def test_the_client_imports_without_the_server_or_the_simulator() -> None:
    code = (
        "import sys, artprof, artprof.cli, artprof.plots;"
        "bad = [m for m in ('artprof_server', 'artprof_bridge', 'pybullet', 'matplotlib')"
        " if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stdout + result.stderr
