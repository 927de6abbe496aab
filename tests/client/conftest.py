"""A real ARTProF server for the client tests: uvicorn on 127.0.0.1, in a thread.

No part of the server is mocked: the client talks HTTP over loopback to the app
that ``artprof_server.api.app.create_app`` builds. The server's query time limit is
short so that the time-limit tests are quick.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import pytest
from client_support import QUERY_TIME_LIMIT, TEST_RULES, TEST_SOURCE
from live_server import LiveServer, running_server

import artprof
from artprof_server.config import Settings


def _settings(**settings: Any) -> Settings:
    return Settings(**{"query_time_limit": QUERY_TIME_LIMIT, "api_token": None, **settings})


@contextmanager
def running(**settings: Any) -> Iterator[LiveServer]:
    """Start a server with these settings for the ``with`` block."""
    with running_server(_settings(**settings)) as server:
        yield server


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
        server = LiveServer(_settings(**settings)).start()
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
