"""Group commit on the durable stores (SQLite file, real PostgreSQL): writers waiting at
once share one transaction; each is acknowledged only after it; one refused batch does
not take the others down; a failed commit undoes every batch of the group."""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from rdflib import RDF, Literal
from store_support import P, state, u

from artprof_server.access import Role, acting_as
from artprof_server.errors import Forbidden, NotFound, StoreError
from artprof_server.kb import ChangeSummary, KnowledgeBase
from artprof_server.kb.postgres_log import PostgresStore
from artprof_server.kb.sqlite_log import SQLiteStore

Open = Callable[[], KnowledgeBase]


@pytest.fixture(params=["sqlite", "postgres"])
def open_store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Open]:
    """Opens the same durable store again and again (closing the ones opened before)."""
    opened: list[KnowledgeBase] = []
    if request.param == "sqlite":
        path = tmp_path / "kb.sqlite3"

        def build() -> KnowledgeBase:
            return KnowledgeBase(SQLiteStore(path))
    else:
        url = request.getfixturevalue("postgres_url")

        def build() -> KnowledgeBase:
            return KnowledgeBase(PostgresStore(url, replica=f"r{len(opened)}"))

    def open_again() -> KnowledgeBase:
        for kb in opened:
            kb.store.close()
        opened.append(build())
        return opened[-1]

    yield open_again
    for kb in opened:
        kb.store.close()


Outcome = ChangeSummary | BaseException


def queued_together(
    kb: KnowledgeBase, writes: list[Callable[[], ChangeSummary]], refused_first: int = 0
) -> list[Outcome]:
    """Run every write in its own thread while this thread holds the write lock, so all
    of them queue (but ``refused_first`` refused before queueing); release it once all
    are queued: they commit as one group. Started one after another, so they queue in
    this order."""
    outcomes: list[Outcome | None] = [None] * len(writes)

    def run(number: int) -> None:
        try:
            outcomes[number] = writes[number]()
        except BaseException as exc:
            outcomes[number] = exc

    threads = [threading.Thread(target=run, args=(n,)) for n in range(len(writes))]
    queue = kb._group_commit._queue
    with kb.lock:
        for thread in threads:
            thread.start()
            time.sleep(0.02)  # FIFO: the queue order is the start order
        deadline = time.monotonic() + 30
        expected = len(writes) - refused_first
        while len(queue) < expected and time.monotonic() < deadline:
            time.sleep(0.005)
        assert len(queue) == expected, "the writers did not all queue"
    for thread in threads:
        thread.join(timeout=30)
    assert all(outcome is not None for outcome in outcomes)
    return outcomes  # type: ignore[return-value]


def adding(kb: KnowledgeBase, n: int) -> Callable[[], ChangeSummary]:
    return lambda: kb.add([(u(f"w{n}"), P, Literal(n)), (u(f"w{n}"), RDF.type, u("Apple"))])


def log_rows(kb: KnowledgeBase) -> list[int]:
    return [position for position, _ in kb.store.engine.entries_after(0)]  # type: ignore[attr-defined]


def test_waiting_writers_share_one_commit_and_each_is_its_own_row(open_store: Open) -> None:
    kb = open_store()
    kb.add([(u("first"), P, u("o"))])
    seen: list[tuple[int, ...]] = []
    kb.add_listener(lambda change: seen.append(tuple(sorted(str(t[0]) for t in change.additions))))
    groups = kb._group_commit.groups
    outcomes = queued_together(kb, [adding(kb, n) for n in range(12)])
    assert all(isinstance(o, ChangeSummary) and o.added == 2 for o in outcomes), outcomes
    assert kb._group_commit.groups == groups + 1  # one transaction for the twelve
    assert kb.store.position == 13 and log_rows(kb) == list(range(1, 14))  # type: ignore[attr-defined]
    assert len(seen) == 12  # listeners saw each batch, after the commit
    assert len(kb.individuals_of(u("Apple"))) == 12
    before = state(kb)
    again = open_store()  # every acknowledged batch is durable
    assert state(again) == before and again.store.position == 13  # type: ignore[attr-defined]


def test_one_commit_statement_for_the_whole_group_on_sqlite(tmp_path: Path) -> None:
    kb = KnowledgeBase(SQLiteStore(tmp_path / "kb.sqlite3"))
    statements: list[str] = []
    kb.store.engine.connection.set_trace_callback(statements.append)  # type: ignore[attr-defined]
    outcomes = queued_together(kb, [adding(kb, n) for n in range(8)])
    kb.store.engine.connection.set_trace_callback(None)  # type: ignore[attr-defined]
    assert all(isinstance(o, ChangeSummary) for o in outcomes)
    assert statements.count("COMMIT") == 1 and statements.count("BEGIN IMMEDIATE") == 1
    connection = sqlite3.connect(tmp_path / "kb.sqlite3")  # another connection sees them
    try:
        assert connection.execute("SELECT count(*), max(position) FROM log").fetchone() == (8, 8)
    finally:
        connection.close()
    kb.store.close()


