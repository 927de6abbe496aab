"""Regressions found by SPARQL clients no one here wrote (SPARQLWrapper's TSV and
ASK-as-CSV): both were a 500 internal_error from rdflib's result serializers."""

from __future__ import annotations

from collections.abc import AsyncIterator

import httpx
import pytest

from artprof_server.api.app import create_app
from artprof_server.config import Settings

FRUITS = (
    "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> SELECT ?c ?label WHERE "
    "{ ?c rdfs:subClassOf <http://artprof.org/ontology#Fruit> "
    'OPTIONAL { BIND("a\\tb" AS ?label) FILTER(?c = <http://artprof.org/ontology#Apple>) } } '
    "ORDER BY ?c"
)


@pytest.fixture
async def http() -> AsyncIterator[httpx.AsyncClient]:
    transport = httpx.ASGITransport(app=create_app(Settings(query_time_limit=2.0)))
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as c:
        yield c


async def test_select_as_tsv(http: httpx.AsyncClient) -> None:
    reply = await http.get(
        "/sparql", params={"query": FRUITS}, headers={"Accept": "text/tab-separated-values"}
    )
    assert reply.status_code == 200, reply.text
    assert reply.headers["content-type"].startswith("text/tab-separated-values")
    lines = reply.text.splitlines()
    assert lines[0] == "?c\t?label"
    # one line per row, the tab inside the literal escaped
    assert lines[1] == '<http://artprof.org/ontology#Apple>\t"a\\tb"'
    assert lines[2] == "<http://artprof.org/ontology#Banana>\t"
    assert len(lines) == 5


@pytest.mark.parametrize("accept", ["text/csv", "text/tab-separated-values"])
async def test_ask_asked_as_csv_or_tsv_answers_json(http: httpx.AsyncClient, accept: str) -> None:
    reply = await http.get(
        "/sparql", params={"query": "ASK { ?s ?p ?o }"}, headers={"Accept": accept}
    )
    assert reply.status_code == 200, reply.text
    assert reply.headers["content-type"].startswith("application/sparql-results+json")
    assert reply.json()["boolean"] is True
