"""SPARQL clients no one here wrote, against /sparql on a real server: SPARQLWrapper
(SELECT/ASK/CONSTRUCT, results by content negotiation, GET and both POST forms) and
rdflib's SPARQLStore (a remote graph queried like a local one)."""

from __future__ import annotations

import csv
import io
import warnings
from collections.abc import Iterator
from typing import Any

import pytest
from live_server import LiveServer, running_server
from rdflib import Graph, URIRef
from rdflib.namespace import RDFS
from rdflib.plugins.stores.sparqlstore import SPARQLStore
from SPARQLWrapper import (
    CSV,
    GET,
    JSON,
    JSONLD,
    POST,
    POSTDIRECTLY,
    RDFXML,
    TSV,
    TURTLE,
    URLENCODED,
    XML,
    SPARQLWrapper,
)
from SPARQLWrapper.SPARQLExceptions import QueryBadFormed

from artprof_server.config import Settings

A = "http://artprof.org/ontology#"
FRUITS = [A + n for n in ("Apple", "Banana", "Orange", "Watermelon")]
SELECT = (
    "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\n"
    f"SELECT ?c WHERE {{ ?c rdfs:subClassOf <{A}Fruit> }} ORDER BY ?c"
)
CONSTRUCT = (
    "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\n"
    f"CONSTRUCT {{ ?c rdfs:subClassOf <{A}Fruit> }} WHERE {{ ?c rdfs:subClassOf <{A}Fruit> }}"
)
ASK = f"ASK {{ <{A}Apple> <http://www.w3.org/2000/01/rdf-schema#subClassOf> <{A}Fruit> }}"
# (method, how a POST carries the query)
TRANSPORTS = [(GET, None), (POST, URLENCODED), (POST, POSTDIRECTLY)]


@pytest.fixture(scope="module")
def endpoint() -> Iterator[str]:
    server: LiveServer
    with running_server(Settings(query_time_limit=2.0)) as server:
        yield server.url + "/sparql"


def ask(endpoint: str, query: str, fmt: str, method: str = GET, carry: str | None = None) -> Any:
    client = SPARQLWrapper(endpoint)
    client.setQuery(query)
    client.setReturnFormat(fmt)
    client.setMethod(method)
    if carry is not None:
        client.setRequestMethod(carry)
    result = client.query()
    return result.response.headers.get("Content-Type", ""), result.convert()


@pytest.mark.parametrize(("method", "carry"), TRANSPORTS)
def test_select_json(endpoint: str, method: str, carry: str | None) -> None:
    media, doc = ask(endpoint, SELECT, JSON, method, carry)
    assert media.startswith("application/sparql-results+json")
    assert doc["head"]["vars"] == ["c"]
    assert [b["c"]["value"] for b in doc["results"]["bindings"]] == FRUITS


@pytest.mark.parametrize(("method", "carry"), TRANSPORTS)
def test_select_xml(endpoint: str, method: str, carry: str | None) -> None:
    media, doc = ask(endpoint, SELECT, XML, method, carry)
    assert media.startswith("application/sparql-results+xml")
    uris = [n.firstChild.data for n in doc.getElementsByTagName("uri")]
    assert uris == FRUITS


def test_select_csv(endpoint: str) -> None:
    media, body = ask(endpoint, SELECT, CSV)
    assert media.startswith("text/csv")
    rows = list(csv.reader(io.StringIO(body.decode())))
    assert rows == [["c"], *([f] for f in FRUITS)]


def test_select_tsv(endpoint: str) -> None:
    media, body = ask(endpoint, SELECT, TSV)
    assert media.startswith("text/tab-separated-values")
    assert body.decode().splitlines() == ["?c", *(f"<{f}>" for f in FRUITS)]


@pytest.mark.parametrize("fmt", [JSON, XML])
def test_ask(endpoint: str, fmt: str) -> None:
    def answer(query: str) -> bool:
        _, doc = ask(endpoint, query, fmt)
        if fmt == JSON:
            return bool(doc["boolean"])
        return bool(doc.getElementsByTagName("boolean")[0].firstChild.data == "true")

    assert answer(ASK) is True
    assert answer(ASK.replace("Apple", "NoSuchThing")) is False


def test_ask_asked_as_csv_gets_json(endpoint: str) -> None:
    """CSV cannot carry a boolean: the server answers its JSON default, not a 500."""
    media, _ = ask(endpoint, ASK, CSV)
    assert media.startswith("application/sparql-results+json")


@pytest.mark.parametrize(
    ("fmt", "media"),
    [(TURTLE, "text/turtle"), (RDFXML, "application/rdf+xml"), (JSONLD, "application/ld+json")],
)
def test_construct(endpoint: str, fmt: str, media: str) -> None:
    got_media, converted = ask(endpoint, CONSTRUCT, fmt)
    assert got_media.startswith(media)
    graph = converted if isinstance(converted, Graph) else Graph().parse(data=converted)
    assert set(graph.subjects(RDFS.subClassOf, URIRef(A + "Fruit"))) == set(map(URIRef, FRUITS))


def test_syntax_error_is_query_bad_formed(endpoint: str) -> None:
    client = SPARQLWrapper(endpoint)
    client.setQuery("SELECT ?x WHERE { ?x ?y ")
    client.setReturnFormat(JSON)
    with pytest.raises(QueryBadFormed) as caught:
        client.query()
    # The body is the server's error model, with where the query broke.
    assert '"error":"syntax_error"' in str(caught.value)
    assert '"line":1' in str(caught.value)


@pytest.mark.parametrize("method", ["GET", "POST", "POST_FORM"])
@pytest.mark.parametrize("results", ["xml", "json"])
def test_rdflib_sparql_store(endpoint: str, method: str, results: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rdflib warns that a SPARQLStore is read-only
        graph = Graph(store=SPARQLStore(endpoint, method=method, returnFormat=results))
        assert [str(row.c) for row in graph.query(SELECT)] == FRUITS  # type: ignore[union-attr]
        assert graph.query(ASK).askAnswer is True
        built = graph.query(CONSTRUCT).graph
        assert built is not None and len(built) == len(FRUITS)
        # Graph API over the remote store: triples() and len() become SPARQL queries.
        apple = URIRef(A + "Apple")
        assert (apple, RDFS.subClassOf, URIRef(A + "Fruit")) in graph
        assert len(graph) > 100
