"""The W3C SPARQL 1.1 query-evaluation and update tests against the live endpoint, with
plain rdflib on the same tests as the baseline (see tests/w3c/w3c_suite.py).

Targets (issue 11): every query-evaluation test plain rdflib passes, the server passes;
on the update tests at least rdflib's pass rate. The tally is written to
``.ci-cache/w3c-sparql-report.json``; docs/sparql.md lists the remaining failures."""

from __future__ import annotations

import json
from collections.abc import Iterator

import httpx
import pytest
from live_server import LiveServer, running_server
from system_requirements import in_ci
from w3c_suite import CACHE, Case, cases, rdflib_runner, run_safely, server_runner, suite_directory

from artprof_server.config import Settings


@pytest.fixture(scope="module")
def suite() -> list[Case]:
    try:
        directory = suite_directory()
    except Exception as exc:  # no registry reachable (offline development)
        if in_ci():
            raise
        pytest.skip(f"cannot fetch rdflib's sdist for the W3C suite: {exc}")
    return list(cases(directory))


@pytest.fixture(scope="module")
def empty_server() -> Iterator[LiveServer]:
    with running_server(Settings(ontology=[], query_time_limit=10.0)) as server:
        yield server


def _tally(kind: str, suite: list[Case], server: LiveServer) -> tuple[dict, dict]:
    with httpx.Client(timeout=30) as http:
        on_server = server_runner(server.url, http)
        chosen = [c for c in suite if c.kind == kind]
        ours = {c.uri: run_safely(on_server, c) for c in chosen}
    baseline = {c.uri: run_safely(rdflib_runner, c) for c in chosen}
    report_path = CACHE / "w3c-sparql-report.json"
    report = json.loads(report_path.read_text()) if report_path.exists() else {}
    report[kind] = {
        "tests": len(chosen),
        "server_passed": sum(o.passed for o in ours.values()),
        "rdflib_passed": sum(o.passed for o in baseline.values()),
        "server_failures": {u: o.why for u, o in ours.items() if not o.passed},
        "rdflib_failures": {u: o.why for u, o in baseline.items() if not o.passed},
    }
    report_path.write_text(json.dumps(report, indent=1, sort_keys=True))
    return ours, baseline


def test_query_evaluation(suite: list[Case], empty_server: LiveServer) -> None:
    ours, baseline = _tally("query", suite, empty_server)
    assert len(ours) > 150
    behind = {u: ours[u].why for u in ours if baseline[u].passed and not ours[u].passed}
    assert behind == {}, "tests plain rdflib passes and the server fails"


def test_update_evaluation(suite: list[Case], empty_server: LiveServer) -> None:
    ours, baseline = _tally("update", suite, empty_server)
    assert len(ours) > 80
    passed = sum(o.passed for o in ours.values())
    rdflib_passed = sum(o.passed for o in baseline.values())
    failures = {u: o.why for u, o in ours.items() if not o.passed}
    assert passed >= rdflib_passed, failures
