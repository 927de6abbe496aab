"""The embedded durable store: the batch log in one SQLite database file.

``ARTPROF_STORE=sqlite`` with ``ARTPROF_STORE_PATH=<file>``. The database runs in WAL
mode with ``synchronous=FULL`` when ``ARTPROF_STORE_FSYNC`` is on (a committed batch
survives a power cut) and ``NORMAL`` otherwise (it survives a crash of the process).
One server opens a file at a time (an flock on ``<file>.lock``); ``artprof-server
backup`` and ``check`` read it while the server runs (SQLite's own locking keeps them
consistent). A file that is not an ARTProF store, fails SQLite's ``quick_check`` or
misses part of its log is refused at open with the reason named.

``ARTPROF_STORE=disk`` is the same store named by a folder (:class:`FolderStore`): the
database is ``<folder>/artprof.sqlite3``. A folder of the former JSON-lines journal store
(``journal.log`` + ``snapshot/``) is copied into it once, at the first start
(:func:`migrate_journal`; also ``artprof-server migrate FOLDER`` into any file).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sqlite3
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from artprof_server.errors import StoreError
from artprof_server.kb.log import (
    DEFAULT_COMPACT_BATCHES,
    FORMAT,
    FORMAT_VERSION,
    READABLE_VERSIONS,
    LegacySnapshotRow,
    LogEngine,
    LogStore,
    SnapshotChunk,
    SnapshotInfo,
)
from artprof_server.kb.store import exclusive_lock, register_store

if TYPE_CHECKING:
    from artprof_server.config import Settings

log = logging.getLogger("artprof.store.sqlite")

DATABASE_IN_FOLDER = "artprof.sqlite3"

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS head (id INTEGER PRIMARY KEY CHECK (id = 1),
                                 position INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS log (position INTEGER PRIMARY KEY, record TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS snapshots (position INTEGER PRIMARY KEY,
                                      triples INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS snapshot_chunks (position INTEGER NOT NULL, seq INTEGER NOT NULL,
                                            graph TEXT NOT NULL, terms TEXT NOT NULL,
                                            triples BLOB NOT NULL,
                                            PRIMARY KEY (position, seq));
"""
TABLES = ("meta", "head", "log", "snapshots")
# the table of a snapshot's parts, by format version
SNAPSHOT_TABLES = {
    "1": "snapshot_triples",
    "2": "snapshot_chunks",
    FORMAT_VERSION: "snapshot_chunks",
}


def connect(path: Path, *, fsync: bool = True, readonly: bool = False) -> sqlite3.Connection:
    """A connection to an ARTProF SQLite store (autocommit: transactions are explicit)."""
    uri = f"file:{path}?mode=ro" if readonly else f"file:{path}"
    connection = sqlite3.connect(
        uri, uri=True, isolation_level=None, check_same_thread=False, timeout=30
    )
    if not readonly:
        connection.execute("PRAGMA journal_mode=WAL")
        connection.execute(f"PRAGMA synchronous={'FULL' if fsync else 'NORMAL'}")
    return connection


def initialise(connection: sqlite3.Connection) -> None:
    """Create the tables of an empty store; on a store of an older format version, the
    tables this one adds (it stays of its version until its first snapshot)."""
    connection.execute("BEGIN IMMEDIATE")
    try:
        for statement in SCHEMA.split(";"):
            if statement.strip():
                connection.execute(statement)
        connection.execute(
            "INSERT OR IGNORE INTO meta VALUES ('format', ?), ('version', ?)",
            (FORMAT, FORMAT_VERSION),
        )
        connection.execute("INSERT OR IGNORE INTO head VALUES (1, 0)")
        connection.execute("COMMIT")
    except BaseException:
        connection.execute("ROLLBACK")
        raise


