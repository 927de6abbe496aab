"""The json_prolog mirror over HTTP, in-process."""

from __future__ import annotations

import httpx

FRUIT = "http://artprof.org/ontology#Fruit"
APPLE = "http://artprof.org/ontology#Apple"


async def _assert_apples(client: httpx.AsyncClient, n: int) -> None:
    triples = [
        {
            "subject": f"http://artprof.org/kb/apple_{i}",
            "predicate": "rdf:type",
            "object": "artprof:Apple",
        }
        for i in range(n)
    ]
    r = await client.post("/triples", json={"triples": triples})
    assert r.status_code == 200, r.text
    assert r.json() == {"added": n, "removed": 0}


async def test_run_query_returns_solutions_and_more(client: httpx.AsyncClient) -> None:
    await _assert_apples(client, 3)
    r = await client.post(
        "/query", json={"query": "rdfs_individual_of(X, artprof:'Fruit')", "limit": 2}
    )
    assert r.status_code == 200
    body = r.json()
    assert len(body["solutions"]) == 2 and body["more"] is True
    r = await client.post("/query", json={"query": "rdfs_individual_of(X, artprof:'Fruit')"})
    assert sorted(s["X"] for s in r.json()["solutions"]) == [
        f"http://artprof.org/kb/apple_{i}" for i in range(3)
    ]
    assert r.json()["more"] is False


async def test_once_with_no_solution_is_an_empty_list(client: httpx.AsyncClient) -> None:
    r = await client.post(
        "/query", json={"query": "rdf(X, rdf:type, artprof:'Unicorn')", "limit": 1}
    )
    # no solution, and a warning that the class is nowhere (a typo would read the same)
    assert r.json() == {
        "solutions": [],
        "more": False,
        "warnings": ["artprof:Unicorn is not mentioned anywhere"],
    }


async def test_underscore_variables_are_not_returned(client: httpx.AsyncClient) -> None:
    r = await client.post("/query", json={"query": "X = 1, _Hidden = 2"})
    assert r.json()["solutions"] == [{"X": 1}]


async def test_incremental_query_protocol(client: httpx.AsyncClient) -> None:
    await _assert_apples(client, 5)
    r = await client.post(
        "/queries", json={"query": "rdfs_individual_of(X, artprof:'Fruit')", "id": "fruit"}
    )
    assert r.status_code == 201 and r.json() == {"id": "fruit", "ok": True, "message": ""}
    r = await client.post("/queries", json={"query": "true", "id": "fruit"})
    assert r.status_code == 409 and r.json()["error"] == "query_id_in_use"
    first = (await client.post("/queries/fruit/next")).json()
    assert first["status"] == "OK" and "X" in first["solution"]
    rest = (await client.post("/queries/fruit/next", params={"n": 10})).json()
    assert rest["status"] == "OK" and len(rest["solutions"]) == 4
    assert (await client.post("/queries/fruit/next")).json() == {"status": "NO_SOLUTION"}
    assert (await client.delete("/queries/fruit")).json() == {"finished": 1}
    gone = await client.post("/queries/fruit/next")
    assert gone.status_code == 404
    assert gone.json()["error"] == "WRONG_ID" and gone.json()["status"] == "WRONG_ID"


async def test_all_mode_computes_everything_up_front(client: httpx.AsyncClient) -> None:
    r = await client.post("/queries", json={"query": "between(1, 3, X)", "mode": "all"})
    qid = r.json()["id"]
    got = [(await client.post(f"/queries/{qid}/next")).json() for _ in range(4)]
    assert [g.get("solution") for g in got] == [{"X": 1}, {"X": 2}, {"X": 3}, None]
    assert got[-1]["status"] == "NO_SOLUTION"


async def test_finish_all(client: httpx.AsyncClient) -> None:
    for i in range(3):
        await client.post("/queries", json={"query": "member(X, [a,b])", "id": f"m{i}"})
    assert (await client.delete("/queries")).json() == {"finished": 3}
    assert (await client.post("/queries/m0/next")).status_code == 404


async def test_syntax_error_has_line_and_column(client: httpx.AsyncClient) -> None:
    r = await client.post("/query", json={"query": "member(X,\n  [a, b)"})
    assert r.status_code == 400
    body = r.json()
    assert body["error"] == "syntax_error"
    assert body["details"]["line"] == 2 and body["details"]["column"] >= 1
    r = await client.post("/queries", json={"query": "foo(("})
    assert r.status_code == 400 and r.json()["error"] == "syntax_error"


