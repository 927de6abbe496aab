"""SPARQL on a real uvicorn: it never reaches outside unless allow-listed, stops any
plan within 1.5x its time limit while /health keeps answering, and stays correct under
concurrency (8 threads of mixed queries for 30 s, answers identical to sequential)."""

from __future__ import annotations

import json
import socket
import statistics
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from live_server import LiveServer, running_server

from artprof_server.config import Settings


class TrapListener:
    """A TCP listener on 127.0.0.1 that records every connection made to it (and, when
    ``answer`` is False, holds it open without a reply: a stalled endpoint)."""

    def __init__(self, answer: bool = False) -> None:
        self.socket = socket.create_server(("127.0.0.1", 0))
        self.port = self.socket.getsockname()[1]
        self.connections = 0
        self._held: list[socket.socket] = []
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.socket.accept()
            except OSError:
                return
            self.connections += 1
            self._held.append(conn)

    def close(self) -> None:
        self.socket.close()
        for conn in self._held:
            conn.close()


@pytest.fixture
def trap() -> Iterator[TrapListener]:
    listener = TrapListener()
    yield listener
    listener.close()


def sparql(server: LiveServer, query: str, **headers: str) -> httpx.Response:
    return httpx.post(
        f"{server.url}/sparql",
        content=query,
        headers={"content-type": "application/sparql-query", **headers},
        timeout=30,
    )


def update(server: LiveServer, text: str) -> httpx.Response:
    return httpx.post(
        f"{server.url}/sparql",
        content=text,
        headers={"content-type": "application/sparql-update"},
        timeout=30,
    )


def test_sparql_never_reaches_outside(live_server: LiveServer, trap: TrapListener) -> None:
    url = f"{trap.url}/data.ttl"
    attempts = [
        sparql(live_server, f"SELECT * FROM <{url}> WHERE {{ ?s ?p ?o }}"),
        sparql(live_server, f"SELECT * FROM NAMED <{url}> WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }}"),
        sparql(live_server, f"SELECT * WHERE {{ GRAPH <{url}> {{ ?s ?p ?o }} }}"),
        sparql(live_server, f"SELECT * WHERE {{ SERVICE <{trap.url}/sparql> {{ ?s ?p ?o }} }}"),
        sparql(live_server, f"SELECT * WHERE {{ SERVICE SILENT <{trap.url}/x> {{ ?s ?p ?o }} }}"),
        sparql(live_server, f"DESCRIBE <{url}>"),
        update(live_server, f"LOAD <{url}>"),
        update(live_server, f"LOAD SILENT <{url}> INTO GRAPH <http://ex/g>"),
        update(live_server, f"INSERT {{ <http://ex/a> <http://ex/p> 1 }} USING <{url}> WHERE {{}}"),
        httpx.get(
            f"{live_server.url}/sparql", params={"query": "ASK {}", "default-graph-uri": url}
        ),
    ]
    statuses = [reply.status_code for reply in attempts]
    assert statuses == [200, 200, 200, 400, 400, 200, 400, 200, 200, 200]
    assert trap.connections == 0, "the server connected to an address a query named"
    assert "ARTPROF_SPARQL_SERVICE_ENDPOINTS" in attempts[3].json()["message"]


@pytest.mark.parametrize(
    ("template", "status"),
    [
        ("SELECT * FROM <{}> WHERE {{ ?s ?p ?o }}", 200),
        ("SELECT * WHERE {{ SERVICE <{}> {{ ?s ?p ?o }} }}", 400),
    ],
)
def test_answers_do_not_tell_whether_a_file_exists(
    live_server: LiveServer, template: str, status: int
) -> None:
    there = sparql(live_server, template.format("file:///etc/passwd"))
    missing = sparql(live_server, template.format("file:///no/such/file"))
    assert there.status_code == missing.status_code == status
    assert there.text.replace("/etc/passwd", "X") == missing.text.replace("/no/such/file", "X")


def test_an_allow_listed_service_is_called_with_a_timeout(live_server: LiveServer) -> None:
    stalled = TrapListener()
    endpoints = [f"{live_server.url}/sparql", f"{stalled.url}/sparql"]
    settings = Settings(query_time_limit=2.0, sparql_service_endpoints=endpoints)
    try:
        with running_server(settings) as caller:
            remote = sparql(
                caller,
                f"SELECT ?c WHERE {{ SERVICE <{live_server.url}/sparql> "
                "{ ?c <http://www.w3.org/2000/01/rdf-schema#subClassOf> "
                "<http://artprof.org/ontology#Fruit> } }",
            )
            assert remote.status_code == 200, remote.text
            found = {b["c"]["value"] for b in remote.json()["results"]["bindings"]}
            assert "http://artprof.org/ontology#Apple" in found
            start = time.monotonic()
            hung = sparql(
                caller, f"SELECT * WHERE {{ SERVICE <{stalled.url}/sparql> {{ ?s ?p ?o }} }}"
            )
            elapsed = time.monotonic() - start
            assert hung.status_code == 400, hung.text
            assert elapsed < 2.0 * 1.5 + 0.5
            assert stalled.connections == 1
    finally:
        stalled.close()


