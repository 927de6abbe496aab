"""Core benchmark (issue 2): instance enumeration and query round trips.

    python bench/bench_core.py [--sizes 10000 100000] [--repeat 30]

Prints medians (and ratios) side by side in one run:
* ``rdfs_individual_of(X, artprof:'Fruit')`` over an ABox of N objects under the Fruit
  hierarchy: through the engine (findall/3 and aggregate_all(count)), the knowledge
  base's index alone, and rdflib's SPARQL on the same data (SWI-Prolog semweb, its HTTP
  server and pengines are measured beside the engine by ``bench_anchors.py``);
* over HTTP against ``artprof-server`` in its own process on 127.0.0.1: ``POST /query``
  for a one-solution query against ``GET /health`` (the HTTP floor), p50 and p99.
"""

from __future__ import annotations

import argparse

import httpx
from _common import median, percentile, print_table, server_process, time_calls
from rdflib import RDF, URIRef

from artprof_server.config import Settings
from artprof_server.main import tune_runtime
from artprof_server.namespaces import ARTPROF
from artprof_server.services import build_services

FRUITS = ["Apple", "Orange", "Banana", "Watermelon"]


def populate(services, n: int) -> None:
    kb = services.kb
    triples = [
        (URIRef(f"http://artprof.org/kb/bench/obj_{i}"), RDF.type, ARTPROF[FRUITS[i % len(FRUITS)]])
        for i in range(n)
    ]
    kb.add(triples)


def measure_enumeration(n: int, repeat: int) -> list[object]:
    # SPARQL must return every row (the endpoint's cap is a per-request limit)
    services = build_services(Settings(max_solutions_per_request=10_000_000, query_time_limit=600))
    populate(services, n)
    # The process settings artprof-server runs with (GC thresholds, frozen start-up heap).
    tune_runtime()
    engine, kb = services.engine, services.kb

    def findall() -> None:
        text = "findall(X, rdfs_individual_of(X, artprof:'Fruit'), L)"
        assert engine.query(text).next_solution() is not None

    def count() -> None:
        text = "aggregate_all(count, rdfs_individual_of(X, artprof:'Fruit'), C)"
        sol = engine.query(text).next_solution()
        assert sol is not None and int(sol["C"]) == n

    def index_only() -> None:
        assert len(kb.individuals_of(ARTPROF.Fruit)) == n

    sparql_text = "SELECT DISTINCT ?x WHERE { ?c rdfs:subClassOf* artprof:Fruit . ?x a ?c }"

    def sparql() -> None:
        assert len(services.sparql.query(sparql_text).bindings) == n

    reps = repeat if n <= 10_000 else max(5, repeat // 3)
    t_findall = median(time_calls(findall, repeat=reps)) * 1e3
    t_count = median(time_calls(count, repeat=reps)) * 1e3
    t_index = median(time_calls(index_only, repeat=reps)) * 1e3
    t_sparql = median(time_calls(sparql, repeat=max(3, reps // 5), warmup=1)) * 1e3
    services.close()
    return [n, t_findall, t_count, t_index, t_sparql, f"{t_sparql / t_findall:.1f}x"]


def enumeration(sizes: list[int], repeat: int) -> None:
    rows = [measure_enumeration(n, repeat) for n in sizes]
    print_table(
        "rdfs_individual_of(X, artprof:'Fruit'), in-process, median ms",
        [
            "objects",
            "engine findall",
            "engine count",
            "kb index",
            "rdflib SPARQL",
            "SPARQL / findall",
        ],
        rows,
    )


def http_round_trip(repeat: int) -> None:
    with server_process() as url, httpx.Client(base_url=url) as client:
        body = {"query": "rdfs_subclass_of(artprof:'Apple', X), X == artprof:'Fruit'"}
        assert client.post("/query", json=body).json()["solutions"]

        def health() -> None:
            client.get("/health").raise_for_status()

        def query() -> None:
            client.post("/query", json=body).raise_for_status()

        n = max(200, repeat * 20)
        t_health = time_calls(health, repeat=n, warmup=50)
        t_query = time_calls(query, repeat=n, warmup=50)
        rows = [
            [
                "GET /health (floor)",
                median(t_health) * 1e3,
                percentile(t_health, 99) * 1e3,
                1 / median(t_health),
                "1.00x",
            ],
            [
                "POST /query (one solution)",
                median(t_query) * 1e3,
                percentile(t_query, 99) * 1e3,
                1 / median(t_query),
                f"{median(t_query) / median(t_health):.2f}x",
            ],
        ]
        print_table(
            "HTTP round trip, one keep-alive client on 127.0.0.1",
            ["request", "p50 ms", "p99 ms", "req/s at p50", "p50 / floor"],
            rows,
        )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    enumeration(args.sizes, args.repeat)
    http_round_trip(args.repeat)


if __name__ == "__main__":
    main()