async def test_unknown_predicate_and_wrong_arity_are_named(client: httpx.AsyncClient) -> None:
    r = await client.post("/query", json={"query": "no_such_predicate(X)"})
    assert r.status_code == 400
    assert r.json()["error"] == "unknown_predicate"
    assert r.json()["details"]["predicate"] == "no_such_predicate/1"
    r = await client.post("/queries", json={"query": "member(X, [a], extra)"})
    assert r.status_code == 400 and r.json()["details"]["predicate"] == "member/3"


async def test_runaway_query_is_stopped_by_the_time_limit(client: httpx.AsyncClient) -> None:
    r = await client.post("/rules", params={"source": "loop"}, content="loop :- loop.\n")
    assert r.status_code == 200 and r.json()["predicates"] == ["loop/0"]
    r = await client.post("/query", json={"query": "loop"})
    assert r.status_code == 400
    assert r.json()["error"] == "time_limit_exceeded"
    assert r.json()["status"] == "QUERY_FAILED"
    assert (await client.get("/health")).json()["status"] == "ok"


async def test_strict_models_reject_wrong_types(client: httpx.AsyncClient) -> None:
    for body in ({"query": 5}, {"query": "true", "limit": "3"}, {"query": "true", "extra": 1}, {}):
        r = await client.post("/query", json=body)
        assert r.status_code == 422, body
        assert r.json()["error"] == "validation_error"
    r = await client.post("/queries", json={"query": "true", "mode": "sometimes"})
    assert r.status_code == 422


async def test_rules_are_applied_whole_or_not_at_all(client: httpx.AsyncClient) -> None:
    text = "good(1).\ngood(2).\nbad(X :- .\n"
    r = await client.post("/rules", params={"source": "mine"}, content=text)
    assert r.status_code == 400
    assert r.json()["error"] == "syntax_error" and r.json()["details"]["line"] == 3
    r = await client.post("/query", json={"query": "good(X)"})
    assert r.json()["error"] == "unknown_predicate"
    r = await client.post("/rules", params={"source": "mine"}, content="good(1).\ngood(2).\n")
    assert r.json()["predicates"] == ["good/1"]
    assert len((await client.post("/query", json={"query": "good(X)"})).json()["solutions"]) == 2


async def test_every_query_reply_carries_the_goal_s_warnings(client: httpx.AsyncClient) -> None:
    warning = "artprof:Aple is not mentioned anywhere; did you mean artprof:Apple?"
    r = await client.post("/query", json={"query": "rdfs_individual_of(X, artprof:'Aple')"})
    assert r.json() == {"solutions": [], "more": False, "warnings": [warning]}
    r = await client.post("/queries", json={"query": "rdfs_subclass_of(X, artprof:'Aple')"})
    assert r.status_code == 201
    opened = r.json()
    assert opened["warnings"] == [warning]
    # one solution (the fast path) and n of them (the route): the same field both ways
    r = await client.post(f"/queries/{opened['id']}/next")
    assert r.json() == {
        "status": "OK",
        "solution": {"X": "http://artprof.org/ontology#Aple"},
        "warnings": [warning],
    }
    r = await client.post(f"/queries/{opened['id']}/next", params={"n": 2})
    assert r.json() == {"status": "NO_SOLUTION", "solutions": [], "warnings": [warning]}


async def test_replies_without_anything_to_warn_about_have_no_warnings_field(
    client: httpx.AsyncClient,
) -> None:
    r = await client.post("/query", json={"query": "rdfs_subclass_of(artprof:'Apple', C)"})
    assert "warnings" not in r.json() and r.json()["solutions"]
    opened = (await client.post("/queries", json={"query": "member(X, [a])"})).json()
    assert opened == {"id": opened["id"], "ok": True, "message": ""}
    r = await client.post(f"/queries/{opened['id']}/next")
    assert r.json() == {"status": "OK", "solution": {"X": "a"}}


async def test_an_unknown_predicate_names_the_nearest_in_the_error_body(
    client: httpx.AsyncClient,
) -> None:
    for path in ("/query", "/queries"):
        r = await client.post(path, json={"query": "rdfs_subclas_of(X, artprof:'Fruit')"})
        assert r.status_code == 400
        body = r.json()
        assert body["error"] == "unknown_predicate"
        assert body["details"]["suggestions"][0] == "rdfs_subclass_of/2"
        assert "did you mean rdfs_subclass_of/2" in body["message"]
