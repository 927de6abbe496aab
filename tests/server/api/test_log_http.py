"""The knowledge log over HTTP on a real uvicorn (SQLite store): positions in headers,
read-after waits and refusals, /health and /metrics in Prometheus text."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from prometheus_client.parser import text_string_to_metric_families

from artprof_server.config import Settings

TRIPLE = {"subject": "artprof:a1", "predicate": "rdf:type", "object": "artprof:Apple"}


def metrics(url: str) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    response = httpx.get(f"{url}/metrics")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/plain; version=0.0.4")
    return {
        (sample.name, tuple(sorted(sample.labels.items()))): sample.value
        for family in text_string_to_metric_families(response.text)
        for sample in family.samples
    }


@pytest.fixture
def sqlite_server(tmp_path: Path, live_server_factory):
    settings = Settings(
        store="sqlite",
        store_path=tmp_path / "kb.sqlite3",
        query_time_limit=2.0,
        store_read_after_timeout=0.5,
    )
    return live_server_factory(settings)


def test_writes_report_their_log_position_and_metrics_count_them(sqlite_server) -> None:
    url = sqlite_server.url
    start = int(httpx.get(f"{url}/health").headers["ARTProF-Log-Position"])
    assert start >= 1  # the shipped ontology was logged at the first start
    before = metrics(url)
    written = httpx.post(f"{url}/triples", json={"triples": [TRIPLE]})
    assert written.status_code == 200
    assert int(written.headers["ARTProF-Log-Position"]) == start + 1
    health = httpx.get(f"{url}/health").json()
    assert health["store"] == "sqlite"
    assert health["log"] == {
        "replica": "local",
        "position": start + 1,
        "head": start + 1,
        "lag": 0,
        "batches_per_second": pytest.approx(health["log"]["batches_per_second"]),
    }
    after = metrics(url)
    assert after[("artprof_log_head", ())] == start + 1
    assert after[("artprof_log_position", ())] == start + 1
    assert after[("artprof_log_lag_batches", (("replica", "local"),))] == 0
    written_key = ("artprof_log_batches_total", (("origin", "written"),))
    assert after[written_key] == before[written_key] + 1
    assert after[("artprof_log_batches_per_second", ())] > 0
    assert after[("artprof_log_up", ())] == 1
    assert after[("artprof_triples", ())] == health["triples"]


def test_read_after_a_reached_position_answers_at_once(sqlite_server) -> None:
    url = sqlite_server.url
    position = httpx.post(f"{url}/triples", json={"triples": [TRIPLE]}).headers[
        "ARTProF-Log-Position"
    ]
    answer = httpx.post(
        f"{url}/query",
        json={"query": "rdfs_individual_of(artprof:a1, artprof:'Fruit')"},
        headers={"ARTProF-Read-After": position},
    )
    assert answer.status_code == 200 and answer.json()["solutions"] == [{}]


def test_read_after_a_position_never_written_is_refused_in_time(sqlite_server) -> None:
    url = sqlite_server.url
    position = int(httpx.get(f"{url}/health").headers["ARTProF-Log-Position"])
    answer = httpx.get(f"{url}/health", headers={"ARTProF-Read-After": str(position + 1000)})
    assert answer.status_code == 503
    body = answer.json()
    assert body["error"] == "store_unavailable"
    assert (
        f"reached log position {position}, not {position + 1000}, within 0.5 s" in body["message"]
    )


def test_a_malformed_read_after_header_is_a_400_naming_it(sqlite_server) -> None:
    answer = httpx.get(f"{sqlite_server.url}/health", headers={"ARTProF-Read-After": "soon"})
    assert answer.status_code == 400
    assert answer.json()["details"] == {"header": "ARTProF-Read-After"}
    assert "'soon'" in answer.json()["message"]


def test_the_memory_store_sends_no_position_and_no_log_metrics(live_server) -> None:
    health = httpx.get(f"{live_server.url}/health")
    assert "ARTProF-Log-Position" not in health.headers
    assert health.json()["store"] == "memory" and health.json()["log"] is None
    found = metrics(live_server.url)
    assert ("artprof_triples", ()) in found
    assert not any(name.startswith("artprof_log") for name, _ in found)