def verify(connection: sqlite3.Connection, path: Path, *, full: bool = False) -> str:
    """Refuse a file that is not a sound ARTProF store, naming the reason; the store's
    format version.

    ``full`` runs ``PRAGMA integrity_check`` (every page and index) instead of the
    faster ``quick_check`` done at every open."""
    where = str(path)
    try:
        pragma = "integrity_check" if full else "quick_check"
        problems = [row[0] for row in connection.execute(f"PRAGMA {pragma}")]
        if problems != ["ok"]:
            raise StoreError(
                f"{where}: the SQLite file is damaged ({pragma}: {'; '.join(problems[:5])})",
                path=where,
            )
        tables = {row[0] for row in connection.execute("SELECT name FROM sqlite_master")}
        missing = [table for table in TABLES if table not in tables]
        if missing:
            raise StoreError(
                f"{where}: not an ARTProF store (tables missing: {', '.join(missing)})",
                path=where,
            )
        meta = dict(connection.execute("SELECT key, value FROM meta"))
        if meta.get("format") != FORMAT:
            raise StoreError(f"{where}: not an ARTProF store (format {meta.get('format')!r})")
        version = meta.get("version")
        if version not in READABLE_VERSIONS:
            raise StoreError(
                f"{where}: store format version {version!r}, this server reads "
                f"{', '.join(sorted(READABLE_VERSIONS))}",
                path=where,
            )
        if SNAPSHOT_TABLES[version] not in tables:
            raise StoreError(
                f"{where}: not an ARTProF store (table missing: {SNAPSHOT_TABLES[version]})",
                path=where,
            )
        if connection.execute("SELECT count(*) FROM head").fetchone()[0] != 1:
            raise StoreError(f"{where}: the head row is missing", path=where)
        return str(version)
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{where}: not a readable SQLite store: {exc}", path=where) from exc


