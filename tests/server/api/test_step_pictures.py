"""Pictures of executed plan steps: PUT by the robot, GET for the console."""

from __future__ import annotations

import sys
from collections.abc import AsyncIterator
from pathlib import Path

import httpx
import pytest

from artprof_server.api.app import create_app
from artprof_server.config import Settings
from artprof_server.planning.pictures import PNG_SIGNATURE

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "planning"))
from planning_world import scene
from test_plans import TASK, observe, run_plan

PNG = PNG_SIGNATURE + b"\x00" * 64


@pytest.fixture
async def http_small() -> AsyncIterator[httpx.AsyncClient]:
    app = create_app(Settings(query_time_limit=2.0, step_pictures_bytes=2048))
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as c:
        yield c


async def ran_scene_1(http: httpx.AsyncClient) -> str:
    world = scene(1)
    await observe(http, world)
    plan_id = (await http.post("/plans", json={"task": TASK})).json()["id"]
    await run_plan(http, world, plan_id)
    return plan_id


async def test_a_step_picture_is_kept_and_served(http_small: httpx.AsyncClient) -> None:
    plan_id = await ran_scene_1(http_small)
    url = f"/plans/{plan_id}/steps/1/picture"
    assert (await http_small.get(url)).status_code == 404
    put = await http_small.put(url, content=PNG, headers={"content-type": "image/png"})
    assert put.status_code == 200, put.text
    assert put.json() == {"plan": plan_id, "step": 1, "bytes": len(PNG)}
    got = await http_small.get(url)
    assert got.status_code == 200
    assert got.headers["content-type"] == "image/png"
    assert got.content == PNG


async def test_bad_pictures_are_refused_and_change_nothing(http_small: httpx.AsyncClient) -> None:
    plan_id = await ran_scene_1(http_small)
    url = f"/plans/{plan_id}/steps/2/picture"
    not_png = await http_small.put(url, content=b"GIF89a....")
    assert not_png.status_code == 400
    assert "PNG" in not_png.json()["message"]
    too_big = await http_small.put(url, content=PNG_SIGNATURE + b"\x00" * 4096)
    assert too_big.status_code == 400
    assert "larger than 2048 bytes" in too_big.json()["message"]
    unreported = await http_small.put(f"/plans/{plan_id}/steps/99/picture", content=PNG)
    assert unreported.status_code == 404
    assert "no executed step 99" in unreported.json()["message"]
    unknown_plan = await http_small.put("/plans/nosuchplan/steps/1/picture", content=PNG)
    assert unknown_plan.status_code == 404
    assert (await http_small.get(url)).status_code == 404


async def test_oldest_pictures_go_first_beyond_the_byte_budget(
    http_small: httpx.AsyncClient,
) -> None:
    plan_id = await ran_scene_1(http_small)
    big = PNG_SIGNATURE + b"\x01" * 900  # three of these exceed the 2048-byte budget
    for step in (1, 2, 3):
        reply = await http_small.put(f"/plans/{plan_id}/steps/{step}/picture", content=big)
        assert reply.status_code == 200
    assert (await http_small.get(f"/plans/{plan_id}/steps/1/picture")).status_code == 404
    assert (await http_small.get(f"/plans/{plan_id}/steps/3/picture")).content == big


async def test_a_forgotten_plan_serves_no_picture(http_small: httpx.AsyncClient) -> None:
    plan_id = await ran_scene_1(http_small)
    url = f"/plans/{plan_id}/steps/1/picture"
    assert (await http_small.put(url, content=PNG)).status_code == 200
    assert (await http_small.delete(f"/plans/{plan_id}")).status_code == 200
    assert (await http_small.get(url)).status_code == 404
