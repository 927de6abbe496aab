"""Perception ingest benchmark (not a test): ``python bench/bench_perception.py``.

Starts a real server (uvicorn on 127.0.0.1, in a child process so the client does not
share its interpreter) with the perception routes wired in, then measures over HTTP:

1. ingest rate of ``POST /detections`` in batches of 100 detections — sightings of known,
   untracked objects (spatial association) — with 1k objects known and with 100k known;
2. ``POST /query`` latency (p50) idle, and while another client ingests continuously.

Prints a table of medians. Options: ``--batches N`` (timed batches per row),
``--size-jitter`` (bbox sizes change every sighting, so each sighting also replaces the
object's three size triples), ``--history N`` (``detection_history`` of the server).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import socket
import statistics
import subprocess
import sys
import threading
import time
from typing import Any

import httpx

LABELS = ("apple", "banana", "orange", "cup", "plate", "bowl", "water bottle", "box")
SPACING = 1.0  # metres between known objects: far beyond the association radius


def serve(port: int, history: int, tune: bool) -> None:
    """Child process: the app as services.py will build it, plus the perception router.

    ``tune``: the process settings suggested for the server's main (fewer cyclic-GC
    passes over the large, acyclic heap of triples; a shorter GIL switch interval so
    short queries are not queued behind a long ingest)."""
    if tune:  # what artprof-server's main does
        from artprof_server.main import tune_runtime

        tune_runtime()
    import uvicorn

    from artprof_server.api.app import create_app
    from artprof_server.config import Settings

    app = create_app(Settings(detection_history=history))
    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning", access_log=False)


def position(i: int, side: int) -> tuple[float, float]:
    return (SPACING * (i % side), SPACING * (i // side))


def detection(label: str, x: float, y: float, size: float) -> dict[str, Any]:
    return {
        "id": "",
        "results": [{"hypothesis": {"class_id": label, "score": 0.9}}],
        "bbox": {
            "center": {
                "position": {"x": x, "y": y, "z": 0.8},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            },
            "size": {"x": size, "y": size, "z": size},
        },
    }


class Scene:
    """Known objects on a grid; sightings jitter a few mm around each one."""

    def __init__(self) -> None:
        self.count = 0
        self.side = 400  # grid columns: 100k objects fit in 400 x 250 m
        self.stamp = 1_700_000_000.0
        self.rng = random.Random(7)

    def _message(self, dets: list[dict[str, Any]]) -> bytes:
        self.stamp += 0.01
        sec = int(self.stamp)
        header = {
            "stamp": {"sec": sec, "nanosec": int((self.stamp - sec) * 1e9)},
            "frame_id": "map",
        }
        return json.dumps({"header": header, "detections": dets}).encode()

    def new_objects(self, n: int) -> bytes:
        dets = []
        for i in range(self.count, self.count + n):
            x, y = position(i, self.side)
            dets.append(detection(LABELS[i % len(LABELS)], x, y, 0.08))
        self.count += n
        return self._message(dets)

    def sightings(self, n: int, jitter_size: bool) -> bytes:
        dets = []
        for i in self.rng.sample(range(self.count), n):
            x, y = position(i, self.side)
            size = 0.08 + (self.rng.uniform(-0.005, 0.005) if jitter_size else 0.0)
            dets.append(
                detection(
                    LABELS[i % len(LABELS)],
                    x + self.rng.uniform(-0.01, 0.01),
                    y + self.rng.uniform(-0.01, 0.01),
                    size,
                )
            )
        return self._message(dets)


def post(client: httpx.Client, body: bytes) -> dict[str, Any]:
    r = client.post("/detections", content=body, headers={"Content-Type": "application/json"})
    r.raise_for_status()
    return r.json()


def populate(client: httpx.Client, scene: Scene, total: int) -> None:
    # a message holds at most 256 detections (perception.messages.MAX_DETECTIONS_PER_MESSAGE)
    while scene.count < total:
        body = post(client, scene.new_objects(min(256, total - scene.count)))
        assert all(o["status"] == "new" for o in body["objects"])


def ingest_rate(client: httpx.Client, scene: Scene, batches: int, jitter: bool) -> float:
    """Median detections/s over ``batches`` timed batches of 100 sightings."""
    bodies = [scene.sightings(100, jitter) for _ in range(batches + 3)]
    for body in bodies[:3]:  # warm-up
        post(client, body)
    times = []
    for body in bodies[3:]:
        start = time.perf_counter()
        result = post(client, body)
        times.append(time.perf_counter() - start)
        assert all(o["status"] == "updated" for o in result["objects"]), "association failed"
    return 100 / statistics.median(times)


def query_p50(client: httpx.Client, queries: list[str], rounds: int) -> float:
    times = []
    for i in range(rounds):
        start = time.perf_counter()
        r = client.post("/query", json={"query": queries[i % len(queries)]})
        times.append(time.perf_counter() - start)
        r.raise_for_status()
    return statistics.median(times) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=60)
    parser.add_argument("--known", type=int, nargs=2, default=(1_000, 100_000))
    parser.add_argument("--size-jitter", action="store_true")
    parser.add_argument("--history", type=int, default=50)
    parser.add_argument("--tune", action="store_true", help="GC thresholds, switch interval")
    parser.add_argument("--serve", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        serve(args.serve, args.history, args.tune)
        return

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    child = subprocess.Popen(
        [sys.executable, __file__, "--serve", str(port), "--history", str(args.history)]
        + (["--tune"] if args.tune else []),
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    url = f"http://127.0.0.1:{port}"
    rows: list[tuple[str, str]] = []
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(url + "/health", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline or child.poll() is not None:
                raise SystemExit("the server did not start")
            time.sleep(0.1)

        scene = Scene()
        rates: dict[int, float] = {}
        with httpx.Client(base_url=url, timeout=120) as client:
            for known in args.known:
                start = time.perf_counter()
                populate(client, scene, known)
                setup = time.perf_counter() - start
                rates[known] = ingest_rate(client, scene, args.batches, args.size_jitter)
                rows.append(
                    (
                        f"ingest, {known:,} objects known (det/s, median of batches)",
                        f"{rates[known]:,.0f}",
                    )
                )
                rows.append((f"  (populating to {known:,} objects took)", f"{setup:.1f} s"))
            small, large = args.known
            rows.append(
                (
                    f"ingest slowdown {small:,} -> {large:,} known (x)",
                    f"{rates[small] / rates[large]:.2f}",
                )
            )

            # Query latency: point queries on objects, as a robot's task would ask.
            objects = [f"http://artprof.org/kb/object/Apple_{i}" for i in range(1, 50)]
            queries = [f"object_pose('{o}', P)" for o in objects] + [
                "rdfs_individual_of(artprof:'Apple', artprof:'Fruit')",
                f"object_size('{objects[0]}', L, W, H)",
            ]
            idle = query_p50(client, queries, 200)
            stop = threading.Event()
            ingested = [0]

            def background() -> None:
                with httpx.Client(base_url=url, timeout=120) as c:
                    while not stop.is_set():
                        post(c, scene.sightings(100, args.size_jitter))
                        ingested[0] += 100

            worker = threading.Thread(target=background, daemon=True)
            worker.start()
            time.sleep(0.5)
            t0, n0 = time.perf_counter(), ingested[0]
            busy = query_p50(client, queries, 200)
            rate = (ingested[0] - n0) / (time.perf_counter() - t0)
            stop.set()
            worker.join(timeout=60)
            rows.append(("POST /query p50, idle (ms)", f"{idle:.2f}"))
            rows.append(("POST /query p50, ingest running (ms)", f"{busy:.2f}"))
            rows.append(("  ingest rate meanwhile (det/s)", f"{rate:,.0f}"))
            rows.append(("query slowdown under ingest (x)", f"{busy / idle:.2f}"))
    finally:
        child.terminate()
        child.wait(timeout=30)

    width = max(len(r[0]) for r in rows)
    print(
        f"\nperception benchmark (history {args.history}, size jitter {args.size_jitter}, "
        f"tuned {args.tune}, "
        f"{os.cpu_count()} CPUs)"
    )
    print("-" * (width + 14))
    for name, value in rows:
        print(f"{name:<{width}}  {value:>10}")


if __name__ == "__main__":
    main()
