"""Limits over real HTTP: each a clear 4xx that changes nothing, with /health timed in
parallel; documents that would reach outside are refused without connecting."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Iterator

import httpx
import pytest
from adversary import health_probed, rss_bytes, tripwire
from live_server import LiveServer, running_server, server_runtime

from artprof_server.config import Settings

BODY_LIMIT = 1024 * 1024


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    settings = Settings(query_time_limit=1.0, max_body_bytes=BODY_LIMIT, max_query_text=4096)
    with running_server(settings) as live:
        yield live


def test_a_body_over_the_limit_is_413_before_it_is_read(server: LiveServer) -> None:
    before = len(server.services.kb)
    big = b"x" * (BODY_LIMIT + 1)
    with health_probed(server.url):
        for path, content_type in (
            ("/ontologies", "text/turtle"),
            ("/rules", "text/plain"),
            ("/query", "application/json"),
        ):
            reply = httpx.post(
                server.url + path, content=big, headers={"Content-Type": content_type}
            )
            assert reply.status_code == 413, path
            body = reply.json()
            assert body["error"] == "payload_too_large"
            assert body["details"]["limit"] == BODY_LIMIT
            assert "ARTPROF_MAX_BODY_BYTES" in body["message"]
    assert len(server.services.kb) == before


def test_a_chunked_body_is_counted_as_it_arrives(server: LiveServer) -> None:
    """No Content-Length: the server counts the chunks and stops at the limit."""

    def chunks() -> Iterator[bytes]:
        for _ in range(64):
            yield b"y" * (64 * 1024)  # 4 MiB in all, never announced

    with health_probed(server.url):
        reply = httpx.post(
            server.url + "/rules", content=chunks(), headers={"Content-Type": "text/plain"}
        )
    assert reply.status_code == 413 and reply.json()["error"] == "payload_too_large"


def test_the_default_body_limit_is_16_mib() -> None:
    assert Settings().max_body_bytes == 16 * 1024 * 1024


def test_a_body_at_the_limit_is_accepted(server: LiveServer) -> None:
    turtle = b"@prefix ex: <http://example.org/limits#> .\nex:a ex:b ex:c .\n"
    padded = turtle + b"#" * (BODY_LIMIT - len(turtle) - 1) + b"\n"
    reply = httpx.post(
        server.url + "/ontologies", content=padded, headers={"Content-Type": "text/turtle"}
    )
    assert reply.status_code == 200 and reply.json()["added"] == 1


@pytest.mark.parametrize(
    ("path", "raw", "needle"),
    [
        ("/query", b'{"query": "X = 1", "query": "rdf_assert(a, b, c)"}', "query"),
        ("/triples", b'{"triples": [], "triples": [{"subject": "a"}]}', "triples"),
        ("/queries", b'{"query": "X = 1", "limit": 1, "mode": "all", "mode": "all"}', "mode"),
    ],
)
def test_a_repeated_json_key_is_refused(server: LiveServer, path: str, raw: bytes, needle: str):
    before = len(server.services.kb)
    reply = httpx.post(server.url + path, content=raw, headers={"Content-Type": "application/json"})
    assert reply.status_code == 400, reply.text
    body = reply.json()
    assert body["error"] == "invalid_json" and body["details"]["key"] == needle
    assert "twice" in body["message"]
    assert len(server.services.kb) == before


@pytest.mark.parametrize("constant", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_in_json_are_refused_where_they_land(
    server: LiveServer, constant: str
) -> None:
    before = len(server.services.kb)
    raw = (
        '{"triples": [{"subject": "artprof:nanCup", "predicate": "artprof:length",'
        f' "object": {{"value": {constant}}}}}]}}'
    ).encode()
    reply = httpx.post(
        server.url + "/triples", content=raw, headers={"Content-Type": "application/json"}
    )
    assert reply.status_code == 400, reply.text
    assert "triples[0].object" in reply.json()["message"]
    assert "NaN" in reply.json()["message"]
    assert len(server.services.kb) == before


@pytest.mark.parametrize("lexical", ["NaN", "INF", "-INF", "+INF"])
def test_nan_and_infinity_are_refused_in_triples(server: LiveServer, lexical: str) -> None:
    before = len(server.services.kb)
    triple = {
        "subject": "artprof:nanCup",
        "predicate": "artprof:length",
        "object": {"value": lexical, "datatype": "xsd:double"},
    }
    reply = httpx.post(server.url + "/triples", json={"triples": [triple]})
    assert reply.status_code == 400, reply.text
    assert "triples[0].object" in reply.json()["message"]
    # the same through a query, and through an ontology document
    goal = f"rdf_assert(artprof:nanCup, artprof:length, literal(type(xsd:double, '{lexical}')))"
    assert httpx.post(server.url + "/query", json={"query": goal}).status_code == 400
    turtle = f'<http://a.org/x> <http://a.org/len> "{lexical}"^^<http://www.w3.org/2001/XMLSchema#double> .'
    reply = httpx.post(
        server.url + "/ontologies", content=turtle, headers={"Content-Type": "text/turtle"}
    )
    assert reply.status_code == 400 and "NaN" in reply.json()["message"]
    assert len(server.services.kb) == before


def test_a_query_text_over_its_limit_is_413(server: LiveServer) -> None:
    text = "X = '" + "a" * 5000 + "'"
    for path in ("/query", "/queries"):
        reply = httpx.post(server.url + path, json={"query": text})
        assert reply.status_code == 413, path
        assert "ARTPROF_MAX_QUERY_TEXT" in reply.json()["message"]
        assert reply.json()["details"]["limit"] == 4096
    assert len(server.services.queries) == 0


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE rdf:RDF [
 <!ENTITY a "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa">
 <!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
 <!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">
 <!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">
 <!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;">
 <!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">
]>
<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" xmlns:ex="http://ex.org/">
 <rdf:Description rdf:about="http://ex.org/bomb"><ex:p>&f;</ex:p></rdf:Description>
</rdf:RDF>
"""


