"""The detection forwarder against a real server: single posts, batches over the
stream, the bounded queue's drops, refusals, and a server that comes up late."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from typing import Any

import pytest
from live_server import LiveServer, free_port, running_server

import artprof
from artprof_bridge.ros.forwarder import DetectionForwarder, stream_url
from artprof_server.config import Settings


def frame(i: int, label: str = "apple", size: float = 0.08) -> dict[str, Any]:
    return {
        "header": {"stamp": {"sec": 1_700_000_000 + i, "nanosec": 0}, "frame_id": "map"},
        "detections": [
            {
                "results": [{"hypothesis": {"class_id": label, "score": 0.9}}],
                "bbox": {
                    "center": {"position": {"x": 2.0 * i, "y": 0.0, "z": 0.7}},
                    "size": {"x": size, "y": size, "z": size},
                },
            }
        ],
    }


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    with running_server(Settings(query_time_limit=5.0)) as live:
        yield live


@pytest.fixture
def prolog(server: LiveServer) -> Iterator[artprof.Prolog]:
    with artprof.Prolog(server.url, timeout=30) as client:
        client.clear_graph("abox")
        yield client


def apples(prolog: artprof.Prolog) -> int:
    return int(prolog.once("aggregate_all(count, rdfs_individual_of(_, artprof:'Apple'), N)")["N"])


def test_stream_url() -> None:
    assert stream_url("http://h:8000/") == "ws://h:8000/detections/stream"
    assert stream_url("https://h") == "wss://h/detections/stream"


def test_one_message_is_posted_and_a_backlog_goes_as_one_batch(prolog: artprof.Prolog) -> None:
    forwarder = DetectionForwarder(prolog, queue_size=100, max_batch=50)
    forwarder.submit(frame(0))
    forwarder.start()
    assert forwarder.flush(30)
    assert (forwarder.stats().forwarded, forwarder.stats().batches) == (1, 1)
    forwarder.stop()
    # Queued while no sender runs: the next start sends the backlog as one batch.
    backlog = DetectionForwarder(prolog, queue_size=100, max_batch=50)
    for i in range(1, 21):
        backlog.submit(frame(i))
    backlog.start()
    assert backlog.flush(30)
    stats = backlog.stats()
    backlog.stop()
    assert (stats.forwarded, stats.batches, stats.rejected, stats.dropped) == (20, 1, 0, 0)
    assert apples(prolog) == 21


def test_a_full_queue_drops_the_oldest_counts_and_warns(
    prolog: artprof.Prolog, caplog: pytest.LogCaptureFixture
) -> None:
    forwarder = DetectionForwarder(prolog, queue_size=5, max_batch=50)
    with caplog.at_level(logging.WARNING, logger="artprof_ros.detections"):
        for i in range(12):
            forwarder.submit(frame(i))
    assert forwarder.stats().dropped == 7 and forwarder.stats().queued == 5
    assert "detection queue full (5 messages): dropped the oldest" in caplog.text
    forwarder.start()
    assert forwarder.flush(30)
    forwarder.stop()
    assert forwarder.stats().forwarded == 5
    with artprof.Prolog(prolog.base_url) as check:
        stamps = check.all_solutions(
            "rdfs_individual_of(O, artprof:'Apple'), rdf_has(O, artprof:latestDetection, D), "
            "rdf_has(D, artprof:timestamp, literal(type(_, T)))"
        )
    # The newest five frames (7..11) survived.
    assert sorted(round(s["T"]) - 1_700_000_000 for s in stamps) == [7, 8, 9, 10, 11]


def test_refused_messages_are_counted_and_warned_single_and_batched(
    prolog: artprof.Prolog, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="artprof_ros.detections"):
        single = DetectionForwarder(prolog).start()
        single.submit(frame(0, size=0.0))
        assert single.flush(30)
        single.stop()
        batched = DetectionForwarder(prolog, max_batch=10)
        batched.submit(frame(1))
        batched.submit(frame(2, size=-1.0))
        batched.submit(frame(3))
        batched.start()
        assert batched.flush(30)
        batched.stop()
    assert (single.stats().rejected, single.stats().forwarded) == (1, 0)
    assert (batched.stats().rejected, batched.stats().forwarded, batched.stats().batches) == (
        1,
        2,
        1,
    )
    assert "the server refused a detection message" in caplog.text
    assert "size" in caplog.text
    assert apples(prolog) == 2


def test_a_server_that_comes_up_late_gets_everything(caplog: pytest.LogCaptureFixture) -> None:
    port = free_port()
    with artprof.Prolog(f"http://127.0.0.1:{port}", timeout=5) as prolog:
        forwarder = DetectionForwarder(prolog, max_backoff=0.2).start()
        with caplog.at_level(logging.WARNING, logger="artprof_ros.detections"):
            for i in range(3):
                forwarder.submit(frame(i))
            deadline = time.monotonic() + 30
            while "cannot reach the server" not in caplog.text:
                assert time.monotonic() < deadline
                time.sleep(0.05)
        assert forwarder.stats().forwarded == 0
        with running_server(Settings(query_time_limit=5.0), port=port):
            assert forwarder.flush(60)
            forwarder.stop()
            stats = forwarder.stats()
            assert (stats.forwarded, stats.dropped, stats.rejected) == (3, 0, 0)
            assert apples(prolog) == 3
