"""A fleet for real: two and three ``artprof-server`` processes on one PostgreSQL log
(a throwaway cluster), writes alternated between them and the answers compared, a
replica SIGKILLed in the middle of a stream of writes and PostgreSQL's connections
terminated under load. Nothing acknowledged may be lost, nothing half-applied may show.
A plan made on one replica is read and stepped on the others.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from live_server import free_port
from system_requirements import require_program

import artprof

SERVER = str(Path(sys.executable).with_name("artprof-server"))
NGINX_CONF = Path(__file__).resolve().parents[2] / "docker" / "fleet" / "nginx.conf"
NS = "http://example.org/fleet#"
BATCH = 4  # triples per batch: a batch shows whole or not at all
PARTS = "[" + ", ".join(f"'{NS}part{k}'" for k in range(BATCH)) + "]"


@dataclass
class Replica:
    name: str
    port: int
    process: subprocess.Popen[bytes]
    log: Path

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def kill(self) -> None:
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=20)


Start = Callable[[str], Replica]


@pytest.fixture
def start_replica(postgres_url: str, tmp_path: Path) -> Iterator[Start]:
    started: list[Replica] = []

    def start(name: str) -> Replica:
        port = free_port()
        env = {
            **os.environ,
            "ARTPROF_STORE": "postgres",
            "ARTPROF_STORE_URL": postgres_url,
            "ARTPROF_STORE_REPLICA": name,
            "ARTPROF_STORE_POLL_INTERVAL": "0.3",
            "ARTPROF_PORT": str(port),
        }
        log = tmp_path / f"{name}-{len(started)}.log"
        with open(log, "wb") as out:
            process = subprocess.Popen(
                [SERVER, "--log-level", "warning"], env=env, stdout=out, stderr=subprocess.STDOUT
            )
        replica = Replica(name, port, process, log)
        started.append(replica)
        return replica

    yield start
    for replica in started:
        if replica.process.poll() is None:
            replica.process.terminate()
            try:
                replica.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                replica.kill()


def wait_up(*replicas: Replica, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    for replica in replicas:
        while True:
            if replica.process.poll() is not None:
                pytest.fail(f"{replica.name} exited: {replica.log.read_text()}")
            try:
                if httpx.get(f"{replica.url}/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"{replica.name} did not start: {replica.log.read_text()}")
            time.sleep(0.1)


def batch(n: int) -> list[dict[str, object]]:
    return [
        {"subject": f"{NS}b{n}", "predicate": f"{NS}part{k}", "object": {"value": n}}
        for k in range(BATCH)
    ]


def parts_by_batch(url: str, position: int = 0) -> dict[int, int]:
    """How many triples of each batch a replica holds (read after ``position``)."""
    response = httpx.post(
        f"{url}/query",
        json={"query": f"member(P, {PARTS}), rdf(_, P, literal(type(_, N)))"},
        headers={"ARTProF-Read-After": str(position)} if position else {},
        timeout=30,
    )
    assert response.status_code == 200, response.text
    counts: dict[int, int] = {}
    for solution in response.json()["solutions"]:
        counts[solution["N"]] = counts.get(solution["N"], 0) + 1
    return counts


def position_of(url: str) -> int:
    return int(httpx.get(f"{url}/health", timeout=10).headers["ARTProF-Log-Position"])


@contextlib.contextmanager
def fleet_proxy(folder: Path, first: Replica, second: Replica) -> Iterator[str]:
    """The compose fleet's nginx (docker/fleet/nginx.conf, run by the real nginx) in
    front of two replicas: only the replicas' addresses and the port are replaced."""
    nginx = require_program("nginx", "nginx-light")
    port = free_port()
    conf = (
        NGINX_CONF.read_text()
        .replace("replica-1:8000", f"127.0.0.1:{first.port}")
        .replace("replica-2:8000", f"127.0.0.1:{second.port}")
        .replace("listen 8080;", f"listen 127.0.0.1:{port};")
    )
    (folder / "nginx.conf").write_text(conf)
    (folder / "logs").mkdir(exist_ok=True)
    process = subprocess.Popen(
        [
            nginx,
            "-p",
            str(folder),
            "-c",
            str(folder / "nginx.conf"),
            "-g",
            f"daemon off; pid {folder}/nginx.pid; error_log {folder}/logs/error.log;",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 30
        while True:
            if process.poll() is not None:
                pytest.fail(f"nginx exited: {process.stderr.read().decode()}")  # type: ignore[union-attr]
            try:
                if httpx.get(f"{url}/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                pytest.fail("nginx did not start")
            time.sleep(0.1)
        yield url
    finally:
        process.terminate()
        process.wait(timeout=20)


def written_on(replica: Replica) -> float:
    text = httpx.get(f"{replica.url}/metrics", timeout=10).text
    line = next(
        row
        for row in text.splitlines()
        if row.startswith('artprof_log_batches_total{origin="written"}')
    )
    return float(line.split()[-1])


def test_writes_alternated_over_three_replicas_read_back_anywhere(
    start_replica: Start, tmp_path: Path
) -> None:
    replicas = [start_replica(name) for name in ("r1", "r2", "r3")]
    wait_up(*replicas)
    for n in range(24):
        writer, reader = replicas[n % 3], replicas[(n + 1) % 3]
        written = httpx.post(f"{writer.url}/triples", json={"triples": batch(n)}, timeout=30)
        assert written.status_code == 200, written.text
        position = int(written.headers["ARTProF-Log-Position"])
        # Read-your-writes on another replica: it answers after applying the write.
        seen = httpx.post(
            f"{reader.url}/query",
            json={"query": f"rdf('{NS}b{n}', P, _)"},
            headers={"ARTProF-Read-After": str(position)},
            timeout=30,
        )
        assert seen.status_code == 200 and len(seen.json()["solutions"]) == BATCH
    head = max(position_of(r.url) for r in replicas)
    answers = [parts_by_batch(r.url, head) for r in replicas]
    assert answers[0] == answers[1] == answers[2] == {n: BATCH for n in range(24)}
    # Without any header, every replica is there within a second (notifications).
    last = httpx.post(f"{replicas[0].url}/triples", json={"triples": batch(99)}, timeout=30)
    assert last.status_code == 200
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline and not all(
        parts_by_batch(r.url).get(99) == BATCH for r in replicas[1:]
    ):
        time.sleep(0.02)
    assert all(parts_by_batch(r.url).get(99) == BATCH for r in replicas[1:])
    metrics = httpx.get(f"{replicas[1].url}/metrics").text
    for name in ("r1", "r2", "r3"):
        assert f'artprof_log_lag_batches{{replica="{name}"}}' in metrics
    # The Python client sends the newest position it saw along with every request (as
    # a load balancer's client would; here it is handed from one client to the other).
    with artprof.Prolog(replicas[0].url) as writer, artprof.Prolog(replicas[2].url) as reader:
        for n in range(5):
            writer.assert_triples([(f"{NS}c{n}", "rdf:type", "artprof:Apple")])
            assert writer._config.log_position > head
            reader._config.log_position = writer._config.log_position
            assert reader.once(f"rdfs_individual_of('{NS}c{n}', artprof:'Fruit')") == {}

    # Incremental queries stay on the replica that opened them: elsewhere, 404.
    opened = httpx.post(
        f"{replicas[0].url}/queries", json={"query": "member(X, [a, b])", "id": "held-by-r1"}
    )
    assert opened.status_code == 201, opened.text
    elsewhere = httpx.post(f"{replicas[1].url}/queries/held-by-r1/next")
    assert elsewhere.status_code == 404 and elsewhere.json()["error"] == "WRONG_ID"
    assert "lives on the server that opened it" in elsewhere.json()["message"]
    held = httpx.post(f"{replicas[0].url}/queries/held-by-r1/next")
    assert held.json()["solution"] == {"X": "a"}
    assert httpx.delete(f"{replicas[0].url}/queries/held-by-r1").status_code == 200
    # Plans are knowledge: made on r1, read and stepped on r2 and r3, read back on r1.
    # (An apple seen and no robot known: the plan navigates to it, step after step.)
    seen_apple = {
        "header": {"frame_id": "map", "stamp": {"sec": 5, "nanosec": 0}},
        "detections": [
            {
                "results": [{"hypothesis": {"class_id": "apple", "score": 0.9}}],
                "bbox": {
                    "center": {"position": {"x": 2.0, "y": 1.0, "z": 0.8}},
                    "size": {"x": 0.1, "y": 0.1, "z": 0.1},
                },
            }
        ],
    }
    assert httpx.post(f"{replicas[0].url}/detections", json=seen_apple).status_code == 200
    plan = httpx.post(f"{replicas[0].url}/plans", json={"task": "artprof:TakeAnAppleToPlate"})
    assert plan.status_code == 201, plan.text
    plan_id = plan.json()["id"]
    after = {"ARTProF-Read-After": plan.headers["ARTProF-Log-Position"]}
    made = httpx.get(f"{replicas[0].url}/plans/{plan_id}").json()
    assert httpx.get(f"{replicas[1].url}/plans/{plan_id}", headers=after).json() == made
    for n, replica in enumerate((replicas[1], replicas[2], replicas[1])):
        current = httpx.get(f"{replica.url}/plans/{plan_id}/next", headers=after).json()
        assert not current["done"] and current["step"] == n + 1, current
        stepped = httpx.post(
            f"{replica.url}/plans/{plan_id}/actions/{n + 1}/result",
            json={"status": "failed", "reason": f"failed on {replica.name}"},
            headers=after,
        )
        assert stepped.status_code == 200, stepped.text
        after = {"ARTProF-Read-After": stepped.headers["ARTProF-Log-Position"]}
        # Reporting on a step number no longer current is refused wherever it is sent.
        # Sent at once without Read-After: r1 may not have applied the step yet; its
        # write transaction catches up first and finds the plan stepped elsewhere.
        stale = httpx.post(
            f"{replicas[0].url}/plans/{plan_id}/actions/{n + 1}/result",
            json={"status": "failed"},
        )
        assert stale.status_code == 409, stale.text
    detail = httpx.get(f"{replicas[0].url}/plans/{plan_id}", headers=after).json()
    assert [h["outcome_reason"] for h in detail["history"]] == [
        "failed on r2",
        "failed on r3",
        "failed on r2",
    ]
    for replica in replicas[1:]:
        assert httpx.get(f"{replica.url}/plans/{plan_id}", headers=after).json() == detail

    # Behind the fleet's proxy (round robin): one client reads its own writes, whichever
    # replica answers, and an incremental query stays on the replica that holds it.
    before = [written_on(r) for r in replicas[:2]]
    with fleet_proxy(tmp_path, replicas[0], replicas[1]) as proxy, artprof.Prolog(proxy) as robot:
        for n in range(20):
            robot.assert_triples([(f"{NS}p{n}", "rdf:type", "artprof:Apple")])
            assert robot.once(f"rdfs_individual_of('{NS}p{n}', artprof:'Fruit')") == {}
        with robot.query("member(X, [a, b, c, d, e])") as query:
            assert [s["X"] for s in query.solutions()] == ["a", "b", "c", "d", "e"]
    after = [written_on(r) for r in replicas[:2]]
    # One write and one read per round: nginx's round robin sent every write to one
    # replica and so every read (which saw its write) to the other one.
    assert sorted(a - b for a, b in zip(after, before, strict=True)) == [0, 20]


def stream(url: str, first: int, acknowledged: list[int], stop: threading.Event) -> None:
    """Write batches until ``stop``; record the ones the replica acknowledged."""
    n = first
    with httpx.Client(timeout=5) as client:
        while not stop.is_set():
            try:
                answer = client.post(f"{url}/triples", json={"triples": batch(n)})
            except httpx.TransportError:
                if stop.is_set():
                    return
                time.sleep(0.05)
                continue
            if answer.status_code == 200:
                acknowledged.append(n)
            else:  # a 503 while the database connection is cut: not acknowledged
                assert answer.status_code == 503, answer.text
            n += 1


def assert_whole_and_complete(url: str, acknowledged: list[int], head: int) -> dict[int, int]:
    held = parts_by_batch(url, head)
    half = {n: parts for n, parts in held.items() if parts != BATCH}
    assert half == {}, f"half-applied batches on {url}: {half}"
    missing = sorted(set(acknowledged) - set(held))
    assert missing == [], f"acknowledged batches lost on {url}: {missing}"
    return held


def test_cut_connections_and_a_replica_killed_mid_stream_lose_nothing_acknowledged(
    start_replica: Start, postgres_cluster, postgres_url: str
) -> None:
    a, b = start_replica("k1"), start_replica("k2")
    wait_up(a, b)
    acknowledged: list[int] = []
    stop = threading.Event()
    writers = [
        threading.Thread(target=stream, args=(a.url, 0, acknowledged, stop)),
        threading.Thread(target=stream, args=(b.url, 100_000, acknowledged, stop)),
    ]
    for writer in writers:
        writer.start()
    time.sleep(1.0)
    for _ in range(3):  # PostgreSQL drops every connection of both replicas, under load
        assert postgres_cluster.terminate_connections(postgres_url) >= 1
        time.sleep(0.7)
    time.sleep(0.5)
    b.kill()  # SIGKILL in the middle of its stream of writes
    time.sleep(0.5)
    stop.set()
    for writer in writers:
        writer.join(timeout=30)
    assert len([n for n in acknowledged if n < 100_000]) > 3
    assert len([n for n in acknowledged if n >= 100_000]) > 3
    head = position_of(a.url)
    on_a = assert_whole_and_complete(a.url, acknowledged, head)
    again = start_replica("k2")  # the killed replica comes back and catches up
    wait_up(again)
    assert assert_whole_and_complete(again.url, acknowledged, head) == on_a
