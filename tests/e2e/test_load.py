"""A bounded load in CI (issue 10, item 8): 8 clients of mixed reads, writes, detections,
plans, SPARQL and incremental queries for 30 s against ``artprof-server`` in its own
process on 127.0.0.1. No 5xx, no request answered otherwise than its kind expects, and
afterwards the server holds exactly what it acknowledged (tests/load_mix.py). The
latencies are the benchmark's business (bench/bench_load.py), not asserted here."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from load_mix import KINDS, check_consistency, run_load, seed_scene

from artprof_bridge.demo import LocalServer


@pytest.mark.timeout(300)
def test_eight_clients_for_thirty_seconds_leave_a_consistent_server() -> None:
    with LocalServer() as server:
        seed_scene(server.url)
        result = run_load(server.url, clients=8, duration=30.0)
        assert not result.server_errors(), result.server_errors()
        assert not result.unexpected, result.unexpected[:5]
        # every kind really ran, and often enough to have overlapped with the others
        for kind in KINDS:
            assert len(result.latencies[kind]) >= 8, (kind, len(result.latencies[kind]))
        assert result.asserted and result.retracted and result.plans_kept
        assert check_consistency(server.url, result) == []