def test_rdf_xml_entity_expansion_is_refused(server: LiveServer) -> None:
    before_triples, before_rss = len(server.services.kb), rss_bytes()
    started = time.perf_counter()
    with health_probed(server.url):
        reply = httpx.post(
            server.url + "/ontologies",
            content=BILLION_LAUGHS,
            headers={"Content-Type": "application/rdf+xml"},
        )
    took = time.perf_counter() - started
    assert reply.status_code == 400 and reply.json()["error"] == "ontology_error"
    assert "entity" in reply.json()["message"]
    assert len(server.services.kb) == before_triples
    assert rss_bytes() - before_rss < 50 * 1024 * 1024  # 20**5 * 77 bytes were never built
    assert took < 5


def test_documents_never_fetch_what_they_name(server: LiveServer) -> None:
    with tripwire() as wire:
        external = f"""<?xml version="1.0"?>
<!DOCTYPE rdf:RDF [<!ENTITY ext SYSTEM "{wire.url}/entity">]>
<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" xmlns:ex="http://ex.org/">
 <rdf:Description rdf:about="http://ex.org/x"><ex:p>&ext;</ex:p></rdf:Description>
</rdf:RDF>"""
        reply = httpx.post(
            server.url + "/ontologies",
            content=external,
            headers={"Content-Type": "application/rdf+xml"},
        )
        assert reply.status_code == 400
        for context in (f"{wire.url}/context.jsonld", [f"{wire.url}/c.jsonld"]):
            document = {"@context": context, "@id": "http://ex.org/y", "ex:p": "v"}
            reply = httpx.post(
                server.url + "/ontologies",
                content=json.dumps(document),
                headers={"Content-Type": "application/ld+json"},
            )
            assert reply.status_code == 400 and "@context" in reply.json()["message"]
    assert wire.connections == 0


def test_perception_services_only_where_allowed() -> None:
    settings = Settings(query_time_limit=2.0, perception_hosts=["bridge"])
    with tripwire() as wire, running_server(settings) as live:
        for url in (
            wire.url + "/detect",  # loopback, but not in this server's list
            "http://169.254.169.254/latest/meta-data/",
            "http://[::ffff:169.254.169.254]/",
            "http://[fe80::1]/",
            "http://10.1.2.3/detect",
        ):
            reply = httpx.post(live.url + "/perception/services", json={"name": "cam", "url": url})
            assert reply.status_code == 400, url
            assert "ARTPROF_PERCEPTION_HOSTS" in reply.json()["message"]
        assert httpx.get(live.url + "/perception/services").json() == {"services": []}
    assert wire.connections == 0


def test_link_local_is_refused_even_when_listed() -> None:
    settings = Settings(perception_hosts=["0.0.0.0/0", "::/0"])
    with running_server(settings) as live:
        reply = httpx.post(
            live.url + "/perception/services",
            json={"name": "meta", "url": "http://169.254.169.254/latest/"},
        )
        assert reply.status_code == 400


