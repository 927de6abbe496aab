"""The shared durable store: the batch log in PostgreSQL, followed by every replica.

``ARTPROF_STORE=postgres`` with ``ARTPROF_STORE_URL=postgresql://…`` (psycopg 3). Any
number of ``artprof-server`` processes may open the same database: each is a replica
holding the whole knowledge base in memory and applying every log row in position
order (:mod:`.log` has the protocol). Writers are serialised by the head row's lock
(``SELECT … FOR UPDATE``), so positions are gapless and a row ``n + 1`` is never
visible before row ``n``. A committed row is announced with ``NOTIFY artprof_log``;
replicas ``LISTEN`` and poll every ``ARTPROF_STORE_POLL_INTERVAL`` seconds as well,
so a lost notification (or a broken listening connection) delays a replica by at
most that long. Each replica reports its position in ``replicas`` (the lag metric).

Every connection is re-opened when it breaks (``pg_terminate_backend``, a restart of
PostgreSQL): a write that finds its connection gone is refused with 503 and changes
nothing; a commit whose answer was lost is settled by reading the row back (each
record carries a unique id).
"""

from __future__ import annotations

import contextlib
import logging
import re
import socket
import threading
from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, Any

import psycopg

from artprof_server.errors import StoreError
from artprof_server.kb.log import (
    DEFAULT_COMPACT_BATCHES,
    FORMAT,
    FORMAT_VERSION,
    READABLE_VERSIONS,
    LegacySnapshotRow,
    LogEngine,
    LogStore,
    ReplicaPosition,
    SnapshotChunk,
    SnapshotInfo,
    UnknownCommit,
)
from artprof_server.kb.store import register_store

if TYPE_CHECKING:
    from artprof_server.config import Settings

log = logging.getLogger("artprof.store.postgres")

CHANNEL = "artprof_log"
# Any constant: serialises replicas creating the tables of a new database at once.
SCHEMA_LOCK = 0x41525450

SCHEMA = (
    "CREATE TABLE IF NOT EXISTS artprof_meta (key text PRIMARY KEY, value text NOT NULL)",
    "CREATE TABLE IF NOT EXISTS artprof_head (id int PRIMARY KEY CHECK (id = 1), "
    "position bigint NOT NULL)",
    "CREATE TABLE IF NOT EXISTS artprof_log (position bigint PRIMARY KEY, record text NOT NULL, "
    "written timestamptz NOT NULL DEFAULT now())",
    "CREATE TABLE IF NOT EXISTS artprof_snapshots (position bigint PRIMARY KEY, "
    "triples bigint NOT NULL)",
    "CREATE TABLE IF NOT EXISTS artprof_snapshot_chunks (position bigint NOT NULL, "
    "seq int NOT NULL, graph text NOT NULL, terms text NOT NULL, triples bytea NOT NULL, "
    "PRIMARY KEY (position, seq))",
    "CREATE TABLE IF NOT EXISTS artprof_replicas (name text PRIMARY KEY, "
    "position bigint NOT NULL, seen timestamptz NOT NULL)",
)


def redact(url: str) -> str:
    """The URL without its password (for messages and metrics)."""
    return re.sub(r"(://[^:/@]+):[^@]*@", r"\1:***@", url)


