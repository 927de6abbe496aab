"""A real ARTProF server for the client tests: uvicorn on 127.0.0.1, in a thread.

No part of the server is mocked: the client talks HTTP over loopback to the app
that ``artprof_server.api.app.create_app`` builds. The server's query time limit is
short so that the time-limit tests are quick.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import httpx
import pytest
from client_support import QUERY_TIME_LIMIT, TEST_RULES, TEST_SOURCE

import artprof


class LiveServer:
    """uvicorn serving one app on a socket bound before start (no port race)."""

    def __init__(self, **settings: Any) -> None:
        try:
            from artprof_server.api.app import create_app
            from artprof_server.config import Settings
        except ImportError as exc:  # the server is written in parallel
            pytest.skip(f"artprof_server.api.app is not importable yet: {exc}")
        import uvicorn

        options: dict[str, Any] = {
            "query_time_limit": QUERY_TIME_LIMIT,
            "api_token": None,
            **settings,
        }
        app = create_app(Settings(**options))
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.socket.bind(("127.0.0.1", 0))
        self.port: int = self.socket.getsockname()[1]
        config = uvicorn.Config(app, log_level="warning", lifespan="on")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.socket]}, daemon=True
        )

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, wait: float = 30.0) -> LiveServer:
        self.thread.start()
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            if not self.thread.is_alive():
                raise RuntimeError("the server thread died while starting")
            try:
                if httpx.get(self.url + "/health", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(0.05)
        raise RuntimeError(f"no /health from {self.url} within {wait} s")

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=15)
        self.socket.close()


@contextmanager
def running(**settings: Any) -> Iterator[LiveServer]:
    """Start a server with these settings for the ``with`` block."""
    server = LiveServer(**settings).start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="session")
def server_url() -> Iterator[str]:
    """URL of the session's server, with the test rules loaded."""
    with running() as server:
        with artprof.Prolog(server.url) as prolog:
            prolog.load_rules(TEST_RULES, source=TEST_SOURCE)
            prolog.load_rules("loop :- loop.", source="client_tests_loop")
        yield server.url


@pytest.fixture(scope="session")
def start_server() -> Iterator[Callable[..., LiveServer]]:
    """Start extra servers (e.g. with a token); all are stopped at the end."""
    started: list[LiveServer] = []

    def start(**settings: Any) -> LiveServer:
        server = LiveServer(**settings).start()
        started.append(server)
        return server

    yield start
    for server in started:
        server.stop()


@pytest.fixture
def prolog(server_url: str) -> Iterator[artprof.Prolog]:
    """A client of the session's server."""
    with artprof.Prolog(server_url, timeout=20.0) as client:
        yield client
