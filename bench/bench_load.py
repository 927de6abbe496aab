"""Latency per kind of request under a bounded mixed load (issue 10, item 8).

``python bench/bench_load.py [--clients 8] [--duration 30]``: ``artprof-server`` in its
own process on 127.0.0.1; ``--clients`` threads of mixed reads, writes, detections, plans,
SPARQL and incremental queries (tests/load_mix.py, the same load the CI test checks) for
``--duration`` seconds; p50/p99 per kind, the request rate, and the consistency check.
"""

from __future__ import annotations

import argparse
import json

from _common import median, percentile, print_table, server_process
from load_mix import KINDS, check_consistency, run_load, seed_scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--duration", type=float, default=30.0)
    args = parser.parse_args()
    with server_process() as url:
        seed_scene(url)
        result = run_load(url, clients=args.clients, duration=args.duration)
        problems = check_consistency(url, result)
    rows = []
    for kind in KINDS:
        times = result.latencies[kind]
        statuses = "/".join(f"{s}" for s in sorted(result.statuses[kind]))
        rows.append(
            [kind, len(times), statuses, median(times) * 1000, percentile(times, 99) * 1000]
        )
    print_table(
        f"Mixed load: {args.clients} clients, {args.duration:.0f} s, "
        f"{result.requests / args.duration:.0f} requests/s",
        ["kind", "requests", "statuses", "p50 ms", "p99 ms"],
        rows,
    )
    print(
        f"\n5xx: {result.server_errors() or 'none'}; unexpected: {len(result.unexpected)}; "
        f"consistency: {problems or 'ok'}"
    )
    print(json.dumps({"requests": result.requests, "problems": len(problems)}))


if __name__ == "__main__":
    main()