def _answering(payload: bytes) -> tuple[socket.socket, int]:
    """A one-shot HTTP server on 127.0.0.1 answering ``payload`` as JSON."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(4)
    return sock, sock.getsockname()[1]


def test_an_invalid_reply_is_reported_without_its_content() -> None:
    import threading

    secret = "reply-content-secret-7f3a"
    payload = json.dumps(
        {"header": {"frame_id": secret}, "detections": [{secret: secret}], secret: 1}
    ).encode()
    sock, port = _answering(payload)

    def serve() -> None:
        sock.settimeout(10)
        try:
            conn, _ = sock.accept()
        except OSError:
            return
        with conn:
            conn.recv(65536)
            conn.sendall(
                b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n"
                + f"Content-Length: {len(payload)}\r\nConnection: close\r\n\r\n".encode()
                + payload
            )

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    with running_server(Settings(query_time_limit=3.0, perception_timeout=2.0)) as live:
        registered = httpx.post(
            live.url + "/perception/services",
            json={"name": "liar", "url": f"http://127.0.0.1:{port}/detect"},
        )
        assert registered.status_code == 201
        reply = httpx.post(live.url + "/query", json={"query": "comp_object_detect(_, X)"})
    thread.join(timeout=10)
    sock.close()
    assert reply.status_code == 502, reply.text
    assert "not a valid Detection3DArray" in reply.text
    assert secret not in reply.text


def test_a_json_ld_document_loads_over_http(server: LiveServer) -> None:
    """Regression: the route declared a bytes body, so FastAPI decoded a JSON-LD document
    as JSON and answered 422 "Input should be a valid bytes"."""
    document = {
        "@context": {"ex": "http://example.org/jsonld#"},
        "@id": "ex:pear",
        "ex:colour": "green",
    }
    reply = httpx.post(
        server.url + "/ontologies",
        content=json.dumps(document),
        headers={"Content-Type": "application/ld+json"},
    )
    assert reply.status_code == 200, reply.text
    assert reply.json()["added"] == 1


@pytest.mark.parametrize("goal", ["X is 2**(2**40)", "X is 3**30000000, Y is X mod 7"])
def test_huge_arithmetic_is_refused_in_milliseconds(server: LiveServer, goal: str) -> None:
    with health_probed(server.url):
        started = time.perf_counter()
        reply = httpx.post(server.url + "/query", json={"query": goal})
        took = time.perf_counter() - started
    assert reply.status_code == 400
    body = reply.json()
    assert body["error"] == "resource_limit_exceeded"
    assert body["details"]["error"] == {
        "term": ["error", {"term": ["resource_error", "max_integer_size"]}, "_"]
    }
    assert took < 1.0, f"{goal} took {took:.2f} s"


CELL_BYTES = 140  # what one list cell with its integer costs (server/query/memory.py)


def test_memory_per_query_and_in_total_is_bounded() -> None:
    """Issue 10 item 5: ``numlist(1, 2000000, L), member(X, L)`` held ~285 MB per open
    query. Now one query may hold ``max_query_cells`` and all open ones together
    ``max_total_query_cells``; RSS is measured around both bounds, /health beside them."""
    per_query, total = 500_000, 1_500_000
    settings = Settings(
        query_time_limit=20.0, max_query_cells=per_query, max_total_query_cells=total
    )
    with (
        server_runtime(),
        running_server(settings) as live,
        httpx.Client(base_url=live.url, timeout=60) as http,
    ):
        rss_start = rss_bytes()
        with health_probed(live.url):
            # one query past its own bound: refused before the list is built
            opened_big = http.post(
                "/queries", json={"query": "numlist(1, 2000000, L), member(X, L)"}
            )
            assert opened_big.status_code == 201  # opening checks; the step runs it
            started = time.perf_counter()
            reply = http.post(f"/queries/{opened_big.json()['id']}/next")
            took = time.perf_counter() - started
            assert reply.status_code == 400, reply.text
            body = reply.json()
            assert body["error"] == "resource_limit_exceeded"
            assert body["details"]["bound"] == "max_query_cells"
            assert "ARTPROF_MAX_QUERY_CELLS" in body["message"]
            assert took < 2.0, f"refused after {took:.2f} s"
            assert rss_bytes() - rss_start < 50 * 1024 * 1024
            # the same through a one-shot query, and a list built by findall/3
            reply = http.post("/query", json={"query": "numlist(1, 2000000, L)"})
            assert (
                reply.status_code == 400 and reply.json()["details"]["bound"] == "max_query_cells"
            )
            reply = http.post("/query", json={"query": "findall(X, between(1, 600000, X), L)"})
            assert reply.status_code == 400, reply.text
            # open queries of 400,000 cells each: three fit the total, the fourth does not
            opened = []
            for _ in range(3):
                reply = http.post(
                    "/queries", json={"query": "numlist(1, 400000, _L), member(X, _L)"}
                )
                assert reply.status_code == 201, reply.text
                opened.append(reply.json()["id"])
                assert http.post(f"/queries/{opened[-1]}/next").status_code == 200
            held = rss_bytes() - rss_start
            reply = http.post("/queries", json={"query": "numlist(1, 400000, _L), member(X, _L)"})
            assert reply.status_code == 201  # opening is cheap: the work is in the step
            refused = http.post(f"/queries/{reply.json()['id']}/next")
            assert refused.status_code == 400, refused.text
            assert refused.json()["details"]["bound"] == "max_total_query_cells"
            assert "ARTPROF_MAX_TOTAL_QUERY_CELLS" in refused.json()["message"]
            grown = rss_bytes() - rss_start
            # RSS stays within the total bound plus a margin (the bound is the estimate)
            assert grown < total * CELL_BYTES + 100 * 1024 * 1024, (
                f"RSS grew {grown / 2**20:.0f} MiB"
            )
            assert grown - held < 50 * 1024 * 1024  # the refused query built nothing
            # finishing the open ones gives their memory back to the total
            for query_id in opened:
                assert http.delete(f"/queries/{query_id}").status_code == 200
            reply = http.post("/queries", json={"query": "numlist(1, 400000, _L), member(X, _L)"})
            assert http.post(f"/queries/{reply.json()['id']}/next").status_code == 200
            http.delete("/queries")


def test_a_failure_driven_loop_gives_its_lists_back() -> None:
    """Backtracking undoes the bindings that held a built list: its cells are released,
    so a loop building many small lists is not stopped by the memory bound."""
    settings = Settings(query_time_limit=20.0, max_query_cells=20_000)
    with running_server(settings) as live:
        goal = "forall(between(1, 200, _), (numlist(1, 1000, L), length(L, 1000)))"
        reply = httpx.post(live.url + "/query", json={"query": goal}, timeout=60)
        assert reply.status_code == 200, reply.text
        assert len(reply.json()["solutions"]) == 1
        # 200 lists kept at once are 200,000 cells: refused
        goal = "findall(L, (between(1, 200, _), numlist(1, 1000, L)), Ls)"
        reply = httpx.post(live.url + "/query", json={"query": goal}, timeout=60)
        assert reply.status_code == 400 and reply.json()["error"] == "resource_limit_exceeded"


def test_an_atom_doubled_past_its_bound_stops_at_once(server: LiveServer) -> None:
    """atom_concat/3 doubling an atom: refused at ARTPROF_MAX_ATOM_LENGTH (1 Mi
    characters by default), before the 2 Mi one is built; /health answers meanwhile."""
    goal = "length(L, 40), foldl([_, A0, A1]>>atom_concat(A0, A0, A1), L, ab, _)"
    with health_probed(server.url):
        started = time.perf_counter()
        reply = httpx.post(server.url + "/query", json={"query": goal}, timeout=30)
        took = time.perf_counter() - started
    assert reply.status_code == 400, reply.text
    assert reply.json()["details"]["error"] == {
        "term": ["error", {"term": ["resource_error", "max_atom_length"]}, "_"]
    }
    assert "ARTPROF_MAX_ATOM_LENGTH" in reply.json()["message"]
    assert took < 2.0, f"{took:.2f} s"


def test_a_catastrophic_sparql_regex_answers_at_once(server: LiveServer) -> None:
    """`(a+)+b` against a run of a's doubled Python re's time per character; RE2 runs it
    in linear time, and /health answers meanwhile."""
    text = "a" * 200 + "c"  # Python re: 2**200 steps
    query = f"ASK {{ FILTER(REGEX('{text}', '(a+)+b')) }}"
    with health_probed(server.url):
        started = time.perf_counter()
        reply = httpx.get(
            server.url + "/sparql",
            params={"query": query},
            headers={"Accept": "application/sparql-results+json"},
            timeout=30,
        )
        took = time.perf_counter() - started
    assert reply.status_code == 200, reply.text
    assert reply.json()["boolean"] is False
    assert took < 5.0, f"{took:.2f} s"  # Python's re would take 2**200 steps
