"""Fixtures shared by every suite: settings and a real uvicorn on 127.0.0.1."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from live_server import LiveServer, running_server
from postgres_support import PostgresCluster, postgres_bindir
from store_support import assert_sqlite_files_sound
from system_requirements import require_path

from artprof_ontology import DIRECTORY
from artprof_server.config import Settings
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.knowledge_base import RDF_FORMATS_BY_SUFFIX, Triple

# SQLite files already found sound after their test (the session's last check skips them)
_SQLITE_CHECKED: set[Path] = set()


@pytest.fixture(autouse=True, scope="session")
def sqlite_integrity_at_the_end(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """After the session, ``PRAGMA integrity_check`` on every SQLite file in the
    session's temporary folders not checked after its test (module- and session-scoped
    fixtures' stores, ``tmp_path_factory`` folders)."""
    yield
    assert_sqlite_files_sound(tmp_path_factory.getbasetemp(), skip=_SQLITE_CHECKED)


@pytest.fixture(autouse=True)
def sqlite_integrity(request: pytest.FixtureRequest) -> Iterator[None]:
    """After every test with a ``tmp_path``, ``PRAGMA integrity_check`` on every SQLite
    file in it (issue 14: clean after every test), except files the test damaged on
    purpose (``store_support.damaged``)."""
    # taken before the test, so it is torn down after this check
    folder: Path | None = (
        request.getfixturevalue("tmp_path") if "tmp_path" in request.fixturenames else None
    )
    yield
    if folder is not None:
        _SQLITE_CHECKED.update(assert_sqlite_files_sound(folder))


@pytest.fixture(scope="session")
def ontology_triples() -> list[Triple]:
    """The shipped ontology's triples, parsed once per test session."""
    loader = KnowledgeBase()
    for path in sorted(DIRECTORY.iterdir()):
        if path.suffix.lower() in RDF_FORMATS_BY_SUFFIX:
            loader.load_file(path)
    return loader.graph_triples("tbox")


@pytest.fixture
def kb(ontology_triples: list[Triple]) -> KnowledgeBase:
    """A fresh knowledge base holding the shipped TBox (no rules, no engine)."""
    fresh = KnowledgeBase()
    fresh.add(ontology_triples, graph="tbox")
    return fresh


@pytest.fixture
def settings() -> Settings:
    """Default settings (the shipped ontology) with a short query time limit."""
    return Settings(query_time_limit=1.0)


@pytest.fixture
def live_server_factory() -> Iterator[Callable[..., LiveServer]]:
    started: list[LiveServer] = []

    def start(settings: Settings | None = None, port: int | None = None) -> LiveServer:
        server = LiveServer(settings or Settings(query_time_limit=1.0), port).start()
        started.append(server)
        return server

    yield start
    for server in started:
        server.stop()


@pytest.fixture(scope="module")
def live_server() -> Iterator[LiveServer]:
    with running_server(Settings(query_time_limit=1.0)) as server:
        yield server


@pytest.fixture(scope="session")
def postgres_cluster() -> Iterator[PostgresCluster]:
    """A throwaway PostgreSQL cluster (Debian's ``postgresql``) for the whole session."""
    bindir = postgres_bindir()
    if bindir is None:
        require_path("/usr/lib/postgresql/<version>/bin/initdb", "postgresql")
    assert bindir is not None
    cluster = PostgresCluster(bindir)
    yield cluster
    cluster.stop()


@pytest.fixture
def postgres_url(postgres_cluster: PostgresCluster) -> str:
    """The URL of a new, empty database on the session's cluster."""
    return postgres_cluster.create_database()
