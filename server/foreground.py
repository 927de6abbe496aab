"""Requests someone is waiting on, counted so that background work can make way for them.

A detection message is background work: a robot streams them, and nobody waits on one in
particular. A query is foreground: a task is blocked until it is answered. Both run as
Python in threads of one process, and CPython runs one thread's Python at a time,
handing the interpreter to a waiting thread only after the switch interval (1 ms in the
server, :func:`artprof_server.main.tune_runtime`). So the ingest's planning gives the
interpreter up of its own accord every few detections — but only while a foreground
request is in flight: each such handover is a thread switch, and on a detection stream
with nothing else to serve they cost 10-15 % of its throughput (bench/README.md).

The server's HTTP layer counts every request as foreground except those that are
background work themselves (a ``POST /detections``) or stay open as long as their client
(a subscription's event stream); WebSocket messages are not counted (the detection
stream is background, and the event socket's subscribers are served by the writes
themselves).
"""

from __future__ import annotations

import threading


class Foreground:
    """How many foreground requests are being answered now."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._in_flight = 0

    def begin(self) -> None:
        """A foreground request has arrived (pair with :meth:`end`)."""
        with self._lock:
            self._in_flight += 1

    def end(self) -> None:
        """A foreground request has been answered."""
        with self._lock:
            if self._in_flight <= 0:
                raise RuntimeError("Foreground.end without a matching begin")
            self._in_flight -= 1

    @property
    def in_flight(self) -> int:
        return self._in_flight

    @property
    def waiting(self) -> bool:
        """Whether someone waits on an answer now: background work should make way."""
        return self._in_flight > 0
