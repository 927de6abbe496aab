"""The SPARQL 1.1 Protocol on /sparql: parameters, media types, update, result formats
(in process; the live-server tests are in tests/e2e/test_sparql_live.py)."""

from __future__ import annotations

import csv
import io
import xml.etree.ElementTree as ET

import httpx
import pytest
from rdflib import Graph

RESULTS = "{http://www.w3.org/2005/sparql-results#}"
SELECT_LITERALS = (
    'SELECT ?v WHERE { VALUES ?v { false 0 "P0D"^^<http://www.w3.org/2001/XMLSchema#duration> '
    '"" "x"@en } }'
)


async def test_get_without_query_is_400(client: httpx.AsyncClient) -> None:
    """Regression: a missing query was a 422 (the protocol says 400)."""
    reply = await client.get("/sparql")
    assert reply.status_code == 400, reply.text
    assert "query" in reply.json()["message"]


async def test_two_query_parameters_are_400(client: httpx.AsyncClient) -> None:
    reply = await client.get("/sparql", params=[("query", "ASK {}"), ("query", "ASK {}")])
    assert reply.status_code == 400
    assert "one 'query'" in reply.json()["message"]


async def test_an_unproducible_accept_is_406_listing_the_formats(client: httpx.AsyncClient) -> None:
    reply = await client.get("/sparql", params={"query": "ASK {}"}, headers={"Accept": "image/png"})
    assert reply.status_code == 406
    assert "application/sparql-results+json" in reply.json()["details"]["available"]


async def test_an_unknown_request_type_is_415(client: httpx.AsyncClient) -> None:
    reply = await client.post("/sparql", content="ASK {}", headers={"content-type": "text/plain"})
    assert reply.status_code == 415
    assert "application/sparql-update" in reply.json()["details"]["accepted"]


async def test_query_and_update_together_are_400(client: httpx.AsyncClient) -> None:
    reply = await client.post("/sparql", data={"query": "ASK {}", "update": "CLEAR DEFAULT"})
    assert reply.status_code == 400


async def test_update_by_get_is_refused(client: httpx.AsyncClient) -> None:
    reply = await client.get("/sparql", params={"update": "CLEAR DEFAULT"})
    assert reply.status_code == 400
    assert "POST" in reply.json()["message"]


async def test_xml_results_write_every_literal(client: httpx.AsyncClient) -> None:
    """Regression: rdflib's XML writer left false, 0 and P0D empty."""
    reply = await client.get(
        "/sparql",
        params={"query": SELECT_LITERALS},
        headers={"Accept": "application/sparql-results+xml"},
    )
    assert reply.status_code == 200, reply.text
    literals = ET.fromstring(reply.text).iter(f"{RESULTS}literal")
    assert [(e.text or "", e.get("datatype", "")[-8:]) for e in literals] == [
        ("false", "#boolean"),
        ("0", "#integer"),
        ("P0D", "duration"),
        ("", ""),
        ("x", ""),
    ]


async def test_unbound_group_key_is_no_500(client: httpx.AsyncClient) -> None:
    """Regression: an unbound GROUP BY key made the XML writer answer 500."""
    query = "SELECT ?k (COUNT(*) AS ?n) WHERE { VALUES ?x { 1 2 } OPTIONAL { ?x <http://ex/k> ?k } } GROUP BY ?k"
    for accept in (
        "application/sparql-results+xml",
        "application/sparql-results+json",
        "text/csv",
        "text/tab-separated-values",
    ):
        reply = await client.get("/sparql", params={"query": query}, headers={"Accept": accept})
        assert reply.status_code == 200, (accept, reply.text)
    as_csv = await client.get("/sparql", params={"query": query}, headers={"Accept": "text/csv"})
    rows = list(csv.reader(io.StringIO(as_csv.text)))
    assert rows == [["k", "n"], ["", "2"]]


