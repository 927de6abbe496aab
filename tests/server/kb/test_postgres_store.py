"""PostgresStore: replicas of one knowledge log in a real PostgreSQL (a throwaway cluster
started by the ``postgres_cluster`` fixture), in one process: replication, serialised
conflicting writes, broken connections, compaction and late starters."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator

import psycopg
import pytest
from live_server import free_port
from rdflib import RDF, Literal
from store_support import P, fill, state, u, version_2_entries

from artprof_server.errors import StoreError
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.log import FORMAT_VERSION
from artprof_server.kb.postgres_log import PostgresStore, redact

Open = Callable[..., KnowledgeBase]


@pytest.fixture
def replica(postgres_url: str) -> Iterator[Open]:
    opened: list[KnowledgeBase] = []

    def open_replica(name: str, **kwargs: object) -> KnowledgeBase:
        kwargs.setdefault("poll_interval", 0.2)
        kb = KnowledgeBase(PostgresStore(postgres_url, replica=name, **kwargs))  # type: ignore[arg-type]
        opened.append(kb)
        return kb

    yield open_replica
    for kb in opened:
        kb.store.close()


def eventually(check: Callable[[], bool], timeout: float = 5.0) -> float:
    """Seconds until ``check()`` held; fails after ``timeout``."""
    start = time.monotonic()
    while not check():
        if time.monotonic() - start > timeout:
            pytest.fail(f"not within {timeout} s")
        time.sleep(0.005)
    return time.monotonic() - start


def test_a_write_on_one_replica_reaches_the_others(replica: Open) -> None:
    a, b, c = replica("a"), replica("b"), replica("c")
    fill(a)
    eventually(lambda: b.store.position == c.store.position == a.store.position)
    assert state(b) == state(c) == state(a)
    assert b.individuals_of(u("Fruit")) == [u("a1"), u("a2")]  # through the KB: type index
    b.add([(u("from-b"), P, u("o"))])
    eventually(lambda: a.contains(u("from-b"), P, u("o")) and c.contains(u("from-b"), P, u("o")))
    assert a.store.batches_replicated >= 1 and b.store.batches_written == 1


def test_a_graph_created_empty_or_dropped_reaches_the_other_replicas(replica: Open) -> None:
    a, b = replica("a"), replica("b")
    a.create_graph("http://example.org/g/empty")
    a.create_graph("http://example.org/g/gone")
    a.add([(u("s"), P, u("o"))], graph="http://example.org/g/gone")
    a.drop_graph("http://example.org/g/gone")
    eventually(lambda: b.store.position == a.store.position)
    assert sorted(b.graph_names()) == sorted(a.graph_names())
    assert "http://example.org/g/empty" in b.graph_names()


def test_concurrent_writers_on_every_replica_end_in_one_order(replica: Open) -> None:
    kbs = [replica(name) for name in ("a", "b", "c")]
    errors: list[BaseException] = []

    def write(kb: KnowledgeBase, who: int) -> None:
        try:
            for i in range(30):
                # Every writer adds and removes the same contested triple: only the log's
                # order decides what is left, and every replica must agree on it.
                kb.add([(u("contested"), P, Literal(f"{who}-{i}")), (u(f"w{who}"), P, Literal(i))])
                kb.remove([(u("contested"), P, Literal(f"{(who + 1) % 3}-{i}"))])
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(kb, n)) for n, kb in enumerate(kbs)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    head = max(kb.store.position for kb in kbs)
    eventually(lambda: all(kb.store.position == head for kb in kbs))
    assert state(kbs[0]) == state(kbs[1]) == state(kbs[2])
    for who in range(3):
        assert {o for _, _, o in kbs[0].triples(u(f"w{who}"), P, None)} == {
            Literal(i) for i in range(30)
        }
    with psycopg.connect(kbs[0].store.engine.url) as connection:
        positions = [
            p for (p,) in connection.execute("SELECT position FROM artprof_log ORDER BY 1")
        ]
    assert positions == list(range(1, head + 1))  # gapless


def test_a_late_replica_starts_from_the_snapshot_and_the_log(replica: Open) -> None:
    a = replica("a", compact_batches=5)
    for i in range(12):
        a.add([(u(f"s{i}"), P, Literal(i))])
    assert a.store._snapshot_position == 10
    late = replica("late")
    assert late.store.position == 12 and state(late) == state(a)


def test_rows_a_live_replica_still_needs_are_kept(replica: Open) -> None:
    a = replica("a", compact_batches=1000)
    b = replica("b")
    a.add([(u("x"), P, u("o"))])
    eventually(lambda: b.store.position == 1)
    b.store.engine.report_position("b", 1)
    b.store._stop.set()  # b stops following (stalled) but still counts as live
    b.store._follower.join()  # type: ignore[union-attr]
    for i in range(5):
        a.add([(u(f"s{i}"), P, Literal(i))])
    a.store.compact()
    assert a.store.engine.first_entry() == 2  # b is at 1: rows from 2 on are kept
    b.store.catch_up()
    assert state(b) == state(a)


def test_broken_connections_are_reopened_and_no_write_is_lost(
    replica: Open, postgres_cluster, postgres_url: str
) -> None:
    a, b = replica("a"), replica("b")
    a.add([(u("before"), P, u("o"))])
    eventually(lambda: b.store.position == a.store.position)
    assert postgres_cluster.terminate_connections(postgres_url) >= 2
    a.add([(u("after"), P, u("o"))])  # the writer reconnects
    eventually(lambda: b.contains(u("after"), P, u("o")))  # the follower reconnects
    b.add([(u("from-b"), P, u("o"))])
    eventually(lambda: a.contains(u("from-b"), P, u("o")))
    assert state(a) == state(b)


def test_a_write_while_postgres_is_unreachable_is_refused_and_rolled_back(
    replica: Open, postgres_url: str
) -> None:
    a = replica("a")
    a.add([(u("kept"), RDF.type, u("Apple"))])
    before = state(a)
    a.store.engine.url = f"postgresql://postgres@127.0.0.1:{free_port()}/gone"  # nothing there
    a.store.engine._drop("_writer")
    with pytest.raises(StoreError, match="cannot start a write"):
        a.add([(u("lost"), RDF.type, u("Apple"))])
    assert state(a) == before and a.individuals_of(u("Apple")) == [u("kept")]
    a.store.engine.url = postgres_url
    a.add([(u("later"), P, u("o"))])
    assert a.store.position == 2


def test_an_interrupted_commit_is_settled_by_reading_the_row_back(replica: Open) -> None:
    a, b = replica("a"), replica("b")
    engine = a.store.engine
    real_commit = type(engine).commit

    def commit_then_lose_the_answer(self) -> None:  # the COMMIT lands, its reply is lost
        real_commit(self)
        from artprof_server.kb.log import UnknownCommit

        raise UnknownCommit("server closed the connection unexpectedly")

    engine.commit = commit_then_lose_the_answer.__get__(engine)  # type: ignore[method-assign]
    a.add([(u("landed"), P, u("o"))])  # acknowledged: the row is there
    engine.commit = real_commit.__get__(engine)  # type: ignore[method-assign]
    assert a.store.position == 1
    eventually(lambda: b.contains(u("landed"), P, u("o")))


def test_the_url_password_never_reaches_messages() -> None:
    assert redact("postgresql://robot:s3cret@db:5432/kb") == "postgresql://robot:***@db:5432/kb"
    assert redact("postgresql://db/kb") == "postgresql://db/kb"


def test_a_row_without_notification_is_picked_up_by_polling(replica: Open) -> None:
    """A lost notification (here: a row committed with no NOTIFY at all) delays a
    replica by at most the poll interval."""
    from artprof_server.kb.records import encode_batch

    a = replica("a", poll_interval=0.3)
    a.add([(u("first"), P, u("o"))])
    record = encode_batch([("abox", (u("silent"), P, u("o")))], [], batch_id="silent-writer")
    with psycopg.connect(a.store.engine.url) as connection, connection.transaction():
        head = connection.execute("SELECT position FROM artprof_head FOR UPDATE").fetchone()[0]
        connection.execute(
            "INSERT INTO artprof_log (position, record) VALUES (%s, %s)", (head + 1, record)
        )
        connection.execute("UPDATE artprof_head SET position = %s", (head + 1,))
    waited = eventually(lambda: a.contains(u("silent"), P, u("o")), timeout=3.0)
    assert waited < 0.3 + 0.5  # one poll interval, plus slack for a loaded machine
    assert a.store.position == head + 1


def test_the_expiry_schedule_is_shared_and_survives_a_replica_restart(replica: Open) -> None:
    """A fact given a lifespan on A: B's log holds its expiry, and a replica started
    later schedules it; when A expires it, the schedule entry goes on every replica."""
    from artprof_server.kb.lifespans import Lifespans

    a, b = replica("a"), replica("b")
    spans_a = Lifespans(a, start=False)
    a.add([(u("brief"), P, u("o"))], lifespan=0.5)
    a.add([(u("long"), P, u("o"))], lifespan=600.0)
    eventually(lambda: len(b.store.expiries) == 2)
    late = replica("late")
    spans_late = Lifespans(late, start=False)
    assert len(spans_late) == 2
    time.sleep(0.6)
    assert spans_a.expire_due() == 1
    eventually(lambda: not b.contains(u("brief"), P, u("o")) and len(b.store.expiries) == 1)
    assert late.contains(u("long"), P, u("o"))
    spans_a.close()
    spans_late.close()


# The tables of format version 1 (snapshots as text triples), as they shipped.
VERSION_1_SCHEMA = (
    "CREATE TABLE artprof_meta (key text PRIMARY KEY, value text NOT NULL)",
    "CREATE TABLE artprof_head (id int PRIMARY KEY CHECK (id = 1), position bigint NOT NULL)",
    "CREATE TABLE artprof_log (position bigint PRIMARY KEY, record text NOT NULL, "
    "written timestamptz NOT NULL DEFAULT now())",
    "CREATE TABLE artprof_snapshots (position bigint PRIMARY KEY, triples bigint NOT NULL)",
    "CREATE TABLE artprof_snapshot_triples (position bigint NOT NULL, graph text NOT NULL, "
    "s text NOT NULL, p text NOT NULL, o text NOT NULL)",
    "CREATE TABLE artprof_replicas (name text PRIMARY KEY, position bigint NOT NULL, "
    "seen timestamptz NOT NULL)",
)


def test_a_version_1_database_is_rewritten_by_ids_by_the_first_replica(
    postgres_url: str, replica: Open
) -> None:
    from artprof_server.kb.records import encode_batch, term_to_nt

    source = KnowledgeBase()
    fill(source)
    expected = state(source)
    late = (u("late"), P, Literal("row 3"))
    with psycopg.connect(postgres_url, autocommit=True) as connection:
        for statement in VERSION_1_SCHEMA:
            connection.execute(statement)
        connection.execute(
            "INSERT INTO artprof_meta VALUES ('format', 'artprof-log'), ('version', '1')"
        )
        connection.execute("INSERT INTO artprof_head VALUES (1, 3)")
        rows = [
            (2, graph, term_to_nt(s), term_to_nt(p), term_to_nt(o))
            for graph, triples in expected.items()
            for s, p, o in triples
        ]
        with connection.cursor() as cursor:
            cursor.executemany(
                "INSERT INTO artprof_snapshot_triples VALUES (%s, %s, %s, %s, %s)", rows
            )
        connection.execute("INSERT INTO artprof_snapshots VALUES (2, %s)", (len(rows),))
        connection.execute(
            "INSERT INTO artprof_log VALUES (3, %s)", (encode_batch([("abox", late)], []),)
        )
    expected["abox"].add(late)
    a = replica("a")
    assert state(a) == expected and a.store.position == 3
    with psycopg.connect(postgres_url) as connection:
        assert connection.execute(
            "SELECT value FROM artprof_meta WHERE key = 'version'"
        ).fetchall() == [(FORMAT_VERSION,)]
        assert connection.execute("SELECT to_regclass('artprof_snapshot_triples')").fetchall() == [
            (None,)
        ]
        assert connection.execute("SELECT position FROM artprof_snapshots").fetchall() == [(3,)]
    b = replica("b")  # a replica started after the rewrite reads the snapshot by ids
    assert state(b) == expected and b.store._snapshot_position == 3


def test_a_version_2_database_is_rewritten_in_groups_by_the_first_replica(
    postgres_url: str, replica: Open
) -> None:
    first = replica("first")
    fill(first)
    first.store.compact()
    expected = state(first)
    first.store.close()
    with psycopg.connect(postgres_url, autocommit=True) as connection:
        chunks = connection.execute(
            "SELECT position, seq, terms FROM artprof_snapshot_chunks WHERE graph != '#expiries'"
        ).fetchall()
        for position, seq, terms in chunks:  # the term tables as format 2 wrote them
            connection.execute(
                "UPDATE artprof_snapshot_chunks SET terms = %s WHERE position = %s AND seq = %s",
                (json.dumps(version_2_entries(json.loads(terms))), position, seq),
            )
        connection.execute("UPDATE artprof_meta SET value = '2' WHERE key = 'version'")
    a = replica("a")
    assert state(a) == expected
    with psycopg.connect(postgres_url) as connection:
        assert connection.execute(
            "SELECT value FROM artprof_meta WHERE key = 'version'"
        ).fetchall() == [(FORMAT_VERSION,)]
        tables = connection.execute(
            "SELECT terms FROM artprof_snapshot_chunks WHERE graph != '#expiries'"
        ).fetchall()
    kinds = {group[0] for (terms,) in tables for group in json.loads(terms)}
    assert kinds == {"u", "b", "l", "lang"}  # written in groups now
    b = replica("b")  # a replica started after the rewrite reads the groups
    assert state(b) == expected
