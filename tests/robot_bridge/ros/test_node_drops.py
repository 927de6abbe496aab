"""artprof-ros when the server is slower than the topic (here: not there at all): the
bounded queue drops the oldest messages, counts them in detection_stats and warns in
rosout, and forwards what it kept once the server answers."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from live_server import free_port, running_server
from ros_support import RosNode, artprof_ros, run_caller

import artprof
from artprof_server.config import Settings

NS = "/drop_test"
STATS = f"{NS}/detection_stats"
TOPIC = f"{NS}/detections"


@pytest.fixture
def late_server_port() -> int:
    return free_port()


@pytest.fixture
def small_queue_node(
    ros_python: Path,
    ros_env: dict[str, str],
    ros_home: Path,
    labels_file: Path,
    late_server_port: int,
) -> Iterator[RosNode]:
    with artprof_ros(
        ros_python,
        ros_env,
        f"http://127.0.0.1:{late_server_port}",
        [
            "--labels",
            str(labels_file),
            "--queue-size",
            "5",
            "--detections-topic",
            TOPIC,
            "--json-prolog-ns",
            "",
            "--rosprolog-ns",
            "",
            "--plan-ns",
            NS,
            "--node-name",
            "artprof_ros_drop_test",
            "--timeout",
            "2",
        ],
        log_path=ros_home / "artprof-ros-drop.log",
        services=[STATS],
    ) as running:
        yield running


def test_a_full_queue_drops_the_oldest_counts_and_warns(
    ros_python: Path, ros_env: dict[str, str], small_queue_node: RosNode, late_server_port: int
) -> None:
    messages = [
        {
            "sec": 1_700_003_000 + i,
            "detections": [
                {"ids": [[0, 0.9]], "pos": [3.0 * i, 5.0, 0.7], "size": [0.08, 0.08, 0.08]}
            ],
        }
        for i in range(20)
    ]
    seen = run_caller(
        ros_python,
        ros_env,
        "publish_unanswered",
        {"topic": TOPIC, "stats_service": STATS, "messages": messages},
    )
    # 20 received; the queue holds 5, a batch being retried may hold up to 5 more for a
    # moment; every other one is dropped and counted.
    assert seen["received"] == 20 and seen["forwarded"] == 0
    assert 10 <= seen["dropped"] <= 15
    assert "dropped the oldest" in small_queue_node.log()
    assert "cannot reach the server" in small_queue_node.log()
    with running_server(Settings(query_time_limit=5.0), port=late_server_port) as server:
        deadline = time.monotonic() + 60
        while True:
            now = run_caller(ros_python, ros_env, "stats", {"stats_service": STATS})
            if now["forwarded"] + now["rejected"] >= 5 and now["queued"] == 0:
                break
            assert time.monotonic() < deadline, now
            time.sleep(0.2)
        # Drops always take the oldest, so the queue's five are the five newest frames.
        assert (now["forwarded"], now["dropped"], now["rejected"]) == (5, 15, 0)
        with artprof.Prolog(server.url) as prolog:
            found = prolog.all_solutions(
                "rdfs_individual_of(O, artprof:'Apple'), rdf_has(O, artprof:latestDetection, D), "
                "rdf_has(D, artprof:timestamp, literal(type(_, T)))"
            )
        assert sorted(round(s["T"]) - 1_700_003_000 for s in found) == [15, 16, 17, 18, 19]