async def test_csv_writes_terms_by_their_text(client: httpx.AsyncClient) -> None:
    reply = await client.get(
        "/sparql",
        params={
            "query": 'SELECT ?a ?b WHERE { BIND(<http://ex/x> AS ?a) BIND("say \\"hi\\", ok" AS ?b) }'
        },
        headers={"Accept": "text/csv"},
    )
    assert reply.text == 'a,b\r\nhttp://ex/x,"say ""hi"", ok"\r\n'


async def test_update_by_body_and_by_form(client: httpx.AsyncClient) -> None:
    reply = await client.post(
        "/sparql",
        content="INSERT DATA { <http://ex/a> <http://ex/p> 1 . GRAPH <http://ex/g> { <http://ex/a> <http://ex/p> 2 } }",
        headers={"content-type": "application/sparql-update"},
    )
    assert reply.status_code == 200, reply.text
    assert reply.json() == {"added": 2, "removed": 0}
    reply = await client.post(
        "/sparql", data={"update": "DELETE DATA { <http://ex/a> <http://ex/p> 1 }"}
    )
    assert reply.json() == {"added": 0, "removed": 1}
    named = await client.get(
        "/sparql",
        params={"query": "SELECT ?o WHERE { GRAPH <http://ex/g> { ?s ?p ?o } }"},
    )
    assert [b["o"]["value"] for b in named.json()["results"]["bindings"]] == ["2"]
    # Prolog sees the update at once
    seen = await client.post("/query", json={"query": "rdf('http://ex/a', 'http://ex/p', O)"})
    assert seen.status_code == 200, seen.text
    assert len(seen.json()["solutions"]) == 1


async def test_empty_update_form_changes_nothing(client: httpx.AsyncClient) -> None:
    """Regression: `update=` answered "empty SPARQL query"."""
    reply = await client.post("/sparql", data={"update": ""})
    assert reply.status_code == 200, reply.text
    assert reply.json() == {"added": 0, "removed": 0}


async def test_default_and_named_graph_parameters(client: httpx.AsyncClient) -> None:
    await client.post(
        "/sparql",
        content="INSERT DATA { GRAPH <http://ex/g1> { <http://ex/a> <http://ex/p> 1 } GRAPH <http://ex/g2> { <http://ex/b> <http://ex/p> 2 } }",
        headers={"content-type": "application/sparql-update"},
    )
    reply = await client.get(
        "/sparql",
        params=[
            ("query", "SELECT ?s WHERE { ?s <http://ex/p> ?o }"),
            ("default-graph-uri", "http://ex/g2"),
        ],
    )
    assert [b["s"]["value"] for b in reply.json()["results"]["bindings"]] == ["http://ex/b"]
    reply = await client.post(
        "/sparql?named-graph-uri=http://ex/g1",
        content="SELECT ?g WHERE { GRAPH ?g { ?s ?p ?o } }",
        headers={"content-type": "application/sparql-query"},
    )
    assert [b["g"]["value"] for b in reply.json()["results"]["bindings"]] == ["http://ex/g1"]


async def test_construct_by_accept(client: httpx.AsyncClient) -> None:
    query = "CONSTRUCT { ?c a <http://ex/C> } WHERE { ?c rdfs:subClassOf artprof:Fruit }"
    for accept, fmt in (
        ("text/turtle", "turtle"),
        ("application/n-triples", "nt"),
        ("application/ld+json", "json-ld"),
    ):
        reply = await client.get("/sparql", params={"query": query}, headers={"Accept": accept})
        assert reply.headers["content-type"].startswith(accept)
        assert len(Graph().parse(data=reply.text, format=fmt)) >= 4


@pytest.mark.parametrize("update", ["LOAD <file:///etc/passwd>", "LOAD <http://127.0.0.1:1/x>"])
async def test_load_is_refused_without_revealing_anything(
    client: httpx.AsyncClient, update: str
) -> None:
    reply = await client.post("/sparql", data={"update": update})
    assert reply.status_code == 400
    body = reply.json()
    assert body["message"].endswith(
        "is not allowed (ARTPROF_SPARQL_LOAD_SOURCES lists the sources the server may fetch)"
    )
