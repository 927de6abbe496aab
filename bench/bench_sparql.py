"""SPARQL bounds and costs (issues 10 and 11).

    python bench/bench_sparql.py [--repeat 5] [--limit 2.0]

Prints medians:
* a cartesian ``COUNT(*)`` (three patterns over the shipped ontology) against
  ``artprof-server`` in its own process with ``ARTPROF_QUERY_TIME_LIMIT=limit``: the time
  to its 400 ``time_limit_exceeded`` and that time over the limit (target below 1.5),
  and ``GET /health`` p50/p99 measured while it runs (target below 100 ms);
* ``REGEX('a'*40 + 'c', '(a+)+b')`` (exponential in Python's ``re``) in process;
* a query's first evaluation (parsed) against a repeat (from the prepared-query cache).
"""

from __future__ import annotations

import argparse
import os
import threading
import time

import httpx
from _common import median, percentile, print_table, server_process, time_calls

from artprof_server.config import Settings
from artprof_server.services import build_services

CARTESIAN = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"


def stop_and_health(url: str, repeat: int) -> tuple[list[float], list[float]]:
    stops: list[float] = []
    health: list[float] = []
    with httpx.Client(base_url=url, timeout=60) as client:
        for _ in range(repeat):
            done = threading.Event()

            def heavy(done: threading.Event = done) -> None:
                start = time.perf_counter()
                reply = client.post(
                    "/sparql",
                    content=CARTESIAN,
                    headers={"content-type": "application/sparql-query"},
                )
                assert reply.status_code == 400 and reply.json()["error"] == "time_limit_exceeded"
                stops.append(time.perf_counter() - start)
                done.set()

            worker = threading.Thread(target=heavy)
            worker.start()
            with httpx.Client(base_url=url, timeout=10) as probe:
                while not done.is_set():
                    start = time.perf_counter()
                    probe.get("/health").raise_for_status()
                    health.append(time.perf_counter() - start)
                    time.sleep(0.02)
            worker.join()
    return stops, health


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--limit", type=float, default=2.0)
    args = parser.parse_args()
    os.environ["ARTPROF_QUERY_TIME_LIMIT"] = str(args.limit)
    with server_process() as url:
        stops, health = stop_and_health(url, args.repeat)
    print_table(
        f"SPARQL cartesian COUNT(*) with a {args.limit} s limit (server process)",
        ["stop p50 s", "stop / limit", "health p50 ms", "health p99 ms", "health samples"],
        [
            [
                f"{median(stops):.2f}",
                f"{median(stops) / args.limit:.2f}",
                f"{median(health) * 1e3:.1f}",
                f"{percentile(health, 99) * 1e3:.1f}",
                len(health),
            ]
        ],
    )
    services = build_services(Settings(query_time_limit=30.0))
    sparql = services.sparql
    regex = "ASK { FILTER(REGEX('" + "a" * 40 + "c', '(a+)+b')) }"
    t_regex = median(time_calls(lambda: sparql.query(regex), repeat=20)) * 1e3
    text = "SELECT ?c WHERE { ?c rdfs:subClassOf+ artprof:Fruit } ORDER BY ?c"
    first: list[float] = []
    for n in range(10):
        fresh = f"{text} # {n}"
        start = time.perf_counter()
        sparql.query(fresh)
        first.append(time.perf_counter() - start)
    t_repeat = median(time_calls(lambda: sparql.query(text), repeat=30)) * 1e3
    services.close()
    print_table(
        "SPARQL in process",
        [
            "REGEX (a+)+b on 41 chars ms",
            "new text ms (parse)",
            "repeated text ms (cached)",
            "ratio",
        ],
        [
            [
                f"{t_regex:.2f}",
                f"{median(first) * 1e3:.2f}",
                f"{t_repeat:.2f}",
                f"{median(first) * 1e3 / t_repeat:.1f}",
            ]
        ],
    )


if __name__ == "__main__":
    main()
