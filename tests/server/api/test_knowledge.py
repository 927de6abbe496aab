"""Triples, ontologies, prefixes and SPARQL over HTTP, in-process."""

from __future__ import annotations

import httpx

KB = "http://artprof.org/kb/"


async def _count(client: httpx.AsyncClient) -> int:
    return (await client.get("/health")).json()["triples"]


async def test_literal_forms_round_trip_through_queries(client: httpx.AsyncClient) -> None:
    triples = [
        {"subject": "artprof:a1", "predicate": "artprof:length", "object": {"value": 0.08}},
        {
            "subject": "artprof:a1",
            "predicate": "rdfs:label",
            "object": {"value": "Apfel", "lang": "de"},
        },
        {"subject": "artprof:a1", "predicate": "artprof:trackingId", "object": {"value": "t-1"}},
    ]
    assert (await client.post("/triples", json={"triples": triples})).json()["added"] == 3
    r = await client.post(
        "/query", json={"query": "rdf(artprof:a1, artprof:length, literal(type(_, L))), L > 0.05"}
    )
    assert r.json()["solutions"] == [{"L": 0.08}]
    r = await client.post(
        "/query", json={"query": "rdf(artprof:a1, rdfs:label, literal(lang(Lang, T)))"}
    )
    assert r.json()["solutions"] == [{"Lang": "de", "T": "Apfel"}]
    r = await client.post(
        "/query", json={"query": "rdf(artprof:a1, artprof:trackingId, literal(V))"}
    )
    assert r.json()["solutions"] == [{"V": "t-1"}]


async def test_bad_triple_batch_changes_nothing_and_names_the_index(
    client: httpx.AsyncClient,
) -> None:
    before = await _count(client)
    batch = {
        "triples": [
            {"subject": "artprof:ok", "predicate": "rdf:type", "object": "artprof:Apple"},
            {"subject": "not an iri", "predicate": "rdf:type", "object": "artprof:Apple"},
        ]
    }
    r = await client.post("/triples", json=batch)
    assert r.status_code == 400
    assert r.json()["error"] == "invalid_term"
    assert "triples[1].subject" in r.json()["message"]
    bad_literal = {
        "triples": [
            {
                "subject": "artprof:x",
                "predicate": "artprof:length",
                "object": {"value": "long", "datatype": "xsd:double"},
            }
        ]
    }
    r = await client.post("/triples", json=bad_literal)
    assert r.status_code == 400 and "triples[0].object" in r.json()["message"]
    r = await client.post(
        "/triples",
        json={"triples": [{"subject": "artprof:x", "predicate": "rdf:type", "object": 3}]},
    )
    assert r.status_code == 422
    assert await _count(client) == before


async def test_retract_removes_exactly_the_batch(client: httpx.AsyncClient) -> None:
    t = {"subject": "artprof:p1", "predicate": "rdf:type", "object": "artprof:Plate"}
    await client.post("/triples", json={"triples": [t]})
    r = await client.request("DELETE", "/triples", json={"triples": [t]})
    assert r.json() == {"added": 0, "removed": 1}
    r = await client.post("/query", json={"query": "rdf(artprof:p1, rdf:type, X)"})
    assert r.json()["solutions"] == []


async def test_load_ontology_by_content_type(client: httpx.AsyncClient) -> None:
    ttl = b"@prefix a: <http://artprof.org/ontology#> .\n@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\na:Fridge rdfs:subClassOf a:Container .\n"
    r = await client.post("/ontologies", content=ttl, headers={"content-type": "text/turtle"})
    assert r.status_code == 200 and r.json()["added"] == 1
    r = await client.post(
        "/query", json={"query": "rdfs_subclass_of(artprof:'Fridge', artprof:'Container')"}
    )
    assert r.json()["solutions"] == [{}]
    nt = b"<http://x/a> <http://x/b> <http://x/c> .\n"
    r = await client.post(
        "/ontologies", content=nt, headers={"content-type": "application/n-triples"}
    )
    assert r.json()["added"] == 1


async def test_malformed_ontology_is_refused_whole(client: httpx.AsyncClient) -> None:
    before = await _count(client)
    ttl = b"@prefix a: <http://x/> .\na:ok a a:Thing .\na:broken a \n"
    r = await client.post("/ontologies", content=ttl, headers={"content-type": "text/turtle"})
    assert r.status_code == 400 and r.json()["error"] == "ontology_error"
    r = await client.post("/ontologies", content=ttl, headers={"content-type": "image/png"})
    assert r.status_code == 415 and "Content-Type" in r.json()["message"]
    assert await _count(client) == before


