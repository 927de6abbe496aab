"""Roles over real HTTP: every operation of the served OpenAPI document, tried with no
token, an unknown token and a real token of each role, on a real uvicorn.

The operations come from the spec the server serves, so a new route is tried without
anyone listing it here; its role comes from its ``x-artprof-role`` extension, and the
policy below says which roles the issue allows for it.
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import websockets
from live_server import LiveServer, running_server

from artprof_server.config import Settings

TOKENS = {"role-read-token": "read", "role-write-token": "write", "role-admin-token": "admin"}
BY_ROLE = {role: token for token, role in TOKENS.items()}
RANK = {"public": 0, "read": 1, "write": 2, "admin": 3}
METHODS = ("get", "post", "put", "patch", "delete")

# The role of every operation that is not a GET (GETs are read, /health public), as the
# issue lays them out. A new operation must be added here: someone decides its role.
POLICY = {
    "runQuery": "read",
    "createQuery": "read",
    "nextSolution": "read",
    "finishQuery": "read",
    "sparqlQueryPost": "read",
    # a subscription's goal is evaluated with the read role; a token sees only its own
    "createSubscription": "read",
    "deleteSubscription": "read",  # an update in it needs write (admin to manage graphs)
    "putGraph": "write",
    "postGraph": "write",
    "assertTriples": "write",
    "retractTriples": "write",
    "postDetections": "write",
    "createPlan": "write",
    "reportResult": "write",
    "deletePlan": "write",
    "putStepPicture": "write",
    "finishAllQueries": "admin",
    "loadOntology": "admin",
    "loadRules": "admin",
    "clearGraph": "admin",
    "deleteGraph": "admin",
    "registerPerceptionService": "admin",
    "removePerceptionService": "admin",
    "registerPrefix": "admin",
}
# /health and /metrics hold counters, no knowledge: open like the liveness probe.
PUBLIC = {"health", "metrics"}

# Values for path parameters; what matters is reaching the route's guard.
PATH_VALUES = {"graph": "abox", "step": "1"}


@pytest.fixture(scope="module", params=[True, False], ids=["fast-path", "routes-only"])
def server(request: pytest.FixtureRequest) -> Iterator[LiveServer]:
    """With and without the fast path (artprof_server.api.fastpath), which answers
    POST /query and POST /queries/{id}/next itself: both must enforce the same roles."""
    settings = Settings(query_time_limit=1.0, tokens=TOKENS, hot_paths=request.param)
    with running_server(settings) as live:
        yield live


@pytest.fixture(scope="module")
def spec(server: LiveServer) -> dict[str, Any]:
    # open without a token, as documented; built on first use (slow on a loaded machine)
    reply = httpx.get(server.url + "/openapi.json", timeout=120)
    assert reply.status_code == 200
    return reply.json()


def operations(spec: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    return [
        (method, path, op)
        for path, item in spec["paths"].items()
        for method, op in item.items()
        if method in METHODS
    ]


def request_for(method: str, path: str, op: dict[str, Any]) -> dict[str, Any]:
    """A request reaching the operation: path parameters filled, required query
    parameters given, no body (the guard runs before the body is validated)."""
    url = path
    params = {}
    for parameter in op.get("parameters", []):
        if parameter["in"] == "path":
            value = PATH_VALUES.get(parameter["name"], "no-such-thing")
            url = url.replace("{" + parameter["name"] + "}", value)
        elif parameter["in"] == "query" and parameter.get("required"):
            params[parameter["name"]] = "artprof:Cup"
    return {"method": method.upper(), "url": url, "params": params}


def test_every_operation_declares_the_role_the_policy_gives(spec: dict[str, Any]) -> None:
    for method, path, op in operations(spec):
        declared = op.get("x-artprof-role")
        assert declared in RANK, f"{method} {path} declares no x-artprof-role"
        if op["operationId"] in PUBLIC:
            expected = "public"
        elif method == "get":
            expected = "read"
        else:
            assert op["operationId"] in POLICY, (
                f"{op['operationId']} ({method} {path}) is new: add its role to POLICY"
            )
            expected = POLICY[op["operationId"]]
        assert declared == expected, f"{op['operationId']}: {declared} != {expected}"


def test_every_operation_with_every_token(server: LiveServer, spec: dict[str, Any]) -> None:
    tried = 0
    with httpx.Client(base_url=server.url, timeout=30) as client:
        for method, path, op in operations(spec):
            needed = op["x-artprof-role"]
            request = request_for(method, path, op)
            name = f"{op['operationId']} ({method} {path})"
            for token in (None, "not-a-known-token"):
                headers = {"Authorization": f"Bearer {token}"} if token else {}
                reply = client.request(**request, headers=headers)
                if needed == "public":
                    assert reply.status_code == 200, name
                    continue
                assert reply.status_code == 401, f"{name} without a good token"
                assert reply.json()["error"] == "unauthorized"
                assert reply.headers["www-authenticate"] == "Bearer"
                if token:
                    assert token not in reply.text
            for role, token in BY_ROLE.items():
                reply = client.request(**request, headers={"Authorization": f"Bearer {token}"})
                tried += 1
                assert token not in reply.text, f"{name} echoed the token"
                if RANK[role] >= RANK[needed]:
                    assert reply.status_code not in (401, 403), f"{name} refused {role}"
                    assert reply.status_code < 500, f"{name}: {reply.text}"
                else:
                    assert reply.status_code == 403, f"{name} let {role} through"
                    body = reply.json()
                    assert body["error"] == "forbidden"
                    assert body["details"]["required_role"] == needed
                    assert needed in body["message"]
    assert tried >= 3 * 20  # every operation of the spec, with each role


def _auth(role: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {BY_ROLE[role]}"}


def test_roles_really_do_their_work(server: LiveServer) -> None:
    triple = {"subject": "artprof:roleCup", "predicate": "rdf:type", "object": "artprof:Cup"}
    with httpx.Client(base_url=server.url, timeout=30) as client:
        assert client.get("/prefixes", headers=_auth("read")).status_code == 200
        denied = client.post("/triples", json={"triples": [triple]}, headers=_auth("read"))
        assert denied.status_code == 403
        added = client.post("/triples", json={"triples": [triple]}, headers=_auth("write"))
        assert added.status_code == 200 and added.json()["added"] == 1
        prefix = {"prefix": "roles", "iri": "http://example.org/roles#"}
        assert client.post("/prefixes", json=prefix, headers=_auth("write")).status_code == 403
        assert client.post("/prefixes", json=prefix, headers=_auth("admin")).status_code == 200


@pytest.mark.parametrize(
    ("goal", "needed"),
    [
        ("rdf_assert(artprof:roleA, rdf:type, artprof:Cup)", "write"),
        ("assertz(role_fact(1))", "write"),
        ("retract((precondition(A, B, C) :- D))", "write"),
        ("rdf_register_prefix(rolex, 'http://example.org/x#')", "admin"),
    ],
)
def test_side_effects_need_their_role_before_the_goal_runs(
    server: LiveServer, goal: str, needed: str
) -> None:
    before = len(server.services.kb)
    rules_before = server.services.engine.predicates()
    for endpoint in ("/query", "/queries"):
        reply = httpx.post(server.url + endpoint, json={"query": goal}, headers=_auth("read"))
        assert reply.status_code == 403, reply.text
        assert reply.json()["details"]["required_role"] == needed
    assert len(server.services.kb) == before
    assert server.services.engine.predicates() == rules_before
    assert len(server.services.queries) == 0


def test_a_goal_built_at_run_time_is_stopped_at_the_write(server: LiveServer) -> None:
    before = len(server.services.kb)
    iri = "'http://artprof.org/ontology#roleB'"
    goal = f"G =.. [rdf_assert, {iri}, rdf:type, artprof:'Cup'], call(G)"
    reply = httpx.post(server.url + "/query", json={"query": goal}, headers=_auth("read"))
    assert reply.status_code == 403 and reply.json()["details"]["required_role"] == "write"
    assert len(server.services.kb) == before
    ok = httpx.post(server.url + "/query", json={"query": goal}, headers=_auth("write"))
    assert ok.status_code == 200 and len(server.services.kb) == before + 1


def test_queries_belong_to_the_token_that_opened_them(server: LiveServer) -> None:
    with httpx.Client(base_url=server.url, timeout=30) as client:
        opened = client.post(
            "/queries", json={"query": "member(X, [1, 2, 3])"}, headers=_auth("read")
        )
        assert opened.status_code == 201
        qid = opened.json()["id"]
        for other in ("write", "admin"):
            step = client.post(f"/queries/{qid}/next", headers=_auth(other))
            assert step.status_code == 404 and step.json()["status"] == "WRONG_ID"
            assert client.delete(f"/queries/{qid}", headers=_auth(other)).status_code == 404
        step = client.post(f"/queries/{qid}/next", headers=_auth("read"))
        assert step.json() == {"status": "OK", "solution": {"X": 1}}
        # another token may use the same client-chosen id: nothing leaks between them
        for role in ("read", "write"):
            mine = client.post(
                "/queries", json={"query": "X = 1", "id": "shared-id"}, headers=_auth(role)
            )
            assert mine.status_code == 201, mine.text
        assert client.delete(f"/queries/{qid}", headers=_auth("read")).status_code == 200
        finished = client.delete("/queries", headers=_auth("admin"))
        assert finished.json()["finished"] == 2  # every token's queries


def test_query_ids_are_not_guessable(server: LiveServer) -> None:
    ids = set()
    with httpx.Client(base_url=server.url, timeout=30) as client:
        for _ in range(20):
            reply = client.post("/queries", json={"query": "true"}, headers=_auth("read"))
            ids.add(reply.json()["id"])
        client.delete("/queries", headers=_auth("admin"))
    assert len(ids) == 20
    # 128 random bits each, in URL-safe base64: no counter, no shared prefix to walk
    assert all(len(qid) >= 22 for qid in ids)
    assert len({qid[:6] for qid in ids}) == 20


def test_the_detection_stream_needs_the_write_role(server: LiveServer) -> None:
    uri = f"ws://127.0.0.1:{server.port}/detections/stream"
    frame = json.dumps(
        {"header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "map"}, "detections": []}
    )

    async def attempt(token: str | None) -> tuple[int | None, dict | None]:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        try:
            async with websockets.connect(uri, additional_headers=headers) as ws:
                await ws.send(frame)
                return None, json.loads(await ws.recv())
        except websockets.exceptions.ConnectionClosed as exc:
            return (exc.rcvd.code if exc.rcvd else None), None
        except websockets.exceptions.InvalidStatus as exc:
            return exc.response.status_code, None

    for token in (None, "not-a-known-token", BY_ROLE["read"]):
        code, reply = asyncio.run(attempt(token))
        assert code in (403, 4401) and reply is None, token
    for role in ("write", "admin"):
        code, reply = asyncio.run(attempt(BY_ROLE[role]))
        assert code is None and reply is not None and reply["ok"], role


def test_the_asyncapi_document_is_open_and_what_the_sockets_enforce(server: LiveServer) -> None:
    """/asyncapi.json needs no token, like /openapi.json; the roles it gives the
    WebSockets are those the sockets enforce (the detection stream's just above)."""
    reply = httpx.get(server.url + "/asyncapi.json", timeout=120)
    assert reply.status_code == 200
    roles = {op_id: op["x-artprof-role"] for op_id, op in reply.json()["operations"].items()}
    assert roles["receiveDetections"] == "write"
    assert roles["receiveEventsMessage"] == "read"
    uri = f"ws://127.0.0.1:{server.port}/events?token="

    async def subscribe(token: str) -> dict | None:
        try:
            async with websockets.connect(uri + token) as ws:
                await ws.send(json.dumps({"subscribe": {"query": "true"}}))
                return json.loads(await ws.recv())
        except (websockets.exceptions.ConnectionClosed, websockets.exceptions.InvalidStatus):
            return None

    assert asyncio.run(subscribe("not-a-known-token")) is None
    answer = asyncio.run(subscribe(BY_ROLE["read"]))  # ?token=, as the document says
    assert answer is not None and "subscribed" in answer


def test_tokens_never_reach_the_logs(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG)
    settings = Settings(query_time_limit=1.0, tokens=TOKENS, access_log=True)
    with running_server(settings) as live, httpx.Client(base_url=live.url) as client:
        for token in (*TOKENS, "wrong-token-abc"):
            client.post(
                "/query",
                json={"query": "rdf_assert(a, b, c)"},
                headers={"Authorization": f"Bearer {token}"},
            )
            client.get("/nope", headers={"Authorization": f"Bearer {token}"})
    logged = "\n".join(r.getMessage() for r in caplog.records)
    assert logged  # the access log did record the requests
    for token in (*TOKENS, "wrong-token-abc"):
        assert token not in logged


def test_sparql_update_needs_write_and_graph_management_admin(server: LiveServer) -> None:
    def update(role: str, text: str) -> httpx.Response:
        return httpx.post(
            server.url + "/sparql",
            content=text,
            headers={
                "content-type": "application/sparql-update",
                "authorization": f"Bearer {BY_ROLE[role]}",
            },
        )

    insert = "INSERT DATA { GRAPH <http://ex/roles> { <http://ex/a> <http://ex/p> 1 } }"
    refused = update("read", insert)
    assert refused.status_code == 403 and refused.json()["details"]["required_role"] == "write"
    assert update("write", insert).status_code == 200
    drop = "DROP GRAPH <http://ex/roles>"
    refused = update("write", drop)
    assert refused.status_code == 403 and refused.json()["details"]["required_role"] == "admin"
    assert "DROP" in refused.json()["message"]
    assert update("admin", drop).status_code == 200


def test_changing_the_tboxs_triples_needs_admin_whichever_way(server: LiveServer) -> None:
    """Regression: a write token could not load an ontology or DELETE the TBox, but it
    could empty or change it through POST/DELETE /triples, PUT /store and SPARQL Update
    (an audit emptied it with PUT /store). Every way now needs admin; the ABox does not."""
    tbox = "urn:artprof:graph:tbox"
    triple = {
        "subject": "artprof:RoleTest",
        "predicate": "rdfs:subClassOf",
        "object": "artprof:Fruit",
    }
    size_before = tbox_size(server)

    def call(role: str, method: str, path: str, **options: Any) -> httpx.Response:
        headers = {"authorization": f"Bearer {BY_ROLE[role]}", **options.pop("headers", {})}
        return httpx.request(method, server.url + path, headers=headers, timeout=30, **options)

    def sparql(role: str, text: str) -> httpx.Response:
        return call(
            role,
            "POST",
            "/sparql",
            content=text,
            headers={"content-type": "application/sparql-update"},
        )

    refused = [
        call("write", "POST", "/triples", json={"triples": [triple], "graph": "tbox"}),
        call("write", "DELETE", "/triples", json={"triples": [triple], "graph": "tbox"}),
        call(
            "write",
            "PUT",
            "/store",
            params={"graph": tbox},
            content=b"",
            headers={"content-type": "text/turtle"},
        ),
        call(
            "write",
            "POST",
            "/store",
            params={"graph": tbox},
            content=b"<http://ex/a> <http://ex/p> <http://ex/b> .",
            headers={"content-type": "text/turtle"},
        ),
        sparql("write", f"INSERT DATA {{ GRAPH <{tbox}> {{ <http://ex/a> <http://ex/p> 1 }} }}"),
        sparql("write", f"DELETE WHERE {{ GRAPH <{tbox}> {{ ?s ?p ?o }} }}"),
        call(
            "write",
            "POST",
            "/query",
            json={
                "query": "rdf_assert(artprof:'RoleTest', rdfs:subClassOf, artprof:'Fruit', tbox)"
            },
        ),
    ]
    for answer in refused:
        assert answer.status_code == 403, answer.text
        assert answer.json()["details"]["required_role"] == "admin", answer.text
    assert tbox_size(server) == size_before  # nothing changed
    # the ABox stays a write token's
    assert call("write", "POST", "/triples", json={"triples": [triple]}).status_code == 200
    assert sparql("write", "DELETE WHERE { artprof:RoleTest ?p ?o }").status_code == 200
    # an admin may
    added = call("admin", "POST", "/triples", json={"triples": [triple], "graph": "tbox"})
    assert added.status_code == 200 and added.json()["added"] == 1
    removed = call("admin", "DELETE", "/triples", json={"triples": [triple], "graph": "tbox"})
    assert removed.status_code == 200 and removed.json()["removed"] == 1
    assert tbox_size(server) == size_before


def tbox_size(server: LiveServer) -> int:
    graphs = httpx.get(
        server.url + "/graphs", headers={"authorization": f"Bearer {BY_ROLE['read']}"}
    ).json()["graphs"]
    return next(g["triples"] for g in graphs if g["name"] == "tbox")


def test_the_shipped_rules_survive_every_role(server: LiveServer) -> None:
    """Issue 10: retract((precondition(A,B,C) :- D)) wiped the planning rules for everyone.
    They are static now: even an admin's goal gets permission_error and they stay."""
    before = [p for p in server.services.engine.predicates() if p["name"] == "precondition"]
    for role in ("write", "admin"):
        reply = httpx.post(
            server.url + "/query",
            json={"query": "retract((precondition(A, B, C) :- D))"},
            headers=_auth(role),
        )
        assert reply.status_code == 400, reply.text
        body = reply.json()
        assert body["error"] == "permission_error"
        assert body["details"]["error"] == {
            "term": [
                "error",
                {
                    "term": [
                        "permission_error",
                        "modify",
                        "static_procedure",
                        {"term": ["/", "precondition", 3]},
                    ]
                },
                "_",
            ]
        }
    after = [p for p in server.services.engine.predicates() if p["name"] == "precondition"]
    assert after == before and before[0]["clauses"] > 0


def test_a_route_without_a_role_stops_the_server_from_starting(monkeypatch) -> None:
    from fastapi import APIRouter

    from artprof_server.api import app as app_module

    forgotten = APIRouter()

    @forgotten.get("/forgotten", operation_id="forgotten")
    def forgotten_route() -> dict:
        return {}

    monkeypatch.setattr(app_module, "PROTECTED_ROUTERS", (*app_module.PROTECTED_ROUTERS, forgotten))
    with pytest.raises(RuntimeError, match="/forgotten declares no role"):
        app_module.create_app(Settings())


def test_a_405_says_which_methods_the_path_has(server: LiveServer) -> None:
    for method, path, allowed in (
        ("PUT", "/sparql", "GET, POST"),  # two routes share the path
        ("TRACE", "/query", "POST"),
        ("PATCH", "/plans/p1", "DELETE, GET"),
    ):
        reply = httpx.request(method, server.url + path, headers=_auth("admin"))
        assert reply.status_code == 405
        assert reply.headers["allow"] == allowed
        assert reply.json()["error"] == "method_not_allowed"
