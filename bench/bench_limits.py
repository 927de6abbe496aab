"""How fast each hardening limit answers, and what /health does meanwhile (issue 10).

``python bench/bench_limits.py [--repeat N]``: ``artprof-server`` in its own process;
each adversarial request is sent ``N`` times (median and worst response time), with
``GET /health`` probed every 20 ms from another thread (median and worst latency).
"""

from __future__ import annotations

import argparse
import json
import threading
import time

import httpx
from _common import median, print_table, server_process

BILLION_LAUGHS = (
    '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
    + "".join(
        f'<!ENTITY {c} "{("&" + p + ";") * 10}">' for p, c in zip("abcdefg", "bcdefgh", strict=True)
    )
    + ']><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
    'xmlns:ex="http://ex.org/"><rdf:Description rdf:about="http://ex.org/x">'
    "<ex:p>&h;</ex:p></rdf:Description></rdf:RDF>"
)

CASES: list[tuple[str, dict]] = [
    ("X is 2**(2**40)", {"method": "POST", "url": "/query", "json": {"query": "X is 2**(2**40)"}}),
    (
        "X is 3**30000000, Y is X mod 7",
        {"method": "POST", "url": "/query", "json": {"query": "X is 3**30000000, Y is X mod 7"}},
    ),
    (
        "17 MiB body (Content-Length)",
        {
            "method": "POST",
            "url": "/rules",
            "content": b"x" * (17 * 1024 * 1024),
            "headers": {"Content-Type": "text/plain"},
        },
    ),
    (
        "query text of 100 kB",
        {"method": "POST", "url": "/query", "json": {"query": "X = '" + "a" * 100_000 + "'"}},
    ),
    (
        "RDF/XML billion laughs",
        {
            "method": "POST",
            "url": "/ontologies",
            "content": BILLION_LAUGHS,
            "headers": {"Content-Type": "application/rdf+xml"},
        },
    ),
    (
        "repeated JSON key",
        {
            "method": "POST",
            "url": "/query",
            "content": b'{"query": "true", "query": "true"}',
            "headers": {"Content-Type": "application/json"},
        },
    ),
    (
        "numlist(1,2000000,L), member(X,L) (memory)",
        {"method": "POST", "url": "/query", "json": {"query": "numlist(1,2000000,L), member(X,L)"}},
    ),
    (
        "atom_concat doubling (atom length)",
        {
            "method": "POST",
            "url": "/query",
            "json": {
                "query": "length(L, 40), foldl([_, A0, A1]>>atom_concat(A0, A0, A1), L, ab, _)"
            },
        },
    ),
    (
        "SPARQL REGEX (a+)+b on 200 a's",
        {
            "method": "GET",
            "url": "/sparql",
            "params": {"query": "ASK { FILTER(REGEX('" + "a" * 200 + "c', '(a+)+b')) }"},
            "headers": {"Accept": "application/sparql-results+json"},
        },
    ),
    (
        "retract((precondition(A,B,C) :- D))",
        {
            "method": "POST",
            "url": "/query",
            "json": {"query": "retract((precondition(A,B,C) :- D))"},
        },
    ),
]


def probe_health(url: str, stop: threading.Event, out: list[float]) -> None:
    with httpx.Client(timeout=30) as client:
        while not stop.is_set():
            start = time.perf_counter()
            client.get(url + "/health")
            out.append(time.perf_counter() - start)
            stop.wait(0.02)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rows = []
    with server_process() as url, httpx.Client(base_url=url, timeout=60) as client:
        for name, request in CASES:
            latencies: list[float] = []
            stop = threading.Event()
            prober = threading.Thread(target=probe_health, args=(url, stop, latencies))
            prober.start()
            times, statuses = [], set()
            for _ in range(args.repeat):
                start = time.perf_counter()
                reply = client.request(**request)
                times.append(time.perf_counter() - start)
                statuses.add(reply.status_code)
            deadline = time.monotonic() + 10
            while len(latencies) < 5 and time.monotonic() < deadline:
                time.sleep(0.02)  # a fast refusal: a few probes after it still count
            stop.set()
            prober.join()
            rows.append(
                [
                    name,
                    "/".join(str(s) for s in sorted(statuses)),
                    median(times) * 1000,
                    max(times) * 1000,
                    median(latencies) * 1000,
                    max(latencies) * 1000,
                ]
            )
    print_table(
        f"Limits ({args.repeat} requests each; /health every 20 ms meanwhile)",
        ["request", "status", "p50 ms", "max ms", "/health p50 ms", "/health max ms"],
        rows,
    )
    print(json.dumps({"cases": len(rows)}))


if __name__ == "__main__":
    main()
