"""SQLiteStore: the batch log in one SQLite file, on real files; migration from ``disk``.

Every test ends with ``PRAGMA integrity_check`` on the SQLite files it left behind
(``tests/conftest.py``; except the ones a test damaged on purpose: ``damaged``)."""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from rdflib import RDF, Literal
from store_support import (
    EXPIRY_KEY,
    P,
    X,
    assert_sqlite_files_sound,
    assert_sqlite_sound,
    damaged,
    fill,
    state,
    u,
    version_1_file,
    version_2_file,
)

from artprof_server.config import Settings
from artprof_server.errors import StoreError
from artprof_server.kb import KnowledgeBase, open_store
from artprof_server.kb import disk as old_journal
from artprof_server.kb.log import FORMAT_VERSION, LogStore
from artprof_server.kb.sqlite_log import SQLiteEngine, SQLiteStore, migrate_journal
from artprof_server.services import build_services


def db(tmp_path: Path) -> Path:
    return tmp_path / "kb.sqlite3"


def open_kb(path: Path, **kwargs: object) -> KnowledgeBase:
    return KnowledgeBase(SQLiteStore(path, **kwargs))  # type: ignore[arg-type]


def rows(path: Path, sql: str) -> list[tuple]:
    connection = sqlite3.connect(path)
    try:
        return connection.execute(sql).fetchall()
    finally:
        connection.close()


def execute(path: Path, *statements: str) -> None:
    connection = sqlite3.connect(path, isolation_level=None)
    try:
        for statement in statements:
            connection.execute(statement)
    finally:
        connection.close()


@pytest.mark.parametrize("close_first", [True, False], ids=["closed", "log-only"])
def test_reopen_gives_back_every_graph(tmp_path: Path, close_first: bool) -> None:
    kb = open_kb(db(tmp_path))
    shared = fill(kb)
    before = state(kb)
    assert all(before.values())
    if close_first:
        kb.store.close()
        assert rows(db(tmp_path), "SELECT count(*) FROM log") == [(0,)]  # close compacts
        assert rows(db(tmp_path), "SELECT position FROM snapshots") == [(6,)]
    else:
        kb.store.engine.close()  # a "crash": no snapshot at exit, the log holds it all
    again = open_kb(db(tmp_path))
    assert state(again) == before
    assert again.store.position == 6
    assert again.individuals_of(u("Fruit")) == [u("a1"), u("a2")]  # type index rebuilt
    assert (shared, P, u("a1")) in again.graph_triples("abox")
    assert (u("plan1"), u("step"), shared) in again.graph_triples("plans")
    assert (u("a1"), P, Literal("plain")) not in again.graph_triples("abox")
    again.store.close()


@pytest.mark.parametrize("close_first", [True, False], ids=["closed", "log-only"])
def test_graphs_created_empty_and_dropped_survive_a_restart(
    tmp_path: Path, close_first: bool
) -> None:
    """Regression: a client graph existed in the log only through its triples, so one
    created empty was gone after a restart (CREATE GRAPH answered, then 404), and a
    dropped one came back empty from the log. Rows now name the graphs a batch creates
    and drops, and a snapshot holds the empty ones."""
    empty, dropped, kept = (f"http://example.org/g/{n}" for n in ("empty", "dropped", "kept"))
    kb = open_kb(db(tmp_path))
    for graph in (empty, dropped, kept):
        kb.create_graph(graph)
    kb.add([(u("s"), P, u("o"))], graph=dropped)
    kb.add([(u("s"), P, u("o"))], graph=kept)
    kb.drop_graph(dropped)
    before = sorted(kb.graph_names())
    assert empty in before and dropped not in before
    if close_first:
        kb.store.close()
    else:
        kb.store.engine.close()  # a "crash": the log holds it all
    again = open_kb(db(tmp_path))
    assert sorted(again.graph_names()) == before
    assert again.graph_size(empty) == 0 and again.graph_size(kept) == 1
    again.store.close()


