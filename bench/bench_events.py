"""Live subscriptions: write -> event latency under a detection stream, and what idle
subscriptions cost the ingest.

    python bench/bench_events.py                      # about three minutes
    python bench/bench_events.py --rate 5000 --rate 1500   # latency at each rate
    python bench/bench_events.py --only idle --rounds 9    # the ratio alone

The server runs in a child process (``artprof-server``, as ``artprof demo`` starts it);
the client is one asyncio loop here:

1. **Latency.** 1,000 subscriptions on one ``/events`` socket: 990 about classes that
   are never seen (idle) and 10 about apples. A feeder streams cup detections over
   ``/detections/stream`` at ``--rate`` detections/s (messages of ``--batch``); every
   ``--probe-every`` seconds a probe posts one new apple over HTTP and times the moment
   the first apple subscription reports it. p50 / p99 of those delays, the rate the
   server really ingested meanwhile, and how long the 1,000 subscriptions took to make
   (one socket, before the stream starts).
2. **Ingest with idle subscriptions.** Detection messages streamed as fast as the
   server takes them, with no subscription and with 1,000 idle ones, ``--rounds``
   times (the order alternates from round to round, so drift falls on both sides);
   medians, the spread over the rounds, and the median of the per-round ratios, which
   should stay within 1.3x.

The feeder keeps up to ``--window`` messages in flight on its socket (the server
answers them in order, one reply each): waiting for each reply before sending the next
(``--window 1``, what the benchmark did before) leaves the server idle for a round trip
and the client's encoding of the next message, every message.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import time
from typing import Any

import httpx
import psutil
import websockets
from _common import percentile, print_table
from bench_perception import detection

from artprof_bridge.demo import LocalServer

HEADER = [
    "from",
    "stream asked (det/s)",
    "ingested (det/s)",
    "probes",
    "p50",
    "p90",
    "p99",
    "max",
    "lost events",
    "1,000 subscribed (s)",
]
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


def connect(url: str, path: str, **options: Any) -> Any:
    """A WebSocket to the server without keepalive pings: on a loaded machine a pong
    that waits behind a busy event loop for 20 s closed the socket (1011) mid-run, and
    a benchmark on 127.0.0.1 has no dead peer to detect."""
    return websockets.connect(url.replace("http", "ws") + path, ping_interval=None, **options)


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


class Feeder:
    """One ``/detections/stream`` socket with up to ``window`` messages in flight."""

    def __init__(self, ws: Any, window: int) -> None:
        self.ws = ws
        self.slots = asyncio.Semaphore(window)
        self.sent = 0
        self.acked = 0
        self.reader = asyncio.create_task(self._read())

    async def _read(self) -> None:
        async for text in self.ws:
            reply = json.loads(text)
            if not reply.get("ok"):
                raise RuntimeError(f"ingest failed: {reply}")
            self.acked += 1
            self.slots.release()

    async def send(self, text: str) -> None:
        await self.slots.acquire()
        if self.reader.done():
            self.reader.result()  # raises what the reader met
            raise RuntimeError("the stream closed")
        await self.ws.send(text)
        self.sent += 1

    async def drain(self) -> None:
        while self.acked < self.sent:
            if self.reader.done():
                self.reader.result()
                raise RuntimeError("the stream closed with messages unanswered")
            await asyncio.sleep(0.001)
        self.reader.cancel()


async def feed(
    url: str, rate: float, batch: int, window: int, stop: asyncio.Event, counter: list[int]
) -> None:
    """Stream cup detections at ``rate`` per second until ``stop``; ``counter[0]``
    counts the detections acknowledged."""
    async with connect(url, "/detections/stream") as feed_ws:
        feeder = Feeder(feed_ws, window)
        period = batch / rate
        frame = 0
        start = time.perf_counter()
        while not stop.is_set():
            await feeder.send(message(cups(batch, frame), 1000.0 + frame * 0.01))
            counter[0] = feeder.acked * batch
            frame += 1
            delay = start + frame * period - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)
        await feeder.drain()


async def latency(
    url: str, rate: float, batch: int, window: int, probes: int, every: float
) -> dict[str, Any]:
    async with connect(url, "/events", max_queue=None) as ws:
        subscribing = time.perf_counter()
        await subscribe_many(ws, idle_goals(990))
        watch = await subscribe_many(ws, [APPLES] * 10)
        subscribed_s = time.perf_counter() - subscribing
        stop = asyncio.Event()
        counter = [0]
        feeder = asyncio.create_task(feed(url, rate, batch, window, stop, counter))
        seen: dict[str, float] = {}
        wanted = watch[0]

        lost = [0]

        async def read() -> None:
            async for text in ws:
                event = json.loads(text)
                if event.get("subscription") == wanted:
                    # A reader that fell behind (the outbox bound) gets one "lost" event
                    # with the current solutions instead of the changes: the apple is
                    # seen in it just the same (counted: it says the client was slow).
                    if event.get("lost"):
                        lost[0] += 1
                    found = event.get("solutions", ()) if event.get("lost") else ()
                    for solution in [*event.get("added", ()), *found]:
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
                        raise RuntimeError(f"no event for probe {n} ({iri}) within 10 s")
                    await asyncio.sleep(0.0005)
                delays.append(seen[iri] - sent)
                after_ack.append(max(0.0, seen[iri] - acked))
                await asyncio.sleep(every)
        ingest_rate = (counter[0] - ingested_before) / (time.perf_counter() - t0)
        stop.set()
        await feeder
        reader.cancel()
    return {
        "delays": delays,
        "after_ack": after_ack,
        "ingest_rate": ingest_rate,
        "lost": lost[0],
        "subscribed_s": subscribed_s,
    }


class ServerCpu:
    """CPU seconds the server process used (all its threads): per detection, what the
    ingest costs whatever else the machine runs meanwhile."""

    def __init__(self, pid: int) -> None:
        self.process = psutil.Process(pid)

    def seconds(self) -> float:
        times = self.process.cpu_times()
        return float(times.user + times.system)


async def ingest_rate(
    url: str, batch: int, window: int, messages: int, first: int, cpu: ServerCpu
) -> tuple[float, float]:
    """Detections/s of ``messages`` messages streamed as fast as they are taken (the
    clock stops at the last reply), and the server's CPU µs per detection meanwhile.
    ``first``: the first frame number (each round goes on from the last: every sighting
    is newer than the one before)."""
    async with connect(url, "/detections/stream") as feed_ws:
        feeder = Feeder(feed_ws, window)
        start, used = time.perf_counter(), cpu.seconds()
        for frame in range(first, first + messages):
            await feeder.send(message(cups(batch, frame), 2000.0 + frame * 0.01))
        await feeder.drain()
        elapsed, used = time.perf_counter() - start, cpu.seconds() - used
        return batch * messages / elapsed, used / (batch * messages) * 1e6


Rounds = dict[bool, list[tuple[float, float]]]  # idle subscriptions? -> [(det/s, CPU µs)]


async def idle_cost(
    url: str, batch: int, window: int, messages: int, rounds: int, cpu: ServerCpu
) -> Rounds:
    """Per round: (rate, server CPU per detection) with no subscription and with 1,000
    idle ones."""
    measured: Rounds = {False: [], True: []}
    frame = 0
    await ingest_rate(url, batch, window, messages, frame, cpu)  # warm-up: histories fill
    frame += messages
    for round_number in range(rounds):
        for idle in (False, True) if round_number % 2 == 0 else (True, False):
            if idle:
                async with connect(url, "/events") as ws:
                    await subscribe_many(ws, idle_goals(1000))
                    measured[True].append(
                        await ingest_rate(url, batch, window, messages, frame, cpu)
                    )
                await asyncio.sleep(0.5)  # the server drops the socket's subscriptions
            else:
                measured[False].append(await ingest_rate(url, batch, window, messages, frame, cpu))
            frame += messages
    return measured


def _spread(values: list[float]) -> list[float]:
    return [statistics.median(values), min(values), max(values)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--rate",
        type=float,
        action="append",
        help="detections/s streamed in the latency phase (repeat for several; 5000)",
    )
    parser.add_argument("--batch", type=int, default=100, help="detections per message")
    parser.add_argument("--window", type=int, default=4, help="stream messages in flight")
    parser.add_argument("--probes", type=int, default=100)
    parser.add_argument("--probe-every", type=float, default=0.05)
    parser.add_argument("--messages", type=int, default=60, help="per ingest round")
    parser.add_argument("--rounds", type=int, default=7, help="ingest rounds per side")
    parser.add_argument("--only", choices=["latency", "idle"], help="one phase only")
    args = parser.parse_args()
    with LocalServer() as server:
        url = server.url
        assert server.process is not None
        cpu = ServerCpu(server.process.pid)
        httpx.delete(url + "/graphs/abox", timeout=30)
        if args.only != "idle":
            rows = []
            for rate in args.rate or [5000.0]:
                # each rate from an empty ABox: the probes' apples (and the stream's
                # stamps) start again, so they must not meet the last phase's objects
                httpx.delete(url + "/graphs/abox", timeout=30)
                measured = asyncio.run(
                    latency(url, rate, args.batch, args.window, args.probes, args.probe_every)
                )
                for what in ("delays", "after_ack"):
                    ms = [d * 1000 for d in measured[what]]
                    rows.append(
                        [
                            "POST sent -> event" if what == "delays" else "POST answered -> event",
                            int(rate),
                            int(measured["ingest_rate"]),
                            len(ms),
                            percentile(ms, 50),
                            percentile(ms, 90),
                            percentile(ms, 99),
                            max(ms),
                            measured["lost"],
                            measured["subscribed_s"],
                        ]
                    )
            print_table(
                "write -> event with 1,000 subscriptions under a detection stream (ms)",
                HEADER,
                rows,
            )
        if args.only != "latency":
            measured_rounds = asyncio.run(
                idle_cost(url, args.batch, args.window, args.messages, args.rounds, cpu)
            )
            rows = []
            for idle in (False, True):
                rates = [rate for rate, _ in measured_rounds[idle]]
                costs = [us for _, us in measured_rounds[idle]]
                rows.append(
                    [
                        1000 if idle else 0,
                        int(statistics.median(rates)),
                        int(min(rates)),
                        int(max(rates)),
                        statistics.median(costs),
                        min(costs),
                        max(costs),
                    ]
                )
            print_table(
                f"ingest over /detections/stream, no subscription vs 1,000 idle ones "
                f"({args.rounds} rounds, window {args.window})",
                [
                    "subscriptions",
                    "det/s median",
                    "det/s min",
                    "det/s max",
                    "server CPU µs/det median",
                    "min",
                    "max",
                ],
                rows,
            )
            rate_ratios = [a / b for (a, _), (b, _) in zip(*measured_rounds.values(), strict=True)]
            cost_ratios = [b / a for (_, a), (_, b) in zip(*measured_rounds.values(), strict=True)]
            print_table(
                "slowdown with 1,000 idle subscriptions (per round, paired)",
                ["measure", "median", "min", "max"],
                [
                    ["det/s without / with", *_spread(rate_ratios)],
                    ["CPU µs/det with / without", *_spread(cost_ratios)],
                ],
            )


if __name__ == "__main__":
    main()
