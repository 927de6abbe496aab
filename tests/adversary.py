"""Tools for the hardening tests: /health timed beside an adversarial request, a listener
that fails a test when the server connects to it, and the server process's RSS."""

from __future__ import annotations

import socket
import statistics
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import httpx
import psutil

# /health must answer within this while an adversarial request runs (issue 10, item 5).
HEALTH_BUDGET = 0.100
# A stalled event loop or a held GIL shows as seconds; one slow probe on a loaded CI
# machine is not a stall. The median must meet the budget, no probe may take this long.
HEALTH_STALL = 2.0


@dataclass
class HealthProbe:
    """Times ``GET /health`` every ``period`` seconds in a thread until stopped."""

    url: str
    period: float = 0.02
    latencies: list[float] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        with httpx.Client(timeout=HEALTH_STALL * 5) as client:
            while not self._stop.is_set():
                start = time.perf_counter()
                try:
                    reply = client.get(self.url + "/health")
                    if reply.status_code != 200:
                        self.failures.append(f"HTTP {reply.status_code}")
                except httpx.HTTPError as exc:
                    self.failures.append(f"{type(exc).__name__}: {exc}")
                self.latencies.append(time.perf_counter() - start)
                self._stop.wait(self.period)

    def start(self) -> HealthProbe:
        self._thread.start()
        time.sleep(self.period * 3)  # a few probes before the adversary starts
        return self

    def stop(self, at_least: int = 3) -> None:
        """Stop after at least ``at_least`` probes (a fast refusal ends before many)."""
        deadline = time.monotonic() + HEALTH_STALL * 5
        while len(self.latencies) < at_least and time.monotonic() < deadline:
            time.sleep(self.period)
        self._stop.set()
        self._thread.join(timeout=HEALTH_STALL * 6)

    @property
    def median(self) -> float:
        return statistics.median(self.latencies)

    def assert_healthy(self) -> None:
        assert not self.failures, f"/health failed meanwhile: {self.failures[:3]}"
        assert len(self.latencies) >= 3, "too few /health probes ran"
        worst = max(self.latencies)
        assert self.median < HEALTH_BUDGET, (
            f"/health median {self.median * 1000:.0f} ms over {len(self.latencies)} probes"
        )
        assert worst < HEALTH_STALL, f"/health stalled for {worst:.2f} s"


@contextmanager
def health_probed(url: str) -> Iterator[HealthProbe]:
    """Run the block with /health probed beside it; assert it stayed healthy."""
    probe = HealthProbe(url).start()
    try:
        yield probe
    finally:
        probe.stop()
    probe.assert_healthy()


class Tripwire:
    """A TCP listener on 127.0.0.1 that records every connection made to it: a test
    passes its URL where the server must never go and asserts ``connections == 0``."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.connections = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except (TimeoutError, OSError):
                continue
            self.connections += 1
            conn.close()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.sock.close()


@contextmanager
def tripwire() -> Iterator[Tripwire]:
    wire = Tripwire()
    try:
        yield wire
    finally:
        time.sleep(0.2)  # a late connection still counts
        wire.close()


def rss_bytes() -> int:
    """This process's resident set size (the tests' servers run in it)."""
    return psutil.Process().memory_info().rss