def test_log_rows_hold_each_effective_batch(tmp_path: Path) -> None:
    kb = open_kb(db(tmp_path))
    kb.add([(u("s"), P, Literal("v", lang="en"))])
    kb.remove([(u("s"), P, Literal("v", lang="en"))])
    kb.add([(u("s"), P, u("o"))])
    kb.add([(u("s"), P, u("o"))])  # already there: no row
    kb.remove([(u("nothing"), P, u("o"))])  # nothing to remove: no row
    logged = rows(db(tmp_path), "SELECT position, record FROM log ORDER BY position")
    assert [position for position, _ in logged] == [1, 2, 3]
    first, second, third = (json.loads(record) for _, record in logged)
    assert {k: first[k] for k in ("add", "del")} == {
        "add": [["abox", f"<{X}s>", f"<{X}p>", '"v"@en']],
        "del": [],
    }
    assert second["del"] == [["abox", f"<{X}s>", f"<{X}p>", '"v"@en']]
    assert third["add"] == [["abox", f"<{X}s>", f"<{X}p>", f"<{X}o>"]]
    assert len({first["id"], second["id"], third["id"]}) == 3
    assert rows(db(tmp_path), "SELECT position FROM head") == [(3,)]
    assert rows(db(tmp_path), "PRAGMA journal_mode") == [("wal",)]
    kb.store.close()


