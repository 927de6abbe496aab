"""The Graph Store HTTP Protocol at /store, the graph list at /graphs and loading an
ontology into a named graph (in process)."""

from __future__ import annotations

import json

import httpx
import pytest
from rdflib import Dataset, Graph, Literal, URIRef

G = "http://ex/robot-map"
TTL = b"@prefix ex: <http://ex/> . ex:a ex:p 1 . ex:b ex:p 2 ."
JSONLD = json.dumps({"@id": "http://ex/c", "http://ex/p": 3}).encode()


async def put(client: httpx.AsyncClient, body: bytes, media: str, **params: str) -> httpx.Response:
    return await client.put("/store", params=params, content=body, headers={"content-type": media})


async def test_put_creates_get_reads_in_every_format(client: httpx.AsyncClient) -> None:
    created = await put(client, TTL, "text/turtle", graph=G)
    assert created.status_code == 201, created.text
    assert created.json()["added"] == 2
    for accept, fmt in (
        ("text/turtle", "turtle"),
        ("application/n-triples", "nt"),
        ("application/rdf+xml", "xml"),
        ("application/ld+json", "json-ld"),
    ):
        reply = await client.get("/store", params={"graph": G}, headers={"Accept": accept})
        assert reply.status_code == 200 and reply.headers["content-type"].startswith(accept)
        assert set(Graph().parse(data=reply.content, format=fmt)) == {
            (URIRef("http://ex/a"), URIRef("http://ex/p"), Literal(1)),
            (URIRef("http://ex/b"), URIRef("http://ex/p"), Literal(2)),
        }
    head = await client.head("/store", params={"graph": G})
    assert head.status_code == 200 and head.content == b""
    assert int(head.headers["content-length"]) > 0


async def test_put_replaces_post_merges_json_ld_included(client: httpx.AsyncClient) -> None:
    await put(client, TTL, "text/turtle", graph=G)
    replaced = await put(client, JSONLD, "application/ld+json", graph=G)
    assert replaced.status_code == 200, replaced.text
    assert replaced.json() == {"added": 1, "removed": 2}
    merged = await client.post(
        "/store", params={"graph": G}, content=TTL, headers={"content-type": "text/turtle"}
    )
    assert merged.status_code == 200 and merged.json()["added"] == 2
    reply = await client.get(
        "/store", params={"graph": G}, headers={"Accept": "application/n-triples"}
    )
    assert len(Graph().parse(data=reply.content, format="nt")) == 3


async def test_default_is_the_abox(client: httpx.AsyncClient) -> None:
    await put(client, TTL, "text/turtle", default="")
    reply = await client.get(
        "/sparql",
        params={
            "query": "SELECT ?s WHERE { GRAPH <urn:artprof:graph:abox> { ?s <http://ex/p> 1 } }"
        },
    )
    assert [b["s"]["value"] for b in reply.json()["results"]["bindings"]] == ["http://ex/a"]


async def test_delete_drops_a_client_graph_and_404s_after(client: httpx.AsyncClient) -> None:
    await put(client, TTL, "text/turtle", graph=G)
    gone = await client.delete("/store", params={"graph": G})
    assert gone.status_code == 200 and gone.json()["removed"] == 2
    assert (await client.get("/store", params={"graph": G})).status_code == 404
    assert (await client.delete("/store", params={"graph": G})).status_code == 404
    listed = (await client.get("/graphs")).json()["graphs"]
    assert G not in [g["iri"] for g in listed]


async def test_whole_dataset_as_trig(client: httpx.AsyncClient) -> None:
    await put(client, TTL, "text/turtle", graph=G)
    reply = await client.get("/store", headers={"Accept": "application/trig"})
    assert reply.status_code == 200
    dataset = Dataset()
    dataset.parse(data=reply.content, format="trig")
    assert len(dataset.graph(URIRef(G))) == 2
    assert len(dataset.graph(URIRef("urn:artprof:graph:tbox"))) > 100


@pytest.mark.parametrize(
    ("params", "media", "status"),
    [
        ({"graph": G, "default": ""}, "text/turtle", 400),
        ({}, "text/turtle", 400),
        ({"graph": "not an iri"}, "text/turtle", 400),
        ({"graph": G}, "text/html", 415),
    ],
)
async def test_bad_requests(
    client: httpx.AsyncClient, params: dict, media: str, status: int
) -> None:
    reply = await put(client, TTL, media, **params)
    assert reply.status_code == status, reply.text
    assert G not in [g["iri"] for g in (await client.get("/graphs")).json()["graphs"]]


async def test_a_document_that_does_not_parse_changes_nothing(client: httpx.AsyncClient) -> None:
    await put(client, TTL, "text/turtle", graph=G)
    bad = await put(client, b"@prefix ex: <http://ex/> . ex:a ex:p", "text/turtle", graph=G)
    assert bad.status_code == 400
    reply = await client.get(
        "/store", params={"graph": G}, headers={"Accept": "application/n-triples"}
    )
    assert len(Graph().parse(data=reply.content, format="nt")) == 2


async def test_graphs_lists_builtin_and_client_graphs(client: httpx.AsyncClient) -> None:
    await put(client, TTL, "text/turtle", graph=G)
    listed = {g["iri"]: g for g in (await client.get("/graphs")).json()["graphs"]}
    assert {
        "urn:artprof:graph:tbox",
        "urn:artprof:graph:abox",
        "urn:artprof:graph:plans",
        G,
    } <= set(listed)
    assert listed[G] == {"iri": G, "name": G, "triples": 2}
    assert listed["urn:artprof:graph:abox"]["name"] == "abox"


async def test_ontology_into_a_named_graph_and_json_ld(client: httpx.AsyncClient) -> None:
    """Regression: a JSON-LD upload to /ontologies was always a 422 (the body was read
    as JSON), and an empty document a 422 "body: Field required" (now a clear 400)."""
    reply = await client.post(
        "/ontologies",
        params={"graph": G},
        content=JSONLD,
        headers={"content-type": "application/ld+json"},
    )
    assert reply.status_code == 200, reply.text
    assert reply.json()["added"] == 1
    assert {"iri": G, "name": G, "triples": 1} in (await client.get("/graphs")).json()["graphs"]
    empty = await client.post("/ontologies", content=b"", headers={"content-type": "text/turtle"})
    assert empty.status_code == 400, empty.text
    assert "empty" in empty.json()["message"]