class SQLiteEngine(LogEngine):
    """The log in one SQLite file, written by one process."""

    shared = False

    def __init__(self, path: Path | str, *, fsync: bool = True, readonly: bool = False) -> None:
        """``readonly``: read a store another process may be serving (backup, check):
        no lock, no tables created, nothing written."""
        self.path = Path(path)
        self.description = str(self.path)
        self.readonly = readonly
        if self.path.is_dir():
            raise StoreError(
                f"{self.path} is a folder; the sqlite store needs a file path "
                "(ARTPROF_STORE=disk takes a folder)",
                path=str(self.path),
            )
        self._mutex = threading.RLock()
        self._lock_fd: int | None = None
        if not readonly:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._lock_fd = exclusive_lock(
                self.path.with_name(self.path.name + ".lock"),
                store=self.path,
                refusal="two servers cannot share one SQLite file (use the postgres store "
                "for a fleet)",
            )
        try:
            existed = self.path.exists() and self.path.stat().st_size > 0
            try:
                self.connection = connect(self.path, fsync=fsync, readonly=readonly)
                if not existed and not readonly:
                    initialise(self.connection)
            except sqlite3.DatabaseError as exc:
                raise StoreError(
                    f"{self.path}: not a readable SQLite store: {exc}", path=str(self.path)
                ) from exc
            self.format_version = verify(self.connection, self.path)
            if self.format_version != FORMAT_VERSION and not readonly:
                initialise(self.connection)
        except BaseException:
            if self._lock_fd is not None:
                os.close(self._lock_fd)
            raise

    def _one(self, sql: str, *args: object) -> object:
        row = self.connection.execute(sql, args).fetchone()
        return None if row is None else row[0]

    def head(self) -> int:
        with self._mutex:
            return _integer(self._one("SELECT position FROM head"))

    def begin(self) -> int:
        with self._mutex:
            self.connection.execute("BEGIN IMMEDIATE")
            return _integer(self._one("SELECT position FROM head"))

    def entries_after(self, position: int, *, limit: int | None = None) -> list[tuple[int, str]]:
        sql = "SELECT position, record FROM log WHERE position > ? ORDER BY position"
        args: tuple[int, ...] = (position,)
        if limit is not None:
            sql += " LIMIT ?"
            args = (position, limit)
        with self._mutex:
            return self.connection.execute(sql, args).fetchall()

    def append(self, position: int, record: str) -> None:
        with self._mutex:
            self.connection.execute("INSERT INTO log VALUES (?, ?)", (position, record))
            self.connection.execute("UPDATE head SET position = ?", (position,))

    def append_rows(self, rows: list[tuple[int, str]]) -> None:
        with self._mutex:
            self.connection.executemany("INSERT INTO log VALUES (?, ?)", rows)
            self.connection.execute("UPDATE head SET position = ?", (rows[-1][0],))

    def commit(self) -> None:
        with self._mutex:
            self.connection.execute("COMMIT")

    def rollback(self) -> None:
        with self._mutex, contextlib.suppress(sqlite3.Error):
            if self.connection.in_transaction:
                self.connection.execute("ROLLBACK")

    def record_at(self, position: int) -> str | None:
        with self._mutex:
            found = self._one("SELECT record FROM log WHERE position = ?", position)
        return None if found is None else str(found)

    def latest_snapshot(self) -> SnapshotInfo | None:
        with self._mutex:
            row = self.connection.execute(
                "SELECT position, triples FROM snapshots ORDER BY position DESC LIMIT 1"
            ).fetchone()
        return None if row is None else SnapshotInfo(int(row[0]), int(row[1]))

    def snapshot_chunks(self, position: int) -> Iterator[SnapshotChunk]:
        cursor = self.connection.execute(
            "SELECT seq, graph, terms, triples FROM snapshot_chunks WHERE position = ? "
            "ORDER BY seq",
            (position,),
        )
        for seq, graph, terms, triples in cursor:
            yield SnapshotChunk(seq, graph, terms, triples)

    def legacy_snapshot_rows(self, position: int) -> Iterator[LegacySnapshotRow]:
        cursor = self.connection.execute(
            "SELECT graph, s, p, o FROM snapshot_triples WHERE position = ?", (position,)
        )
        while True:
            rows = cursor.fetchmany(10_000)
            if not rows:
                return
            yield from rows

    def write_snapshot(self, position: int, chunks: Iterable[SnapshotChunk], count: int) -> None:
        with self._mutex:
            c = self.connection
            c.execute("DELETE FROM snapshot_chunks WHERE position = ?", (position,))
            c.executemany(
                "INSERT INTO snapshot_chunks VALUES (?, ?, ?, ?, ?)",
                ((position, k.seq, k.graph, k.terms, k.triples) for k in chunks),
            )
            c.execute("INSERT OR REPLACE INTO snapshots VALUES (?, ?)", (position, count))
            c.execute("DELETE FROM snapshot_chunks WHERE position < ?", (position,))
            c.execute("DELETE FROM snapshots WHERE position < ?", (position,))
            c.execute("DROP TABLE IF EXISTS snapshot_triples")  # format version 1's
            c.execute("UPDATE meta SET value = ? WHERE key = 'version'", (FORMAT_VERSION,))

    def delete_entries_through(self, position: int) -> int:
        with self._mutex:
            return self.connection.execute(
                "DELETE FROM log WHERE position <= ?", (position,)
            ).rowcount

    def first_entry(self) -> int | None:
        with self._mutex:
            found = self._one("SELECT min(position) FROM log")
        return None if found is None else _integer(found)

    def close(self) -> None:
        with self._mutex:
            if self._closed_already():
                return
            if not self.readonly:
                with contextlib.suppress(sqlite3.Error):
                    self.connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            self.connection.close()
            if self._lock_fd is not None:
                os.close(self._lock_fd)  # closing the descriptor drops the flock
                self._lock_fd = None

    def _closed_already(self) -> bool:
        closed = getattr(self, "_closed", False)
        self._closed = True
        return closed


