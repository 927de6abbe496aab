"""Live subscriptions: write -> event latency under a detection stream, and what idle
subscriptions cost the ingest.

    python bench/bench_events.py                 # about a minute and a half
    python bench/bench_events.py --rate 5000     # the issue's target stream rate

The server runs in a child process (``artprof-server``, as ``artprof demo`` starts it);
the client is one asyncio loop here:

1. **Latency.** 1,000 subscriptions on one ``/events`` socket: 990 about classes that
   are never seen (idle) and 10 about apples. A feeder streams cup detections over
   ``/detections/stream`` at ``--rate`` detections/s (messages of ``--batch``); every
   ``--probe-every`` seconds a probe posts one new apple over HTTP and times the moment
   the first apple subscription reports it. p50 / p99 of those delays, and the rate the
   server really ingested meanwhile.
2. **Ingest with idle subscriptions.** Detection messages streamed as fast as the
   server takes them, with no subscription and then with 1,000 idle ones (rounds
   alternate; medians of the rates); the ratio should stay within 1.3x.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import time
from typing import Any

import httpx
import websockets
from _common import percentile, print_table, server_process
from bench_perception import detection

HEADER = ["from", "stream asked (det/s)", "ingested (det/s)", "probes", "p50", "p90", "p99", "max"]
IDLE_CLASSES = ["Bowl", "Watermelon", "Football", "Bottle", "Banana", "Orange", "Plate"]
APPLES = "rdfs_individual_of(X, artprof:'Apple'), latest_detection(X, _)"


def message(detections: list[dict[str, Any]], stamp: float) -> str:
    sec = int(stamp)
    return json.dumps(
        {
            "header": {
                "stamp": {"sec": sec, "nanosec": int((stamp - sec) * 1e9)},
                "frame_id": "map",
            },
            "detections": detections,
        }
    )


def cups(batch: int, frame: int) -> list[dict[str, Any]]:
    """The same ``batch`` cups seen again (tracked by position, so updates, not new
    objects), each moved a little every frame."""
    wobble = 0.001 * (frame % 10)
    return [detection("cup", 0.5 * (i % 40) + wobble, 0.5 * (i // 40), 0.09) for i in range(batch)]


async def subscribe_many(ws: Any, goals: list[str]) -> list[str]:
    for goal in goals:
        await ws.send(json.dumps({"subscribe": {"query": goal}}))
    ids = []
    while len(ids) < len(goals):
        reply = json.loads(await ws.recv())
        if "subscribed" not in reply:
            raise RuntimeError(f"subscription refused: {reply}")
        ids.append(reply["subscribed"])
    return ids


def idle_goals(n: int) -> list[str]:
    return [
        f"rdfs_individual_of(X, artprof:'{IDLE_CLASSES[i % len(IDLE_CLASSES)]}'), "
        f"latest_detection(X, _), X \\== artprof:n{i}"
        for i in range(n)
    ]


async def feed(url: str, rate: float, batch: int, stop: asyncio.Event, counter: list[int]) -> None:
    """Stream cup detections at ``rate`` per second until ``stop``."""
    async with websockets.connect(url.replace("http", "ws") + "/detections/stream") as feed_ws:
        period = batch / rate
        frame = 0
        start = time.perf_counter()
        while not stop.is_set():
            await feed_ws.send(message(cups(batch, frame), 1000.0 + frame * 0.01))
            reply = json.loads(await feed_ws.recv())
            if not reply.get("ok"):
                raise RuntimeError(f"ingest failed: {reply}")
            counter[0] += batch
            frame += 1
            delay = start + frame * period - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)


async def latency(url: str, rate: float, batch: int, probes: int, every: float) -> dict[str, Any]:
    async with websockets.connect(url.replace("http", "ws") + "/events", max_queue=None) as ws:
        await subscribe_many(ws, idle_goals(990))
        watch = await subscribe_many(ws, [APPLES] * 10)
        stop = asyncio.Event()
        counter = [0]
        feeder = asyncio.create_task(feed(url, rate, batch, stop, counter))
        seen: dict[str, float] = {}
        wanted = watch[0]

        async def read() -> None:
            async for text in ws:
                event = json.loads(text)
                if event.get("subscription") == wanted:
                    for solution in event.get("added", ()):
                        seen.setdefault(solution["X"], time.perf_counter())

        reader = asyncio.create_task(read())
        await asyncio.sleep(2.0)  # let the stream settle
        delays, after_ack = [], []
        ingested_before, t0 = counter[0], time.perf_counter()
        async with httpx.AsyncClient(base_url=url, timeout=30) as http:
            for n in range(probes):
                apple = [detection("apple", 100.0 + 2 * n, 100.0, 0.08)]
                sent = time.perf_counter()
                r = await http.post(
                    "/detections",
                    content=message(apple, 5000.0 + n),
                    headers={"content-type": "application/json"},
                )
                acked = time.perf_counter()
                iri = r.json()["objects"][0]["object"]
                while iri not in seen:
                    if time.perf_counter() - sent > 10:
                        raise RuntimeError("no event within 10 s")
                    await asyncio.sleep(0.0005)
                delays.append(seen[iri] - sent)
                after_ack.append(max(0.0, seen[iri] - acked))
                await asyncio.sleep(every)
        ingest_rate = (counter[0] - ingested_before) / (time.perf_counter() - t0)
        stop.set()
        await feeder
        reader.cancel()
    return {"delays": delays, "after_ack": after_ack, "ingest_rate": ingest_rate}


async def ingest_rate(url: str, batch: int, messages: int) -> float:
    async with websockets.connect(url.replace("http", "ws") + "/detections/stream") as feed_ws:
        start = time.perf_counter()
        for frame in range(messages):
            await feed_ws.send(message(cups(batch, frame), 2000.0 + frame * 0.01))
            json.loads(await feed_ws.recv())
        return batch * messages / (time.perf_counter() - start)


async def idle_cost(url: str, batch: int, messages: int, rounds: int) -> tuple[float, float]:
    without, with_idle = [], []
    for _ in range(rounds):
        without.append(await ingest_rate(url, batch, messages))
        async with websockets.connect(url.replace("http", "ws") + "/events") as ws:
            await subscribe_many(ws, idle_goals(1000))
            with_idle.append(await ingest_rate(url, batch, messages))
        await asyncio.sleep(0.5)  # the server drops the socket's subscriptions
    return statistics.median(without), statistics.median(with_idle)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=5000.0, help="detections/s streamed")
    parser.add_argument("--batch", type=int, default=100, help="detections per message")
    parser.add_argument("--probes", type=int, default=100)
    parser.add_argument("--probe-every", type=float, default=0.05)
    parser.add_argument("--messages", type=int, default=60, help="per ingest round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    with server_process() as url:
        httpx.delete(url + "/graphs/abox", timeout=30)
        measured = asyncio.run(latency(url, args.rate, args.batch, args.probes, args.probe_every))
        rows = []
        for what in ("delays", "after_ack"):
            ms = [d * 1000 for d in measured[what]]
            rows.append(
                [
                    "POST sent -> event" if what == "delays" else "POST answered -> event",
                    int(args.rate),
                    int(measured["ingest_rate"]),
                    len(ms),
                    percentile(ms, 50),
                    percentile(ms, 90),
                    percentile(ms, 99),
                    max(ms),
                ]
            )
        print_table(
            "write -> event with 1,000 subscriptions under a detection stream (ms)",
            HEADER,
            rows,
        )
        without, with_idle = asyncio.run(idle_cost(url, args.batch, args.messages, args.rounds))
        print_table(
            "ingest over /detections/stream, no subscription vs 1,000 idle ones",
            ["subscriptions", "detections/s (median)", "slowdown"],
            [[0, int(without), 1.0], [1000, int(with_idle), without / with_idle]],
        )


if __name__ == "__main__":
    main()