def test_a_refused_batch_does_not_take_the_group_down(open_store: Open) -> None:
    kb = open_store()

    def into_a_missing_graph() -> ChangeSummary:
        return kb.add([(u("lost"), P, u("o"))], graph="http://example.org/no-such-graph")

    def without_the_role() -> ChangeSummary:
        with acting_as(Role.READ):
            return kb.add([(u("forbidden"), P, u("o"))])

    writes = [adding(kb, 0), into_a_missing_graph, adding(kb, 1), without_the_role, adding(kb, 2)]
    outcomes = queued_together(kb, writes, refused_first=1)  # the role: before queueing
    assert isinstance(outcomes[1], NotFound) and isinstance(outcomes[3], Forbidden)
    assert [isinstance(outcomes[n], ChangeSummary) for n in (0, 2, 4)] == [True] * 3
    assert not kb.contains(u("lost"), P, u("o")) and not kb.contains(u("forbidden"), P, u("o"))
    assert len(log_rows(kb)) == 3
    before = state(kb)
    assert state(open_store()) == before


def test_a_batch_sees_what_the_batches_before_it_in_the_group_did(open_store: Open) -> None:
    kb = open_store()
    graph = "http://example.org/made-in-the-group"
    writes: list[Callable[[], ChangeSummary]] = [
        lambda: kb.create_graph(graph),
        lambda: kb.add([(u("inside"), P, u("o"))], graph=graph),
        lambda: kb.remove([(u("inside"), P, u("o"))]),
    ]
    groups = kb._group_commit.groups
    outcomes = queued_together(kb, writes)
    assert kb._group_commit.groups == groups + 1
    assert [o.added for o in outcomes] == [0, 1, 0] and outcomes[2].removed == 1  # type: ignore[union-attr]
    assert kb.has_graph(graph) and kb.graph_size(graph) == 0
    # the graph's creation is a row of its own: a graph created empty must survive a
    # restart (it wrote no row before, and was lost)
    assert log_rows(kb) == [1, 2, 3]


def test_a_failed_group_commit_undoes_every_batch_of_it(open_store: Open) -> None:
    kb = open_store()
    kb.add([(u("kept"), P, u("o"))])
    before, position = state(kb), kb.store.position  # type: ignore[attr-defined]
    engine = kb.store.engine  # type: ignore[attr-defined]
    real = type(engine).append_rows

    def full_disk(self: object, rows: list[tuple[int, str]]) -> None:
        raise OSError("database or disk is full")

    engine.append_rows = full_disk.__get__(engine)
    try:
        outcomes = queued_together(kb, [adding(kb, n) for n in range(6)])
    finally:
        engine.append_rows = real.__get__(engine)
    assert all(isinstance(o, StoreError) for o in outcomes), outcomes
    assert all("nothing was applied" in str(o) and "disk is full" in str(o) for o in outcomes)
    assert len({id(o) for o in outcomes}) == 6  # each writer its own error
    assert state(kb) == before and kb.individuals_of(u("Apple")) == []
    assert kb.store.position == position and log_rows(kb) == [1]  # type: ignore[attr-defined]
    kb.add([(u("later"), P, u("o"))])  # the store works again
    assert kb.store.position == position + 1  # type: ignore[attr-defined]


def test_many_concurrent_writers_lose_nothing(open_store: Open) -> None:
    kb = open_store()
    acknowledged: list[int] = []
    lock = threading.Lock()

    def writer(first: int) -> None:
        for n in range(first, first + 40):
            adding(kb, n)()
            with lock:
                acknowledged.append(n)

    threads = [threading.Thread(target=writer, args=(k * 1000,)) for k in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert len(acknowledged) == 320
    grouped = kb._group_commit
    assert grouped.grouped_batches >= 320
    again = open_store()
    found = {int(o) for _, _, o in again.triples(None, P, None) if isinstance(o, Literal)}
    assert found == set(acknowledged)
    assert again.store.position == 320  # type: ignore[attr-defined]


def test_a_writer_holding_the_lock_commits_alone_leaving_the_queue(open_store: Open) -> None:
    # A block holding the write lock (the expiry round: it sets the schedule entries
    # its batch removes) must neither wait for a leader nor take others' batches along.
    kb = open_store()
    grouped = kb._group_commit
    results: list[Outcome] = []
    with kb.lock:
        threads = [
            threading.Thread(target=lambda n=n: results.append(adding(kb, n)())) for n in range(3)
        ]
        for thread in threads:
            thread.start()
        while len(grouped._queue) < 3:
            time.sleep(0.005)
        groups = grouped.groups
        kb.add([(u("holder"), P, u("o"))])  # does not deadlock
        assert grouped.groups == groups + 1 and len(grouped._queue) == 3
        assert log_rows(kb) == [1]
    for thread in threads:
        thread.join(timeout=30)
    assert len(results) == 3 and grouped.groups == groups + 2
    assert log_rows(kb) == [1, 2, 3, 4]