def _integer(value: object) -> int:
    """An INTEGER column's value (SQLite hands back what the row holds)."""
    if not isinstance(value, int):
        raise StoreError(f"expected an integer in the store, found {value!r}")
    return value


class SQLiteStore(LogStore):
    """``ARTPROF_STORE=sqlite``: the in-memory indexes over a log in one SQLite file."""

    name = "sqlite"

    def __init__(
        self,
        path: Path | str,
        *,
        fsync: bool = True,
        compact_batches: int = DEFAULT_COMPACT_BATCHES,
    ) -> None:
        engine = SQLiteEngine(path, fsync=fsync)
        try:
            super().__init__(engine, compact_batches=compact_batches)
        except BaseException:
            engine.close()
            raise

    @classmethod
    def from_settings(cls, settings: Settings) -> SQLiteStore:
        if settings.store_path is None:
            raise ValueError("the sqlite store needs a file (ARTPROF_STORE_PATH)")
        return cls(
            settings.store_path,
            fsync=settings.store_fsync,
            compact_batches=settings.store_compact_batches,
        )


def has_journal(folder: Path) -> bool:
    """Whether ``folder`` holds data of the former JSON-lines journal store."""
    from artprof_server.kb import disk

    return (folder / disk.JOURNAL).exists() or (folder / disk.SNAPSHOTS).is_dir()


def migrate_journal(folder: Path, database: Path, *, fsync: bool = True) -> int:
    """Copy a JSON-lines journal store (``folder``) into a new SQLite store ``database``
    as one snapshot, then rename the journal files to ``*.migrated`` so it happens once.
    Returns the number of triples. The database is built beside its final name and
    renamed into place, so a crash part-way leaves the journal as the only copy."""
    from artprof_server.kb import disk as journal

    old = journal.DiskStore(folder, fsync=fsync)
    building = database.with_name(database.name + ".migrating")
    building.unlink(missing_ok=True)
    try:
        target = SQLiteStore(building, fsync=fsync)
        try:
            for graph in old.graph_names():
                add = target._graph_index(graph).add_triple
                for triple in old.index(graph).match(None, None, None):
                    add(*triple)
            count = sum(len(index) for index in target._indexes.values())
            target.compact()
        finally:
            target.close()
    finally:
        old.close()
    os.replace(building, database)
    for leftover in (building.with_name(building.name + ".lock"),):
        leftover.unlink(missing_ok=True)
    for name in (journal.JOURNAL, journal.SNAPSHOTS):
        source = folder / name
        if source.exists():
            os.replace(source, folder / f"{name}.migrated")
    (folder / journal.LOCK).unlink(missing_ok=True)
    log.warning(
        "migrated the journal store in %s (%d triples) into %s; the old files are kept as "
        "*.migrated",
        folder,
        count,
        database,
    )
    return count


def folder_database(path: Path) -> Path:
    """The SQLite file of the ``disk`` store at ``path``: ``<path>/artprof.sqlite3`` for a
    folder (or a path that does not exist yet: it becomes a folder), else the file."""
    if path.exists() and not path.is_dir():
        return path
    return path / DATABASE_IN_FOLDER


class FolderStore(SQLiteStore):
    """``ARTPROF_STORE=disk``: the sqlite store kept in a folder (``ARTPROF_STORE_PATH``),
    migrating the folder's JSON-lines journal into it at the first start."""

    name = "disk"

    @classmethod
    def from_settings(cls, settings: Settings) -> SQLiteStore:
        if settings.store_path is None:
            raise ValueError("the disk store needs a folder (ARTPROF_STORE_PATH)")
        folder = settings.store_path
        database = folder_database(folder)
        if database.parent == folder and not database.exists() and has_journal(folder):
            migrate_journal(folder, database, fsync=settings.store_fsync)
        return cls(
            database,
            fsync=settings.store_fsync,
            compact_batches=settings.store_compact_batches,
        )


register_store(SQLiteStore)
register_store(FolderStore)