def test_killed_writer_loses_no_committed_batch(tmp_path: Path) -> None:
    script = textwrap.dedent(
        f"""
        import os, signal, sys
        from rdflib import Literal, URIRef
        from artprof_server.kb import KnowledgeBase
        from artprof_server.kb.sqlite_log import SQLiteStore
        kb = KnowledgeBase(SQLiteStore(sys.argv[1]))
        for i in range(50):
            kb.add([(URIRef("{X}s%d" % i), URIRef("{X}p"), Literal(i))])
            print(i, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(db(tmp_path))],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == -signal.SIGKILL, done.stderr
    acknowledged = [int(n) for n in done.stdout.split()]
    assert acknowledged == list(range(50))
    kb = open_kb(db(tmp_path))  # the dead process's lock went with it
    assert all(kb.contains(u(f"s{i}"), P, Literal(i)) for i in acknowledged)
    assert len(kb) == 50
    kb.store.close()


def filled_file(tmp_path: Path, *, snapshot: bool) -> Path:
    kb = open_kb(db(tmp_path))
    kb.add([(u(f"s{i}"), P, Literal(i)) for i in range(200)])
    kb.add([(u("t"), RDF.type, u("Apple"))])
    if snapshot:
        kb.store.close()
    else:
        kb.store.engine.close()
    return db(tmp_path)


def test_a_file_that_is_no_database_is_refused(tmp_path: Path) -> None:
    path = damaged(db(tmp_path))
    path.write_bytes(b"this is not SQLite at all\n" * 100)
    with pytest.raises(
        StoreError, match=r"kb\.sqlite3: not a readable SQLite store: file is not a database"
    ):
        SQLiteStore(path)


def test_a_cut_file_is_refused(tmp_path: Path) -> None:
    path = damaged(filled_file(tmp_path, snapshot=True))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(StoreError, match=r"kb\.sqlite3: .*(damaged|malformed|not a readable)"):
        SQLiteStore(path)


def test_an_overwritten_page_is_refused(tmp_path: Path) -> None:
    path = damaged(filled_file(tmp_path, snapshot=True))
    data = bytearray(path.read_bytes())
    page = 4096
    assert len(data) > 3 * page
    data[2 * page + 8 : 3 * page] = b"\xff" * (page - 8)  # garbage over a whole page
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match=r"kb\.sqlite3: .*(damaged|malformed)"):
        SQLiteStore(path)


def test_the_check_after_every_test_finds_a_damaged_file_whatever_its_name(
    tmp_path: Path,
) -> None:
    # the check tests/conftest.py runs after every test: a file found by its header
    # (not its suffix), one overwritten page enough to fail it
    path = filled_file(tmp_path, snapshot=True)
    (tmp_path / "sub").mkdir()
    moved = path.rename(tmp_path / "sub" / "knowledge.data")
    assert assert_sqlite_files_sound(tmp_path) == [moved.resolve()]
    data = bytearray(moved.read_bytes())
    data[2 * 4096 + 8 : 3 * 4096] = b"\xff" * (4096 - 8)
    moved.write_bytes(bytes(data))
    with pytest.raises(AssertionError, match=r"knowledge\.data"):
        assert_sqlite_files_sound(tmp_path)
    damaged(moved)  # now on purpose: the check after this test leaves it alone
    assert assert_sqlite_files_sound(tmp_path) == []


def test_another_sqlite_database_is_refused(tmp_path: Path) -> None:
    path = db(tmp_path)
    execute(path, "CREATE TABLE notes (text TEXT)")
    with pytest.raises(StoreError, match=r"not an ARTProF store \(tables missing: meta, head, log"):
        SQLiteStore(path)


CUT_TRIPLES = "UPDATE snapshot_chunks SET triples = substr(triples, 1, 12 * 101) WHERE seq = 1"


def test_the_snapshot_is_a_term_table_and_packed_ids(tmp_path: Path) -> None:
    path = filled_file(tmp_path, snapshot=True)
    (seq0, graph0, terms0, triples0), (seq1, graph1, terms1, triples1) = rows(
        path, "SELECT seq, graph, terms, triples FROM snapshot_chunks ORDER BY seq"
    )
    assert (seq0, graph0, triples0) == (0, "abox", b"")
    groups = json.loads(terms0)  # the terms by kind: IRIs, then integer literals
    assert [(kind, tag, len(numbers)) for kind, tag, numbers, _ in groups] == [
        ("u", None, 200 + 4),  # s0..s199, p, rdf:type, t, Apple: once each
        ("l", "http://www.w3.org/2001/XMLSchema#integer", 200),
    ]
    number = {
        text: n for _, _, numbers, texts in groups for n, text in zip(numbers, texts, strict=True)
    }
    assert groups[1][3][:3] == ["0", "1", "2"] and f"{X}s7" in groups[0][3]
    assert (seq1, graph1, terms1) == (1, "abox", "[]")
    assert len(triples1) == 12 * 201
    first = [int.from_bytes(triples1[k : k + 4], "little") for k in range(0, 12, 4)]
    assert first == [number[f"{X}s0"], number[f"{X}p"], number["0"]]  # the order they came
    assert rows(path, "SELECT value FROM meta WHERE key = 'version'") == [(FORMAT_VERSION,)]


def test_a_snapshot_missing_triples_is_refused(tmp_path: Path) -> None:
    path = filled_file(tmp_path, snapshot=True)
    execute(path, CUT_TRIPLES)
    with pytest.raises(StoreError, match=r"snapshot 2 is damaged: it holds 101 of the 201 triples"):
        SQLiteStore(path)


@pytest.mark.parametrize(
    ("damage", "reason"),
    [
        ("DELETE FROM snapshot_chunks WHERE seq = 0", r"chunk 0 is missing"),
        (
            "UPDATE snapshot_chunks SET triples = substr(triples, 1, 100) WHERE seq = 1",
            r"a chunk of triples is cut \(100 bytes\)",
        ),
        (
            "UPDATE snapshot_chunks SET terms = json_remove(terms, '$[0]') WHERE seq = 0",
            r"a triple names term \d+, which the term table lacks",
        ),
        (
            """UPDATE snapshot_chunks SET terms = '[["x", null, [0], ["y"]]]' WHERE seq = 0""",
            r"bad term table group \['x', None, 1 numbers\]",
        ),
        (
            "UPDATE snapshot_chunks SET terms = '[[0, ' WHERE seq = 0",
            r"chunk 0's term table is not JSON",
        ),
        (
            "UPDATE snapshot_chunks SET graph = 'no graph' WHERE seq = 0",
            r"it names a graph that cannot be one: .no graph.",
        ),
    ],
    ids=["chunk-missing", "ids-cut", "term-missing", "bad-entry", "not-json", "bad-graph"],
)
def test_a_damaged_snapshot_chunk_is_refused_naming_the_damage(
    tmp_path: Path, damage: str, reason: str
) -> None:
    path = filled_file(tmp_path, snapshot=True)
    execute(path, damage)
    with pytest.raises(StoreError, match=r"snapshot 2 is damaged: " + reason):
        SQLiteStore(path)


def test_a_missing_snapshot_is_refused(tmp_path: Path) -> None:
    path = filled_file(tmp_path, snapshot=True)
    execute(path, "DELETE FROM snapshots", "DELETE FROM snapshot_chunks")
    with pytest.raises(StoreError, match=r"log row 1 is missing \(the log ends before the head\)"):
        SQLiteStore(path)


def test_a_missing_log_row_is_refused(tmp_path: Path) -> None:
    path = filled_file(tmp_path, snapshot=False)
    execute(path, "DELETE FROM log WHERE position = 1")
    with pytest.raises(StoreError, match=r"log row 1 is missing \(the next row is 2\)"):
        SQLiteStore(path)
    execute(path, "DELETE FROM log")
    with pytest.raises(StoreError, match=r"log row 1 is missing \(the log ends before the head\)"):
        SQLiteStore(path)


def test_a_corrupt_log_row_is_refused(tmp_path: Path) -> None:
    path = filled_file(tmp_path, snapshot=False)
    execute(path, 'UPDATE log SET record = \'{"g": "abox"\' WHERE position = 2')
    with pytest.raises(StoreError, match=r"log row 2 is corrupt: not JSON"):
        SQLiteStore(path)


def test_compaction_starts_by_itself_and_keeps_everything(tmp_path: Path) -> None:
    kb = open_kb(db(tmp_path), compact_batches=10)
    for i in range(25):
        kb.add([(u(f"s{i}"), P, Literal(i))])
    assert rows(db(tmp_path), "SELECT position, triples FROM snapshots") == [(20, 20)]
    assert rows(db(tmp_path), "SELECT min(position), max(position) FROM log") == [(21, 25)]
    before = state(kb)
    kb.store.engine.close()
    again = open_kb(db(tmp_path))
    assert state(again) == before
    again.store.close()


def test_a_second_open_of_the_same_file_is_refused(tmp_path: Path) -> None:
    first = SQLiteStore(db(tmp_path))
    with pytest.raises(StoreError, match=r"already open by process \d+ .*cannot share one SQLite"):
        SQLiteStore(db(tmp_path))
    first.close()
    SQLiteStore(db(tmp_path)).close()  # free again after close


def test_a_failed_commit_rolls_the_batch_back(tmp_path: Path) -> None:
    kb = open_kb(db(tmp_path))
    kb.add([(u("s"), P, u("o"))])
    kb.add([(u("t"), RDF.type, u("Apple"))])
    before, count = state(kb), len(kb)
    # Another connection makes every append fail, as a full disk would.
    execute(
        db(tmp_path),
        "CREATE TRIGGER full_disk BEFORE INSERT ON log BEGIN "
        "SELECT RAISE(ABORT, 'database or disk is full'); END",
    )
    with pytest.raises(StoreError, match=r"nothing was applied.*disk is full"):
        kb.add([(u(f"n{i}"), RDF.type, u("Apple")) for i in range(100)])
    with pytest.raises(StoreError, match="disk is full"):
        kb.remove([(u("s"), P, u("o"))])
    assert len(kb) == count and state(kb) == before
    assert kb.individuals_of(u("Apple")) == [u("t")]
    assert rows(db(tmp_path), "SELECT position FROM head") == [(2,)]
    execute(db(tmp_path), "DROP TRIGGER full_disk")
    kb.add([(u("later"), P, u("o"))])  # the store works again
    kb.store.engine.close()
    again = open_kb(db(tmp_path))
    assert state(again) == {**before, "abox": before["abox"] | {(u("later"), P, u("o"))}}
    again.store.close()


def test_a_closed_store_refuses_writes(tmp_path: Path) -> None:
    kb = open_kb(db(tmp_path))
    kb.store.close()
    kb.store.close()  # idempotent
    with pytest.raises(StoreError, match="closed"):
        kb.add([(u("s"), P, u("o"))])
    assert len(kb) == 0


def test_a_folder_path_for_the_sqlite_store_is_refused(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="is a folder; the sqlite store needs a file"):
        SQLiteStore(tmp_path)


def test_settings_name_what_each_store_needs(tmp_path: Path) -> None:
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="sqlite store needs a file: set ARTPROF_STORE_PATH"):
        Settings(store="sqlite")
    with pytest.raises(
        ValidationError, match="postgres store needs a database: set ARTPROF_STORE_URL"
    ):
        Settings(store="postgres")
    store = open_store("sqlite", Settings(store="sqlite", store_path=db(tmp_path)))
    assert isinstance(store, SQLiteStore)
    store.close()


def test_the_journal_folder_is_migrated_once(tmp_path: Path) -> None:
    folder = tmp_path / "kb"
    old = KnowledgeBase(old_journal.DiskStore(folder))
    shared = fill(old)
    old.store.compact()  # some of it in the old snapshots ...
    old.add([(u("late"), P, Literal("after the snapshot"))])  # ... and some in the journal
    before = state(old)
    old.store._release_lock()  # the old server died: no compaction at exit
    assert (folder / "journal.log").read_bytes()

    database = tmp_path / "kb.sqlite3"
    assert migrate_journal(folder, database) == sum(len(v) for v in before.values())
    migrated = KnowledgeBase(SQLiteStore(database))
    assert state(migrated) == before
    assert (shared, P, u("a1")) in migrated.graph_triples("abox")
    assert not (folder / "journal.log").exists() and not (folder / "snapshot").exists()
    assert (folder / "journal.log.migrated").exists() and (folder / "snapshot.migrated").is_dir()
    migrated.store.close()
    assert_sqlite_sound(database)


def test_the_disk_store_migrates_a_journal_folder_at_its_first_start(tmp_path: Path) -> None:
    """ARTPROF_STORE=disk names a folder; the store is <folder>/artprof.sqlite3. A folder
    holding the former JSON-lines journal is migrated into it at the first start (the
    old files kept as *.migrated), and only then."""
    folder = tmp_path / "kb"
    old = KnowledgeBase(old_journal.DiskStore(folder))
    fill(old)
    old.store.compact()
    old.add([(u("late"), P, Literal("in the journal only"))])
    before = state(old)
    old.store._release_lock()  # the old server died
    settings = Settings(store="disk", store_path=folder, store_fsync=False)
    store = open_store("disk", settings)
    assert isinstance(store, SQLiteStore)
    assert store.engine.path == folder / "artprof.sqlite3"
    kb = KnowledgeBase(store)
    assert state(kb) == before
    assert (folder / "journal.log.migrated").exists() and not (folder / "journal.log").exists()
    kb.add([(u("after"), P, Literal("written after the migration"))])
    store.close()
    (folder / "journal.log.migrated").rename(folder / "journal.log")  # would migrate again
    again = KnowledgeBase(open_store("disk", settings))
    assert (u("after"), P, Literal("written after the migration")) in again.graph_triples("abox")
    assert (folder / "journal.log").exists()  # an existing database is never overwritten
    again.store.close()
    assert_sqlite_sound(folder / "artprof.sqlite3")


def test_restarts_with_the_shipped_ontology_do_not_grow_the_log(tmp_path: Path) -> None:
    settings = Settings(store="sqlite", store_path=db(tmp_path))
    build_services(settings).close()
    head = rows(db(tmp_path), "SELECT position FROM head")
    assert head[0][0] >= 1  # the first start logged the ontology
    sizes = []
    for _ in range(2):
        services = build_services(settings)
        sizes.append(len(services.kb.graph_triples("tbox")))
        assert rows(db(tmp_path), "SELECT position FROM head") == head
        services.close()
    assert sizes[0] == sizes[1] > 1000


def test_the_collector_paused_for_a_reopen_runs_again_after_it_even_a_refused_one(
    tmp_path: Path,
) -> None:
    import gc

    path = filled_file(tmp_path, snapshot=True)
    assert gc.isenabled()
    open_kb(path).store.close()
    assert gc.isenabled()
    execute(path, CUT_TRIPLES)
    with pytest.raises(StoreError, match="snapshot 2 is damaged"):
        SQLiteStore(path)
    assert gc.isenabled()


class _Cyclic:
    def __init__(self) -> None:
        self.itself = self


def test_a_large_snapshot_is_frozen_out_of_the_collector_after_a_collection(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import gc
    import weakref

    from artprof_server.kb import log as log_module

    path = filled_file(tmp_path, snapshot=True)  # a snapshot of 201 triples
    frozen = gc.get_freeze_count()
    monkeypatch.setattr(log_module, "FREEZE_FROM_TRIPLES", 202)
    open_kb(path).store.close()
    assert gc.get_freeze_count() == frozen  # smaller than the threshold: left alone

    monkeypatch.setattr(log_module, "FREEZE_FROM_TRIPLES", 201)
    garbage = weakref.ref(_Cyclic())  # a cycle no one holds: collected, not frozen
    try:
        kb = open_kb(path)
        assert garbage() is None
        assert gc.get_freeze_count() >= frozen + 201  # at least the triples' tuples
        assert gc.isenabled()
        assert len(kb.graph_triples("abox")) == 201
        kb.store.close()
    finally:
        gc.unfreeze()


def writes_after_the_upgrade(kb: KnowledgeBase, path: Path, expected: dict) -> None:
    """An upgraded store takes a write and opens again with it and its expiry."""
    kb.add([(u("after"), P, u("upgrade"))])
    kb.store.close()
    again = open_kb(path)
    expected["abox"].add((u("after"), P, u("upgrade")))
    assert state(again) == expected
    assert again.store.expiries == {EXPIRY_KEY: 1900000000.5}
    again.store.close()


def read_only(path: Path, expected: dict, version: str) -> int:
    """Open an old-format file to read: its graphs as expected, the file and its version
    untouched; the store's position."""
    before = path.read_bytes()
    store = LogStore(SQLiteEngine(path, readonly=True))
    try:
        assert {g: set(store.index(g).match(None, None, None)) for g in expected} == expected
        position = store.position
    finally:
        store.engine.close()
    assert path.read_bytes() == before
    assert rows(path, "SELECT value FROM meta WHERE key = 'version'") == [(version,)]
    return position


def test_a_version_1_store_is_read_and_rewritten_by_ids_at_its_first_open(tmp_path: Path) -> None:
    path, expected = version_1_file(tmp_path)
    kb = open_kb(path)
    assert state(kb) == expected
    assert kb.store.position == 5
    assert kb.store.expiries == {EXPIRY_KEY: 1900000000.5}
    assert rows(path, "SELECT value FROM meta WHERE key = 'version'") == [(FORMAT_VERSION,)]
    assert rows(path, "SELECT name FROM sqlite_master WHERE name = 'snapshot_triples'") == []
    assert rows(path, "SELECT position FROM snapshots") == [(5,)]
    assert rows(path, "SELECT count(*) FROM log") == [(0,)]  # in the snapshot now
    writes_after_the_upgrade(kb, path, expected)


def test_a_version_1_store_opened_to_read_is_left_as_it_is(tmp_path: Path) -> None:
    path, expected = version_1_file(tmp_path)
    assert read_only(path, expected, "1") == 5


def test_a_damaged_version_1_snapshot_is_refused(tmp_path: Path) -> None:
    path, _ = version_1_file(tmp_path)
    execute(path, "DELETE FROM snapshot_triples WHERE rowid % 2 = 0")
    with pytest.raises(StoreError, match=r"snapshot 3 is damaged: it holds \d+ of the \d+ triples"):
        SQLiteStore(path)
    assert rows(path, "SELECT value FROM meta WHERE key = 'version'") == [("1",)]


def test_a_store_of_an_unknown_format_version_is_refused(tmp_path: Path) -> None:
    path = filled_file(tmp_path, snapshot=True)
    execute(path, "UPDATE meta SET value = '99' WHERE key = 'version'")
    with pytest.raises(StoreError, match=r"store format version '99', this server reads 1, 2, 3"):
        SQLiteStore(path)


def test_a_version_2_store_is_read_and_rewritten_in_groups_at_its_first_open(
    tmp_path: Path,
) -> None:
    path, expected = version_2_file(tmp_path)
    kb = open_kb(path)
    assert state(kb) == expected
    assert kb.store.expiries == {EXPIRY_KEY: 1900000000.5}
    assert rows(path, "SELECT value FROM meta WHERE key = 'version'") == [(FORMAT_VERSION,)]
    tables = rows(path, "SELECT terms FROM snapshot_chunks WHERE graph != '#expiries'")
    kinds = {group[0] for (terms,) in tables for group in json.loads(terms)}
    assert kinds == {"u", "b", "l", "lang"}  # written in groups now
    writes_after_the_upgrade(kb, path, expected)


def test_a_version_2_store_opened_to_read_is_left_as_it_is(tmp_path: Path) -> None:
    path, expected = version_2_file(tmp_path)
    read_only(path, expected, "2")


def test_a_damaged_version_2_term_table_is_refused(tmp_path: Path) -> None:
    path, _ = version_2_file(tmp_path)
    execute(path, """UPDATE snapshot_chunks SET terms = '[[0, "x", "y"]]' WHERE seq = 0""")
    with pytest.raises(StoreError, match=r"is damaged: bad term table entry \[0, 'x', 'y'\]"):
        SQLiteStore(path)
    assert rows(path, "SELECT value FROM meta WHERE key = 'version'") == [("2",)]