def test_a_cartesian_product_stops_in_time_and_health_keeps_answering() -> None:
    limit = 2.0
    with running_server(Settings(query_time_limit=limit)) as server:
        query = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"
        outcome: dict[str, object] = {}

        def heavy() -> None:
            start = time.monotonic()
            outcome["reply"] = sparql(server, query)
            outcome["elapsed"] = time.monotonic() - start

        worker = threading.Thread(target=heavy)
        worker.start()
        latencies = []
        with httpx.Client(base_url=server.url, timeout=10) as client:
            while worker.is_alive():
                start = time.monotonic()
                assert client.get("/health").status_code == 200
                latencies.append(time.monotonic() - start)
                time.sleep(0.05)
        worker.join()
        reply = outcome["reply"]
        assert isinstance(reply, httpx.Response)
        assert reply.status_code == 400 and reply.json()["error"] == "time_limit_exceeded"
        assert outcome["elapsed"] < limit * 1.5
        assert len(latencies) >= 5
        assert statistics.median(latencies) < 0.1


MIXED = [
    (
        "SELECT ?c WHERE { ?c rdfs:subClassOf+ artprof:Fruit } ORDER BY ?c",
        "application/sparql-results+json",
    ),
    ("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }", "application/sparql-results+json"),
    (
        "SELECT ?g (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } } GROUP BY ?g ORDER BY ?g",
        "text/csv",
    ),
    ("ASK { artprof:Apple rdfs:subClassOf* artprof:Fruit }", "application/sparql-results+xml"),
    (
        "SELECT ?c WHERE { ?c a owl:Class FILTER(REGEX(STR(?c), 'a(p|n)+', 'i')) } ORDER BY ?c",
        "text/tab-separated-values",
    ),
    ("SELECT DISTINCT ?p WHERE { ?s ?p ?o } ORDER BY ?p", "application/sparql-results+json"),
    (
        "CONSTRUCT { ?c rdfs:subClassOf artprof:Fruit } WHERE { ?c rdfs:subClassOf artprof:Fruit }",
        "application/n-triples",
    ),
    (
        "SELECT ?x ?l WHERE { ?x rdfs:label ?l } ORDER BY ?x ?l LIMIT 50",
        "application/sparql-results+json",
    ),
]


def _normal(reply: httpx.Response, accept: str) -> str:
    assert reply.status_code == 200, reply.text
    if accept == "application/n-triples":
        return "\n".join(sorted(line for line in reply.text.splitlines() if line.strip()))
    if accept == "application/sparql-results+json":
        return json.dumps(reply.json(), sort_keys=True)
    return reply.text


@pytest.fixture
def patient_server() -> Iterator[LiveServer]:
    """Eight threads share two cores with other work: a time limit that measures
    correctness under concurrency, not the machine's load."""
    with running_server(Settings(query_time_limit=60.0)) as server:
        yield server


def test_concurrent_mixed_sparql_matches_sequential_answers(patient_server: LiveServer) -> None:
    """Regression: concurrent SPARQL broke the endpoint until restart (rdflib's pyparsing
    grammar is not thread-safe: "Param.postParse2() missing 1 required positional
    argument: 'tokenList'")."""
    live_server = patient_server
    expected = [_normal(sparql(live_server, q, accept=a), a) for q, a in MIXED]
    failures: list[str] = []
    counts = [0] * 8
    stop = time.monotonic() + 30

    def worker(n: int) -> None:
        with httpx.Client(base_url=live_server.url, timeout=30) as client:
            i = n
            while time.monotonic() < stop:
                query, accept = MIXED[i % len(MIXED)]
                # every third request is a fresh text, so parsing runs concurrently too
                text = query if i % 3 else f"{query}\n# {n}-{i}"
                reply = client.post(
                    "/sparql",
                    content=text,
                    headers={"content-type": "application/sparql-query", "accept": accept},
                )
                try:
                    got = _normal(reply, accept)
                except AssertionError as exc:
                    failures.append(f"{query}: {exc}")
                else:
                    if got != expected[i % len(MIXED)]:
                        failures.append(f"{query}: a different answer")
                counts[n] += 1
                i += 1

    with ThreadPoolExecutor(8) as pool:
        list(pool.map(worker, range(8)))
    assert failures == []
    assert all(c > 0 for c in counts) and sum(counts) >= 8 * len(MIXED)
