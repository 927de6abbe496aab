"""Operator selection benchmark (issue 4): ranking among 1,000 operators.

    python bench/bench_operators.py [--operators 1000] [--repeat 50]

For one novel object (a detected apple with measured size and no operator of its own),
every ``PickingUpAnObject`` operator is ranked by Eq. 1. Medians in ms, side by side:

* in-process, warm (nothing written since the last ranking);
* in-process after a perception write (the object's pose and size change: observed
  properties, so the schema-level cache survives);
* in-process after a schema write (a new operator: everything is recomputed);
* over HTTP, ``GET /operators`` on a real uvicorn on 127.0.0.1, after a detection.
"""

from __future__ import annotations

import argparse
import random

import httpx
from _common import median, print_table, running_server, time_calls
from rdflib import RDF, Literal, URIRef

from artprof_server.config import Settings
from artprof_server.namespaces import ARTPROF as A
from artprof_server.operators import rank_operators
from artprof_server.services import build_services

APPLE = URIRef("http://artprof.org/kb/object/apple_bench")
SHAPES = [A.Sphere, A.Cylinder, A.Cuboid]
MATERIALS = [A.FruitMaterial, A.Plastic, A.Metal, A.Wood]


def add_operators(kb, n: int) -> None:
    """``n`` operators, each for its own object class with random features."""
    rng = random.Random(7)
    triples = []
    for i in range(n):
        cls = URIRef(f"http://artprof.org/ontology#BenchThing{i}")
        op = URIRef(f"http://artprof.org/ontology#pickingUpBenchThing{i}")
        triples += [
            (cls, RDF.type, URIRef("http://www.w3.org/2002/07/owl#Class")),
            (cls, URIRef("http://www.w3.org/2000/01/rdf-schema#subClassOf"), A.Object),
            (cls, A.shapeOfObject, rng.choice(SHAPES)),
            (cls, A.materialOfObject, rng.choice(MATERIALS)),
            (cls, A.typicalLength, Literal(rng.uniform(0.02, 0.4))),
            (cls, A.typicalWidth, Literal(rng.uniform(0.02, 0.4))),
            (cls, A.typicalHeight, Literal(rng.uniform(0.02, 0.4))),
            (op, RDF.type, A.Algorithm),
            (op, A.operatorAction, A.PickingUpAnObject),
            (op, A.objectActedOn, cls),
            (op, A.serviceName, Literal("pick_top")),
        ]
    kb.add(triples, graph="tbox")


def detect(kb, x: float) -> None:
    kb.add(
        [
            (APPLE, RDF.type, A.Apple),
            (APPLE, A.positionX, Literal(x)),
            (APPLE, A.length, Literal(0.08 + x / 1000)),
        ]
    )


def in_process(n: int, repeat: int) -> list[list[object]]:
    services = build_services(Settings())
    kb = services.kb
    add_operators(kb, n)
    detect(kb, 0.0)
    rank = lambda: rank_operators(kb, A.PickingUpAnObject, APPLE)  # noqa: E731
    best = rank()[0]
    counter = iter(range(1, 10**9))

    def after_detection() -> None:
        detect(kb, next(counter) * 1e-3)
        rank()

    def after_schema_write() -> None:
        i = next(counter)
        kb.add([(URIRef(f"http://x/extra{i}"), RDF.type, A.Algorithm)])
        rank()

    warm = median(time_calls(rank, repeat=repeat)) * 1e3
    detection = median(time_calls(after_detection, repeat=repeat)) * 1e3
    schema = median(time_calls(after_schema_write, repeat=max(5, repeat // 10), warmup=1)) * 1e3
    services.close()
    return [
        ["in-process, warm", n, warm, str(best.operator).split("#")[-1]],
        ["in-process, after a detection", n, detection, ""],
        ["in-process, after a new operator", n, schema, ""],
    ]


def over_http(n: int, repeat: int, limit: int | None) -> list[object]:
    with running_server(Settings()) as server, httpx.Client(base_url=server.url) as client:
        add_operators(server.services.kb, n)
        counter = iter(range(1, 10**9))

        def call() -> None:
            detect(server.services.kb, next(counter) * 1e-3)
            r = client.get(
                "/operators",
                params={"action": "artprof:PickingUpAnObject", "object": str(APPLE)}
                | ({"limit": limit} if limit else {}),
            )
            r.raise_for_status()

        detect(server.services.kb, 0.0)
        t = median(time_calls(call, repeat=repeat)) * 1e3
    what = f"best {limit}" if limit else "all"
    return [f"HTTP GET /operators ({what}), after a detection", n, t, ""]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--operators", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=50)
    args = parser.parse_args()
    rows = in_process(args.operators, args.repeat)
    rows.append(over_http(args.operators, args.repeat, None))
    rows.append(over_http(args.operators, args.repeat, 1))
    print_table(
        "Operator ranking for one novel object, median ms (target < 10 ms in-process)",
        ["case", "operators", "p50 ms", "best"],
        rows,
    )


if __name__ == "__main__":
    main()
