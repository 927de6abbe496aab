"""GET /operators and GET /similarity: the paper's Table 3 and Table 4 over HTTP."""

from __future__ import annotations

import httpx
import pytest

A = "http://artprof.org/ontology#"


@pytest.mark.parametrize(
    ("obj", "expected", "exact"),
    [
        ("Orange", "pickingUpOrange", True),
        ("Cup", "pickingUpCup", True),
        ("Football", "pickingUpFootball", True),
        ("Apple", "pickingUpOrange", False),
        ("WaterBottle", "pickingUpCup", False),
        ("Watermelon", "pickingUpFootball", False),
    ],
)
async def test_table_4_operator_selection(
    client: httpx.AsyncClient, obj: str, expected: str, exact: bool
) -> None:
    r = await client.get(
        "/operators", params={"action": "artprof:PickingUpAnObject", "object": f"artprof:{obj}"}
    )
    assert r.status_code == 200, r.text
    best = r.json()["operators"][0]
    assert best["operator"] == A + expected
    assert best["exact"] is exact
    assert best["serviceName"]
    sims = [op["similarity"] for op in r.json()["operators"]]
    assert sims == sorted(sims, reverse=True)


async def test_similarity_explains_table_3(client: httpx.AsyncClient) -> None:
    r = await client.get("/similarity", params={"a": "artprof:Apple", "b": "artprof:Orange"})
    body = r.json()
    assert round(body["similarity"], 2) == 0.95 and body["k"] == 0.3 and body["sum"] == 10
    by_name = {f["feature"]: f for f in body["features"]}
    assert by_name["shape"]["score"] == 4 and by_name["category"]["score"] == 0
    r = await client.get("/similarity", params={"a": "artprof:Apple", "b": "artprof:WaterBottle"})
    assert round(r.json()["similarity"], 2) == 0.14


async def test_operator_added_as_triples_is_ranked_at_once(client: httpx.AsyncClient) -> None:
    triples = [
        {
            "subject": "artprof:pickingUpApple",
            "predicate": "rdf:type",
            "object": "artprof:Algorithm",
        },
        {
            "subject": "artprof:pickingUpApple",
            "predicate": "artprof:operatorAction",
            "object": "artprof:PickingUpAnObject",
        },
        {
            "subject": "artprof:pickingUpApple",
            "predicate": "artprof:objectActedOn",
            "object": "artprof:Apple",
        },
        {
            "subject": "artprof:pickingUpApple",
            "predicate": "artprof:serviceName",
            "object": {"value": "pick_top"},
        },
    ]
    assert (await client.post("/triples", json={"triples": triples})).status_code == 200
    r = await client.get(
        "/operators", params={"action": "artprof:PickingUpAnObject", "object": "artprof:Apple"}
    )
    best = r.json()["operators"][0]
    assert best["operator"] == A + "pickingUpApple" and best["exact"] is True


async def test_unknown_iris_and_actions_without_operators_are_404(
    client: httpx.AsyncClient,
) -> None:
    r = await client.get(
        "/operators", params={"action": "artprof:PickingUpAnObject", "object": "artprof:Unicorn"}
    )
    assert r.status_code == 404 and "Unicorn" in r.json()["message"]
    r = await client.get(
        "/operators", params={"action": "artprof:Dancing", "object": "artprof:Apple"}
    )
    assert r.status_code == 404
    r = await client.get("/similarity", params={"a": "artprof:Apple", "b": "not an iri"})
    assert r.status_code == 400 and r.json()["error"] == "invalid_term"


async def test_limit_returns_only_the_best(client: httpx.AsyncClient) -> None:
    params = {"action": "artprof:PickingUpAnObject", "object": "artprof:Apple", "limit": 1}
    r = await client.get("/operators", params=params)
    assert [op["operator"] for op in r.json()["operators"]] == [A + "pickingUpOrange"]
