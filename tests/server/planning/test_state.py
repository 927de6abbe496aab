"""Plans are knowledge (server/planning/state.py): a plan survives a restart on the
SQLite store and goes on as if nothing happened; a plan step is one transaction (a step
that fails part-way leaves nothing of itself, not even its detections)."""

from __future__ import annotations

import json
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest

from artprof_server.api.app import create_app
from artprof_server.config import Settings

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from planning_world import World, scene
from store_support import assert_sqlite_sound

TASK = "artprof:TakeAnAppleToPlate"


@asynccontextmanager
async def server(settings: Settings) -> AsyncIterator[httpx.AsyncClient]:
    """The app as ``artprof-server`` builds it; closed (as at shutdown) on exit."""
    app = create_app(settings)
    services = app.state.services
    transport = httpx.ASGITransport(app=app)
    try:
        async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as c:
            yield c
    finally:
        services.close()


async def begin(http: httpx.AsyncClient, world: World) -> str:
    assert (await http.post("/detections", json=world.detections())).status_code == 200
    assert (await http.post("/triples", json={"triples": world.facts()})).status_code == 200
    created = await http.post("/plans", json={"task": TASK})
    assert created.status_code == 201, created.text
    return created.json()["id"]


async def step(http: httpx.AsyncClient, world: World, plan_id: str) -> dict[str, Any]:
    """Execute the current step in the world and report it; the next state."""
    state = (await http.get(f"/plans/{plan_id}/next")).json()
    assert not state["done"], state
    ok = world.execute(state)
    reply = await http.post(
        f"/plans/{plan_id}/actions/{state['step']}/result", json=world.result(ok)
    )
    assert reply.status_code == 200, reply.text
    return reply.json()


async def finish(http: httpx.AsyncClient, world: World, plan_id: str) -> dict[str, Any]:
    for _ in range(40):
        state = (await http.get(f"/plans/{plan_id}/next")).json()
        if state["done"]:
            return state
        await step(http, world, plan_id)
    raise AssertionError(f"the plan did not end: {world.log}")


async def rules(http: httpx.AsyncClient, text: str) -> httpx.Response:
    """Consult ``text`` as the rule source "broken" (posting it again replaces it)."""
    return await http.post(
        "/rules", content=text, headers={"content-type": "text/plain"}, params={"source": "broken"}
    )


def comparable(detail: dict[str, Any]) -> dict[str, Any]:
    """A plan's detail without the wall-clock times, its id written ID (in every IRI)."""
    history = [
        {k: v for k, v in h.items() if k not in ("issued_at", "reported_at")}
        for h in detail["history"]
    ]
    text = json.dumps({**detail, "created": None, "history": history})
    return json.loads(text.replace(detail["id"], "ID"))


@pytest.mark.parametrize("cut_after", [0, 1, 3, 5])
async def test_a_plan_survives_a_restart_and_ends_as_it_would_have(
    tmp_path: Path, cut_after: int
) -> None:
    """Scene 4 (two nested pre-action levels, seven steps), the server restarted after
    ``cut_after`` reported steps: the plan reads the same after the restart, and the
    rest of the run issues the steps an uninterrupted run issues."""
    async with server(Settings(query_time_limit=5.0)) as http:
        reference_world = scene(4)
        reference = await begin(http, reference_world)
        assert (await finish(http, reference_world, reference))["status"] == "succeeded"
        expected = comparable((await http.get(f"/plans/{reference}")).json())

    settings = Settings(store="sqlite", store_path=tmp_path / "kb.sqlite3", query_time_limit=5.0)
    world = scene(4)
    async with server(settings) as http:
        plan_id = await begin(http, world)
        for _ in range(cut_after):
            await step(http, world, plan_id)
        before = (await http.get(f"/plans/{plan_id}")).json()
    assert_sqlite_sound(tmp_path / "kb.sqlite3")
    async with server(settings) as http:
        after = (await http.get(f"/plans/{plan_id}")).json()
        assert after == before
        listed = (await http.get("/plans")).json()
        assert [p["id"] for p in listed["plans"]] == [plan_id]
        assert (await finish(http, world, plan_id))["status"] == "succeeded"
        detail = (await http.get(f"/plans/{plan_id}")).json()
    assert comparable(detail) == expected
    assert world.log == reference_world.log


async def test_a_step_that_fails_part_way_leaves_nothing_of_itself() -> None:
    """The effects of the first step are broken (an action_effect/2 answer with a
    variable): the report is refused, and neither its detections (a new cup), nor its
    facts, nor any status change of the plan is in the knowledge. Fixed, the same
    report goes through."""
    async with server(Settings(query_time_limit=5.0)) as http:
        world = scene(1)
        plan_id = await begin(http, world)
        before_plans = (
            await http.post(
                "/query", json={"query": "findall(S-P-O, rdf(S, P, O, plans), L0), msort(L0, L)"}
            )
        ).json()["solutions"][0]["L"]
        state = (await http.get(f"/plans/{plan_id}/next")).json()
        broken = await rules(
            http, "effect(artprof:'PickingUpAnObject', _, add(_, artprof:holds, _))."
        )
        assert broken.status_code == 200, broken.text
        ok = world.execute(state)
        result = world.result(ok)
        cup = {
            "header": {"frame_id": "map", "stamp": {"sec": 99, "nanosec": 0}},
            "detections": [
                {
                    "results": [{"hypothesis": {"class_id": "cup", "score": 0.9}}],
                    "bbox": {
                        "center": {"position": {"x": 4.0, "y": 4.0, "z": 0.8}},
                        "size": {"x": 0.1, "y": 0.1, "z": 0.1},
                    },
                }
            ],
        }
        result["detections"]["detections"] += cup["detections"]
        result["facts"].append(
            {
                "subject": "artprof:robot_1",
                "predicate": "artprof:batteryLevel",
                "object": {"value": 0.5, "datatype": "xsd:double"},
            }
        )
        refused = await http.post(f"/plans/{plan_id}/actions/{state['step']}/result", json=result)
        assert refused.status_code == 400, refused.text
        assert "add effect with a variable" in refused.json()["message"]
        cups = await http.post("/query", json={"query": "rdfs_individual_of(C, artprof:'Cup')"})
        assert cups.json()["solutions"] == []
        battery = await http.post(
            "/query", json={"query": "rdf(artprof:robot_1, artprof:batteryLevel, B)"}
        )
        assert battery.json()["solutions"] == []
        after_plans = (
            await http.post(
                "/query", json={"query": "findall(S-P-O, rdf(S, P, O, plans), L0), msort(L0, L)"}
            )
        ).json()["solutions"][0]["L"]
        assert after_plans == before_plans
        assert (await http.get(f"/plans/{plan_id}/next")).json() == state
        fixed = await rules(http, "no_broken_effect.")
        assert fixed.status_code == 200, fixed.text
        accepted = await http.post(f"/plans/{plan_id}/actions/{state['step']}/result", json=result)
        assert accepted.status_code == 200, accepted.text
        cups = await http.post("/query", json={"query": "rdfs_individual_of(C, artprof:'Cup')"})
        assert len(cups.json()["solutions"]) == 1
