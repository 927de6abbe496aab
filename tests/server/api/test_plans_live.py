"""Dynamic task planning against a real uvicorn on 127.0.0.1: scene 4 end to end, and two
plans driven from two threads at once (each plan has its own lock and state)."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from live_server import running_server

from artprof_server.config import Settings

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "planning"))
from planning_world import World, scene
from test_plans import SCENES, TASK


@pytest.fixture(scope="module")
def base_url() -> Iterator[str]:
    with running_server(Settings(query_time_limit=2.0)) as server:
        yield server.url


def drive(http: httpx.Client, world: World, plan_id: str) -> dict[str, Any]:
    state = http.get(f"/plans/{plan_id}/next").json()
    for _ in range(40):
        if state["done"]:
            return state
        reply = http.post(
            f"/plans/{plan_id}/actions/{state['step']}/result",
            json=world.result(world.execute(state)),
        )
        assert reply.status_code == 200, reply.text
        state = reply.json()
    raise AssertionError(world.log)


def test_scene_4_over_real_http(base_url: str) -> None:
    world = scene(4)
    with httpx.Client(base_url=base_url, timeout=30) as http:
        assert http.post("/detections", json=world.detections()).status_code == 200
        assert http.post("/triples", json={"triples": world.facts()}).status_code == 200
        reply = http.post("/plans", json={"task": TASK})
        assert reply.status_code == 201
        plan_id = reply.json()["id"]
        final = drive(http, world, plan_id)
        assert final["status"] == "succeeded"
        assert world.log == SCENES[4]
        detail = http.get(f"/plans/{plan_id}").json()
        assert [h["depth"] for h in detail["history"]] == [2, 1, 2, 1, 0, 1, 0]
        assert http.delete(f"/plans/{plan_id}").status_code == 200


def test_two_plans_from_two_threads(base_url: str) -> None:
    """Two plans polled and poked with wrong-step results from two threads at once:
    each sees only its own, unchanged current step; neither is advanced."""
    world = scene(1)
    with httpx.Client(base_url=base_url, timeout=30) as http:
        assert http.post("/detections", json=world.detections()).status_code == 200
        assert http.post("/triples", json={"triples": world.facts()}).status_code == 200
        ids = [http.post("/plans", json={"task": TASK}).json()["id"] for _ in range(2)]
    seen: dict[str, list[tuple[int, str]]] = {plan_id: [] for plan_id in ids}
    errors: list[BaseException] = []

    def poll(plan_id: str) -> None:
        try:
            with httpx.Client(base_url=base_url, timeout=30) as http:
                for _ in range(20):
                    state = http.get(f"/plans/{plan_id}/next").json()
                    seen[plan_id].append((state["step"], state["action"]["iri"]))
                    # a wrong step number must never advance the plan
                    reply = http.post(
                        f"/plans/{plan_id}/actions/{state['step'] + 1}/result",
                        json={"status": "succeeded"},
                    )
                    assert reply.status_code == 409
        except BaseException as exc:  # collected and re-raised in the main thread
            errors.append(exc)

    threads = [threading.Thread(target=poll, args=(plan_id,)) for plan_id in ids]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors, errors
    first, second = (set(seen[plan_id]) for plan_id in ids)
    assert len(first) == len(second) == 1  # each saw only its own, unchanged step 1
    assert first != second
    with httpx.Client(base_url=base_url, timeout=30) as http:
        for plan_id in ids:
            assert http.delete(f"/plans/{plan_id}").status_code == 200