class PostgresEngine(LogEngine):
    """The log in PostgreSQL: one connection for the write transaction, one for reads
    outside it, one listening for notifications; each re-opened when it breaks."""

    shared = True

    def __init__(self, url: str, *, connect_timeout: float = 5.0) -> None:
        self.url = url
        self.description = redact(url)
        self.connect_timeout = connect_timeout
        self._writer: psycopg.Connection[Any] | None = None
        self._reader: psycopg.Connection[Any] | None = None
        self._listener: psycopg.Connection[Any] | None = None
        self._write_lock = threading.RLock()
        self._read_lock = threading.RLock()
        self._listen_lock = threading.Lock()
        self._in_transaction = False
        self._tx_thread = 0
        self._closed = False
        try:
            self._create_schema()
        except psycopg.Error as exc:
            raise StoreError(
                f"{self.description}: cannot open the PostgreSQL store: {exc}",
                store=self.description,
            ) from exc

    # ------------------------------------------------------------ connections

    def _connect(self) -> psycopg.Connection[Any]:
        return psycopg.connect(
            self.url,
            autocommit=True,
            connect_timeout=max(1, int(self.connect_timeout)),
            application_name="artprof-server",
        )

    def _writer_connection(self) -> psycopg.Connection[Any]:
        if self._writer is None or self._writer.closed or self._writer.broken:
            self._writer = self._connect()
        return self._writer

    def _reader_connection(self) -> psycopg.Connection[Any]:
        if self._reader is None or self._reader.closed or self._reader.broken:
            self._reader = self._connect()
        return self._reader

    def _read(self, sql: str, args: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
        """A query on the reader connection, retried once on a fresh connection when
        the old one broke (reads are safe to repeat)."""
        with self._read_lock:
            for attempt in (1, 2):
                try:
                    return self._reader_connection().execute(sql, args).fetchall()
                except psycopg.OperationalError:
                    if attempt == 2 or self._closed:
                        raise
                    self._drop("_reader")
        raise AssertionError("unreachable")

    def _drop(self, which: str) -> None:
        connection = getattr(self, which)
        setattr(self, which, None)
        if connection is not None:
            with contextlib.suppress(Exception):
                connection.close()

    def _create_schema(self) -> None:
        with self._connect() as connection, connection.transaction():
            connection.execute("SELECT pg_advisory_xact_lock(%s)", (SCHEMA_LOCK,))
            for statement in SCHEMA:
                connection.execute(statement)
            connection.execute(
                "INSERT INTO artprof_meta VALUES ('format', %s), ('version', %s) "
                "ON CONFLICT (key) DO NOTHING",
                (FORMAT, FORMAT_VERSION),
            )
            connection.execute("INSERT INTO artprof_head VALUES (1, 0) ON CONFLICT (id) DO NOTHING")
            meta = dict(connection.execute("SELECT key, value FROM artprof_meta").fetchall())
        if meta.get("format") != FORMAT or meta.get("version") not in READABLE_VERSIONS:
            raise StoreError(
                f"{self.description}: not an ARTProF store of format {FORMAT} "
                f"{', '.join(sorted(READABLE_VERSIONS))} (found {meta})",
                store=self.description,
            )
        self.format_version = meta["version"]

    # ------------------------------------------------------------------ reads

    def head(self) -> int:
        return int(self._read("SELECT position FROM artprof_head")[0][0])

    def entries_after(self, position: int, *, limit: int | None = None) -> list[tuple[int, str]]:
        sql = "SELECT position, record FROM artprof_log WHERE position > %s ORDER BY position"
        args: tuple[Any, ...] = (position,)
        if limit is not None:
            sql += " LIMIT %s"
            args = (position, limit)
        with self._write_lock:
            if self._in_transaction and self._tx_thread == threading.get_ident():
                assert self._writer is not None
                return [(int(p), r) for p, r in self._writer.execute(sql, args).fetchall()]
        return [(int(p), r) for p, r in self._read(sql, args)]

    def record_at(self, position: int) -> str | None:
        rows = self._read("SELECT record FROM artprof_log WHERE position = %s", (position,))
        return rows[0][0] if rows else None

    def latest_snapshot(self) -> SnapshotInfo | None:
        rows = self._read(
            "SELECT position, triples FROM artprof_snapshots ORDER BY position DESC LIMIT 1"
        )
        return SnapshotInfo(int(rows[0][0]), int(rows[0][1])) if rows else None

    def snapshot_chunks(self, position: int) -> Iterator[SnapshotChunk]:
        # a server-side cursor in one transaction: a few chunks in memory at a time, and
        # a compaction by another replica meanwhile is not seen half-way
        with self._read_lock:
            connection = self._reader_connection()
            with connection.transaction(), connection.cursor(name="artprof_snapshot") as cursor:
                cursor.itersize = 4
                cursor.execute(
                    "SELECT seq, graph, terms, triples FROM artprof_snapshot_chunks "
                    "WHERE position = %s ORDER BY seq",
                    (position,),
                )
                for seq, graph, terms, triples in cursor:
                    yield SnapshotChunk(int(seq), graph, terms, bytes(triples))

    def legacy_snapshot_rows(self, position: int) -> Iterator[LegacySnapshotRow]:
        with self._read_lock:
            cursor = self._reader_connection().cursor()
            with cursor.copy(
                "COPY (SELECT graph, s, p, o FROM artprof_snapshot_triples WHERE position = %s) "
                "TO STDOUT",
                (position,),
            ) as copy:
                copy.set_types(["text", "text", "text", "text"])
                yield from copy.rows()

    def first_entry(self) -> int | None:
        found = self._read("SELECT min(position) FROM artprof_log")[0][0]
        return None if found is None else int(found)

    # ---------------------------------------------------------------- writing

    def begin(self) -> int:
        with self._write_lock:
            for attempt in (1, 2):
                try:
                    connection = self._writer_connection()
                    self._in_transaction = True
                    self._tx_thread = threading.get_ident()
                    # One round trip: BEGIN and the head row's lock in one message.
                    cursor = connection.execute(
                        "BEGIN; SELECT position FROM artprof_head WHERE id = 1 FOR UPDATE"
                    )
                    row = cursor.fetchone() if cursor.description else None
                    while row is None and cursor.nextset():
                        row = cursor.fetchone()
                    assert row is not None
                    return int(row[0])
                except psycopg.OperationalError:
                    # Nothing was written yet: a fresh connection may simply try again.
                    self._in_transaction = False
                    self._drop("_writer")
                    if attempt == 2:
                        raise
        raise AssertionError("unreachable")

    def append(self, position: int, record: str) -> None:
        with self._write_lock:
            assert self._writer is not None and self._in_transaction
            # One round trip: the row, the head and the notification (data-modifying
            # CTEs run whether or not the final SELECT reads them).
            self._writer.execute(
                "WITH row AS (INSERT INTO artprof_log (position, record) VALUES (%s, %s)), "
                "head AS (UPDATE artprof_head SET position = %s WHERE id = 1) "
                "SELECT pg_notify(%s, %s)",
                (position, record, position, CHANNEL, str(position)),
            )

    def append_rows(self, rows: list[tuple[int, str]]) -> None:
        if len(rows) == 1:
            self.append(*rows[0])
            return
        with self._write_lock:
            assert self._writer is not None and self._in_transaction
            # A group in one round trip: every row, the head and one notification.
            last = rows[-1][0]
            self._writer.execute(
                "WITH row AS (INSERT INTO artprof_log (position, record) "
                "SELECT * FROM unnest(%s::bigint[], %s::text[])), "
                "head AS (UPDATE artprof_head SET position = %s WHERE id = 1) "
                "SELECT pg_notify(%s, %s)",
                ([p for p, _ in rows], [r for _, r in rows], last, CHANNEL, str(last)),
            )

    def commit(self) -> None:
        with self._write_lock:
            assert self._writer is not None
            self._in_transaction = False
            try:
                self._writer.execute("COMMIT")
            except psycopg.OperationalError as exc:
                self._drop("_writer")
                raise UnknownCommit(str(exc)) from exc

    def rollback(self) -> None:
        with self._write_lock:
            self._in_transaction = False
            if self._writer is None:
                return
            try:
                self._writer.execute("ROLLBACK")
            except Exception:  # a broken connection rolls back by itself
                self._drop("_writer")

    def write_snapshot(self, position: int, chunks: Iterable[SnapshotChunk], count: int) -> None:
        with self._write_lock:
            assert self._writer is not None and self._in_transaction
            connection = self._writer
            connection.execute(
                "DELETE FROM artprof_snapshot_chunks WHERE position = %s", (position,)
            )
            with connection.cursor().copy(
                "COPY artprof_snapshot_chunks (position, seq, graph, terms, triples) FROM STDIN"
            ) as copy:
                for chunk in chunks:
                    copy.write_row((position, chunk.seq, chunk.graph, chunk.terms, chunk.triples))
            connection.execute(
                "INSERT INTO artprof_snapshots VALUES (%s, %s) ON CONFLICT (position) "
                "DO UPDATE SET triples = excluded.triples",
                (position, count),
            )
            connection.execute(
                "DELETE FROM artprof_snapshot_chunks WHERE position < %s", (position,)
            )
            connection.execute("DELETE FROM artprof_snapshots WHERE position < %s", (position,))
            # format version 1 kept text triples; gone once a snapshot by ids exists
            connection.execute("DROP TABLE IF EXISTS artprof_snapshot_triples")
            connection.execute(
                "UPDATE artprof_meta SET value = %s WHERE key = 'version'", (FORMAT_VERSION,)
            )

    def delete_entries_through(self, position: int) -> int:
        with self._write_lock:
            assert self._writer is not None and self._in_transaction
            return self._writer.execute(
                "DELETE FROM artprof_log WHERE position <= %s", (position,)
            ).rowcount

    # -------------------------------------------------------------- replicas

    def report_position(self, replica: str, position: int) -> None:
        self._read(
            "INSERT INTO artprof_replicas VALUES (%s, %s, now()) ON CONFLICT (name) "
            "DO UPDATE SET position = excluded.position, seen = excluded.seen RETURNING 1",
            (replica, position),
        )

    def replica_positions(self) -> list[ReplicaPosition]:
        rows = self._read(
            "SELECT name, position, extract(epoch FROM now() - seen)::float8 "
            "FROM artprof_replicas ORDER BY name"
        )
        return [ReplicaPosition(name, int(pos), float(ago)) for name, pos, ago in rows]

    def wait_for_news(self, timeout: float) -> None:
        with self._listen_lock:
            if self._closed:
                return
            if self._listener is None or self._listener.closed or self._listener.broken:
                self._listener = self._connect()
                self._listener.execute(f"LISTEN {CHANNEL}")
            listener = self._listener
        try:
            for _ in listener.notifies(timeout=timeout, stop_after=1):
                pass
        except psycopg.OperationalError:
            with self._listen_lock:
                self._drop("_listener")
            raise

    def close(self) -> None:
        self._closed = True
        with self._write_lock:
            self._drop("_writer")
        with self._read_lock:
            self._drop("_reader")
        with self._listen_lock:
            self._drop("_listener")


class PostgresStore(LogStore):
    """``ARTPROF_STORE=postgres``: a replica of a knowledge base whose log is shared."""

    name = "postgres"

    def __init__(
        self,
        url: str,
        *,
        compact_batches: int = DEFAULT_COMPACT_BATCHES,
        poll_interval: float = 0.5,
        replica: str | None = None,
    ) -> None:
        engine = PostgresEngine(url)
        try:
            super().__init__(
                engine,
                compact_batches=compact_batches,
                poll_interval=poll_interval,
                replica=replica,
            )
        except BaseException:
            engine.close()
            raise

    @classmethod
    def from_settings(cls, settings: Settings) -> PostgresStore:
        if settings.store_url is None:
            raise ValueError("the postgres store needs a database (ARTPROF_STORE_URL)")
        return cls(
            settings.store_url.get_secret_value(),
            compact_batches=settings.store_compact_batches,
            poll_interval=settings.store_poll_interval,
            replica=settings.store_replica or f"{socket.gethostname()}:{settings.port}",
        )


register_store(PostgresStore)