async def test_prefix_registration_is_used_by_queries(client: httpx.AsyncClient) -> None:
    r = await client.post("/prefixes", json={"prefix": "ex", "iri": "http://example.org/kb#"})
    assert r.json()["prefixes"]["ex"] == "http://example.org/kb#"
    await client.post(
        "/triples", json={"triples": [{"subject": "ex:a", "predicate": "ex:p", "object": "ex:b"}]}
    )
    r = await client.post("/query", json={"query": "rdf(ex:a, ex:p, X)"})
    assert r.json()["solutions"] == [{"X": "http://example.org/kb#b"}]
    r = await client.post("/query", json={"query": "rdf(nope:a, X, Y)"})
    assert r.status_code == 400 and r.json()["error"] == "unknown_prefix"
    r = await client.post("/prefixes", json={"prefix": "bad", "iri": "no iri"})
    assert r.status_code == 400


async def test_sparql_protocol_forms_and_formats(client: httpx.AsyncClient) -> None:
    q = "SELECT ?c WHERE { ?c rdfs:subClassOf artprof:Fruit } ORDER BY ?c"
    r = await client.get("/sparql", params={"query": q})
    assert r.headers["content-type"].startswith("application/sparql-results+json")
    classes = [b["c"]["value"] for b in r.json()["results"]["bindings"]]
    assert "http://artprof.org/ontology#Apple" in classes
    r = await client.post("/sparql", data={"query": q}, headers={"accept": "text/csv"})
    assert r.headers["content-type"].startswith("text/csv") and "Apple" in r.text
    r = await client.post(
        "/sparql",
        content=q,
        headers={
            "content-type": "application/sparql-query",
            "accept": "application/sparql-results+xml",
        },
    )
    assert "<sparql" in r.text
    r = await client.get(
        "/sparql", params={"query": "ASK { artprof:Apple rdfs:subClassOf artprof:Fruit }"}
    )
    assert r.json()["boolean"] is True
    r = await client.get(
        "/sparql",
        params={"query": "CONSTRUCT { ?c a owl:Class } WHERE { ?c rdfs:subClassOf artprof:Fruit }"},
    )
    assert r.headers["content-type"].startswith("text/turtle") and "owl:Class" in r.text
    r = await client.get("/sparql", params={"query": "SELEC ?x WHERE {"})
    assert r.status_code == 400 and r.json()["error"] in ("syntax_error", "invalid_input")


async def test_every_route_has_an_operation_id(client: httpx.AsyncClient) -> None:
    spec = (await client.get("/openapi.json")).json()
    ids = [op["operationId"] for path in spec["paths"].values() for op in path.values()]
    assert len(ids) == len(set(ids))
    assert {"runQuery", "createQuery", "nextSolution", "finishQuery", "sparqlQuery"} <= set(ids)


async def test_clear_abox_keeps_the_tbox(client: httpx.AsyncClient) -> None:
    t = {"subject": "artprof:apple_9", "predicate": "rdf:type", "object": "artprof:Apple"}
    await client.post("/triples", json={"triples": [t]})
    r = await client.delete("/graphs/abox")
    assert r.status_code == 200 and r.json()["removed"] >= 1
    r = await client.post("/query", json={"query": "rdfs_individual_of(X, artprof:'Apple')"})
    assert r.json()["solutions"] == []
    r = await client.post(
        "/query", json={"query": "rdfs_subclass_of(artprof:'Apple', artprof:'Fruit')"}
    )
    assert r.json()["solutions"] == [{}]
    assert (await client.delete("/graphs/plans")).status_code == 422


async def test_sparql_rows_are_bounded() -> None:
    from artprof_server.api.app import create_app
    from artprof_server.config import Settings

    app = create_app(Settings(max_solutions_per_request=5))
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as client:
        r = await client.get("/sparql", params={"query": "SELECT * WHERE { ?s ?p ?o }"})
        assert r.status_code == 400 and r.json()["error"] == "resource_limit_exceeded"
        r = await client.get("/sparql", params={"query": "SELECT * WHERE { ?s ?p ?o } LIMIT 5"})
        assert len(r.json()["results"]["bindings"]) == 5
