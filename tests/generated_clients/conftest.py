"""A fresh real server per example program: each starts from the shipped ontology only,
so what a program prints does not depend on which ran before."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from live_server import LiveServer, running_server

from artprof_server.config import Settings


@pytest.fixture
def server() -> Iterator[LiveServer]:
    with running_server(Settings(query_time_limit=2.0)) as live:
        yield live
