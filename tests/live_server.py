"""A real uvicorn serving an ARTProF app on 127.0.0.1, for tests and benchmarks."""

from __future__ import annotations

import gc
import socket
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import httpx
import uvicorn

from artprof_server.api.app import create_app
from artprof_server.config import Settings


@contextmanager
def server_runtime() -> Iterator[None]:
    """Run the block with the process settings ``artprof-server`` applies at start
    (:func:`artprof_server.main.tune_runtime`: frozen start-up heap, larger young
    generation, short GIL switch interval), then restore the test process's own. For
    tests that measure how a server in this process answers while it builds large terms:
    with Python's default collector thresholds, full collections over a million live
    cells hold the GIL for a while (/health waited 0.44 s beside four 400,000-cell
    lists; 0.03 s with the server's settings)."""
    from artprof_server.main import tune_runtime

    thresholds, interval = gc.get_threshold(), sys.getswitchinterval()
    tune_runtime()
    try:
        yield
    finally:
        gc.unfreeze()
        gc.set_threshold(*thresholds)
        sys.setswitchinterval(interval)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class LiveServer:
    """A real uvicorn serving an ARTProF app in a background thread."""

    def __init__(self, settings: Settings, port: int | None = None) -> None:
        # Bound before uvicorn starts, so no other process can take the port meanwhile.
        self.socket = socket.socket()
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.socket.bind(("127.0.0.1", port or 0))
        self.port = self.socket.getsockname()[1]
        self.settings = settings
        self.app = create_app(settings)
        self.services = self.app.state.services
        config = uvicorn.Config(self.app, log_level="warning", lifespan="on")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.socket]}, daemon=True
        )

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> LiveServer:
        self.thread.start()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/health", timeout=1).status_code == 200:
                    return self
            except httpx.TransportError:
                time.sleep(0.05)
        raise RuntimeError("server did not start")

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=20)
        self.socket.close()


@contextmanager
def running_server(settings: Settings, port: int | None = None) -> Iterator[LiveServer]:
    server = LiveServer(settings, port).start()
    try:
        yield server
    finally:
        server.stop()
