"""Durable stores on a database engine: the in-memory indexes plus a log of batches.

Reads never touch the database: the graphs live in the same :class:`TripleIndex`
objects as in the memory store (the fast path for Prolog). Every applied batch is one
row of a *log* in a database (:class:`LogEngine`: SQLite in :mod:`.sqlite_log`,
PostgreSQL in :mod:`.postgres_log`), numbered by a gapless *position* (1, 2, 3 ...)::

    head(position)                   the last position written (one row)
    log(position, record)            one batch per row (records.encode_batch)
    snapshots(position, triples)     a whole copy of the graphs as of ``position``
    snapshot_chunks(position, seq, graph, terms, triples)
                                     its parts: each graph's term table (JSON) and
                                     its triples as packed ids (see below)

The write protocol (the knowledge base calls it under its write lock):

1. :meth:`LogStore.begin_write` opens a transaction that locks the head row, so
   writers from every replica are serialised by the database, and applies whatever
   other replicas wrote since this one last looked (so the new batch is computed
   against the state it will follow in the log);
2. the knowledge base applies the batch to its indexes;
3. :meth:`LogStore.commit` appends the effective changes at ``head + 1`` and commits;
   only then is the write acknowledged. A failure rolls the transaction back and the
   knowledge base rolls its indexes back (``StoreError``, 503).

A replica of a shared log (``engine.shared``) also *follows* it: a thread waits for
the engine's notification (PostgreSQL ``LISTEN``), or at most ``poll_interval``
seconds, and applies new rows in order. A snapshot (:meth:`LogStore.compact`) is taken
under the head lock; log rows older than both the snapshot and every live replica's
position are deleted. Opening loads the newest snapshot and replays the rows after it;
any hole (a snapshot with fewer triples than it recorded, a missing row) refuses the
open with the reason named, so a damaged store is never mistaken for a small one.
A snapshot is stored by ids (format version 3): for each graph, chunks holding its
term table (``records.term_groups``: JSON groups of terms of one kind) and then its
triples in the order they were added, three little-endian 32-bit term ids each
(``TripleIndex.packed_triples``). Reopening builds each term once and fills the index
with the ids as they are. A store of an older format is read as it is and rewritten in
this one by a snapshot taken at once when it opens for writing: version 2 (the same
tables, a term table of one JSON entry per term) and version 1 (text triples in
``snapshot_triples``).
Design notes: ``docs/durable-log.md``.
"""

from __future__ import annotations

import gc
import itertools
import json
import logging
import threading
import time
import uuid
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from artprof_server.errors import StoreError
from artprof_server.kb.records import (
    DecodedBatch,
    TermReader,
    TermTable,
    Triple,
    decode_batch,
    encode_batch,
    term_groups,
)
from artprof_server.kb.store import GRAPH_NAMES, GraphName, MemoryStore, graph_reference

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase

log = logging.getLogger("artprof.store.log")
_Read = TypeVar("_Read")

FORMAT = "artprof-log"
FORMAT_VERSION = "3"
# Older formats this server reads (and rewrites at its first snapshot).
READABLE_VERSIONS = frozenset({"1", "2", FORMAT_VERSION})
# how a snapshot chunk's term table is read, by format version (1 has no chunks)
_TERM_TABLE_READERS: dict[str, Callable[[TermTable, list[Any]], None]] = {
    "2": TermTable.read_entries,
    FORMAT_VERSION: TermTable.read_groups,
}
DEFAULT_COMPACT_BATCHES = 10_000
# A replica that has not reported its position for this long no longer holds back the
# deletion of old log rows (it will catch up from the snapshot when it comes back).
LIVE_REPLICA_SECONDS = 60.0

# A snapshot chunk under this name (never a graph's: not an absolute IRI) holds the
# expiry schedule: ``terms`` is a JSON list of [key, wall-clock time].
EXPIRIES = "#expiries"
TERMS_PER_CHUNK = 50_000
TRIPLES_PER_CHUNK = 100_000
# A snapshot of this many triples or more is frozen out of the cyclic GC once loaded
# (``LogStore._load``); a smaller one is not worth the full collection before it.
FREEZE_FROM_TRIPLES = 100_000


@dataclass(frozen=True)
class SnapshotChunk:
    """A part of a snapshot: ``seq`` counts the chunks from 0; ``terms`` is a JSON list of
    term table entries (or the expiry schedule), ``triples`` packed ids (may be empty)."""

    seq: int
    graph: str
    terms: str
    triples: bytes


# A snapshot row of format version 1: graph, s, p, o in N-Triples syntax (or
# EXPIRIES, key, wall-clock time, "").
LegacySnapshotRow = tuple[str, str, str, str]


@dataclass(frozen=True)
class SnapshotInfo:
    position: int
    triples: int


@dataclass(frozen=True)
class ReplicaPosition:
    name: str
    position: int
    seen_seconds_ago: float


@dataclass(frozen=True)
class LogStatus:
    """What the metrics report about this replica and the log (read at call time)."""

    engine: str
    replica: str
    position: int
    head: int
    snapshot_position: int
    batches_written: int
    batches_replicated: int
    batches_per_second: float
    replicas: list[ReplicaPosition]

    @property
    def lag(self) -> int:
        return max(0, self.head - self.position)


class UnknownCommit(Exception):
    """The connection broke while committing: the engine cannot say whether it landed."""


class LogEngine(ABC):
    """One database holding the log. Write methods run inside the transaction opened by
    :meth:`begin` (one at a time: the store serialises its callers)."""

    shared: ClassVar[bool] = False
    description: str
    readonly: bool = False
    format_version: str = FORMAT_VERSION  # the store's, as found when it was opened

    @abstractmethod
    def head(self) -> int:
        """The last position written (0 for an empty log), outside any transaction."""

    @abstractmethod
    def begin(self) -> int:
        """Open the write transaction, lock the head row and return the head."""

    @abstractmethod
    def entries_after(self, position: int, *, limit: int | None = None) -> list[tuple[int, str]]:
        """Log rows after ``position`` in order (in the write transaction if one is open)."""

    @abstractmethod
    def append(self, position: int, record: str) -> None:
        """Write the row at ``position`` and move the head (in the write transaction)."""

    def append_rows(self, rows: list[tuple[int, str]]) -> None:
        """Write consecutive rows and move the head to the last (in the write
        transaction); engines override it to send them in one statement."""
        for position, record in rows:
            self.append(position, record)

    @abstractmethod
    def commit(self) -> None:
        """Commit the write transaction; :class:`UnknownCommit` when the outcome is lost."""

    @abstractmethod
    def rollback(self) -> None:
        """Abandon the write transaction (never raises)."""

    @abstractmethod
    def record_at(self, position: int) -> str | None:
        """The row at ``position`` on a fresh connection (to settle an unknown commit)."""

    @abstractmethod
    def latest_snapshot(self) -> SnapshotInfo | None: ...

    @abstractmethod
    def snapshot_chunks(self, position: int) -> Iterator[SnapshotChunk]:
        """The snapshot's chunks in ``seq`` order."""

    @abstractmethod
    def legacy_snapshot_rows(self, position: int) -> Iterator[LegacySnapshotRow]:
        """A format version 1 snapshot's rows (read when :attr:`format_version` is "1")."""

    @abstractmethod
    def write_snapshot(self, position: int, chunks: Iterable[SnapshotChunk], count: int) -> None:
        """Store a snapshot (in the write transaction), drop older snapshots and mark the
        store as of :data:`FORMAT_VERSION` (dropping what an older format kept)."""

    @abstractmethod
    def delete_entries_through(self, position: int) -> int:
        """Delete log rows up to ``position`` (in the write transaction)."""

    @abstractmethod
    def first_entry(self) -> int | None:
        """The oldest position still in the log."""

    def report_position(self, replica: str, position: int) -> None:  # noqa: B027
        """Tell the other replicas how far this one got (shared logs only)."""

    def replica_positions(self) -> list[ReplicaPosition]:
        return []

    def wait_for_news(self, timeout: float) -> None:
        """Block until another writer may have appended, or ``timeout`` passed."""
        time.sleep(timeout)

    def close(self) -> None:  # noqa: B027
        """Close the connections."""


class LogStore(MemoryStore):
    """A :class:`MemoryStore` whose batches are rows of a log on a :class:`LogEngine`."""

    persistent = True
    groups_commits = True

    def __init__(
        self,
        engine: LogEngine,
        *,
        compact_batches: int = DEFAULT_COMPACT_BATCHES,
        poll_interval: float = 0.5,
        replica: str | None = None,
        upgrade: bool = True,
    ) -> None:
        """``upgrade``: rewrite a store of an older format at once (False: only read
        it, as ``artprof-server check`` does)."""
        super().__init__()
        self.engine = engine
        self.compact_batches = compact_batches
        self.poll_interval = poll_interval
        self.replica = replica or (f"replica-{uuid.uuid4().hex[:8]}" if engine.shared else "local")
        self.position = 0  # the last log position applied to the indexes
        self._kb: KnowledgeBase | None = None
        self._mutex = threading.RLock()
        self._in_transaction = False
        # rows appended in the open write transaction, not yet committed: (position,
        # record, expiries)
        self._staged: list[tuple[int, str, list[list[object]] | None]] = []
        self._closed = False
        self._broken: str | None = None
        self._applied = threading.Condition(threading.Lock())
        self._stop = threading.Event()
        self._follower: threading.Thread | None = None
        self._snapshot_position = 0
        # metrics
        self.batches_written = 0
        self.batches_replicated = 0
        self._recent: deque[float] = deque(maxlen=10_000)
        self.head_seen = 0
        # The expiry schedule (lifespans) as of ``position``: key -> wall-clock time.
        self.expiries: dict[str, float] = {}
        self._load()
        if upgrade and engine.format_version != FORMAT_VERSION and not engine.readonly:
            # an older format: rewritten in this one by a snapshot, in one transaction
            self.compact()
            log.info(
                "%s: store format %s rewritten as %s",
                engine.description,
                engine.format_version,
                FORMAT_VERSION,
            )
            engine.format_version = FORMAT_VERSION

    # ---------------------------------------------------------------- opening

    def _load(self) -> None:
        # The cyclic GC paused while the indexes are built: millions of new dicts and
        # tuples (none in a cycle) would trigger a collection every 700 allocations and
        # full ones over the growing heap (a third of the CPU time of a reopen). A large
        # snapshot's objects are then moved to the permanent generation: they live as
        # long as the process, and otherwise the first collection after the load would
        # scan them all (1.6 s of a 1M-literal reopen); refcounting still frees what a
        # later write removes. Garbage cycles are collected first, so none is frozen.
        snapshot = self.engine.latest_snapshot()
        freeze = snapshot is not None and snapshot.triples >= FREEZE_FROM_TRIPLES
        collecting = gc.isenabled()
        if freeze:
            gc.collect()
        gc.disable()
        try:
            self._load_log(snapshot)
            if freeze:
                gc.freeze()
        finally:
            if collecting:
                gc.enable()

    def _load_log(self, snapshot: SnapshotInfo | None) -> None:
        engine = self.engine
        if snapshot is not None:
            try:
                if engine.format_version == "1":
                    loaded = self._load_legacy_snapshot(snapshot.position)
                else:
                    loaded = self._load_snapshot(snapshot.position)
            except ValueError as exc:
                raise StoreError(
                    f"{engine.description}: snapshot {snapshot.position} is damaged: {exc}",
                    store=engine.description,
                ) from exc
            if loaded != snapshot.triples:
                raise StoreError(
                    f"{engine.description}: snapshot {snapshot.position} is damaged: it holds "
                    f"{loaded} of the {snapshot.triples} triples it recorded; refusing to start "
                    "with part of the knowledge",
                    store=engine.description,
                )
            self.position = self._snapshot_position = snapshot.position
        head = engine.head()
        entries = engine.entries_after(self.position)
        self._check_continuous(entries, head)
        for position, record in entries:
            self._apply_direct(self._decode(position, record))
            self.position = position
        self.head_seen = head
        log.info(
            "%s: opened at position %d (snapshot %d, %d log rows replayed)",
            engine.description,
            self.position,
            self._snapshot_position,
            len(entries),
        )

    def _load_snapshot(self, position: int) -> int:
        """Fill the indexes from a snapshot stored by ids; the number of triples (and
        expiries) it held. ValueError naming what is damaged."""
        graphs: dict[str, tuple[TermTable, list[bytes]]] = {}
        read_terms = _TERM_TABLE_READERS[self.engine.format_version]
        expected = 0
        loaded = 0
        for chunk in self.engine.snapshot_chunks(position):
            if chunk.seq != expected:
                raise ValueError(f"chunk {expected} is missing")
            expected += 1
            if chunk.graph == EXPIRIES:
                loaded += self._load_expiries(chunk.terms)
                continue
            parts = graphs.get(chunk.graph)
            if parts is None:
                if not _is_graph(chunk.graph):
                    raise ValueError(f"it names a graph that cannot be one: {chunk.graph!r}")
                parts = graphs[chunk.graph] = (TermTable(), [])
            try:
                entries = json.loads(chunk.terms)
            except ValueError:
                raise ValueError(f"chunk {chunk.seq}'s term table is not JSON") from None
            if not isinstance(entries, list):
                raise ValueError(f"chunk {chunk.seq}'s term table is not a list")
            read_terms(parts[0], entries)
            if chunk.triples:
                parts[1].append(chunk.triples)
        for graph, (table, packed) in graphs.items():
            loaded += self._graph_index(graph).load_packed(table.nodes, packed)
        return loaded

    def _load_expiries(self, text: str) -> int:
        try:
            schedule = json.loads(text)
            for key, at in schedule:
                if type(key) is not str or type(at) not in (int, float):
                    raise ValueError
                self.expiries[key] = float(at)
        except (ValueError, TypeError):
            raise ValueError(f"bad expiry schedule {text[:80]!r}") from None
        return len(schedule)

    def _load_legacy_snapshot(self, position: int) -> int:
        """A format version 1 snapshot (text triples); ValueError naming what is damaged."""
        read = TermReader()
        loaded = 0
        graphs: dict[str, list[Triple]] = {}  # each graph's triples, in stored order
        for graph, s, p, o in self.engine.legacy_snapshot_rows(position):
            triples = graphs.get(graph)
            if triples is None:
                if graph == EXPIRIES:
                    try:
                        self.expiries[s] = float(p)
                    except ValueError:
                        raise ValueError(f"bad expiry {p!r}") from None
                    loaded += 1
                    continue
                if not _is_graph(graph):
                    raise ValueError(f"it names a graph that cannot be one: {graph!r}")
                triples = graphs[graph] = []
            triples.append(read.triple(s, p, o))
            loaded += 1
        for graph, triples in graphs.items():  # the indexes built in one pass each
            self._graph_index(graph).add_triples(triples)
        return loaded

    def _check_continuous(self, entries: list[tuple[int, str]], head: int) -> None:
        expected = self.position + 1
        for position, _ in entries:
            if position != expected:
                self._missing(expected, position)
            expected += 1
        if expected - 1 < head:
            self._missing(expected, None)

    def _missing(self, expected: int, found: int | None) -> None:
        what = f"the next row is {found}" if found is not None else "the log ends before the head"
        raise StoreError(
            f"{self.engine.description}: log row {expected} is missing ({what}); refusing to "
            "start with part of the knowledge",
            store=self.engine.description,
            position=expected,
        )

    def _decode(self, position: int, record: str) -> DecodedBatch:
        try:
            return decode_batch(record, _is_graph)
        except ValueError as exc:
            raise StoreError(
                f"{self.engine.description}: log row {position} is corrupt: {exc}",
                store=self.engine.description,
                position=position,
            ) from exc

    def _schedule(self, expiries: Iterable[list[Any]]) -> None:
        for key, at in expiries:
            if at is None:
                self.expiries.pop(str(key), None)
            else:
                self.expiries[str(key)] = float(at)

    def _apply_direct(self, batch: DecodedBatch) -> None:
        """Replay a row straight into the indexes (before a knowledge base is attached)."""
        self._schedule(batch.expiries)
        for graph in batch.created:
            self._graph_index(graph)
        for graph, triple in batch.removals:
            self._graph_index(graph).remove_triple(*triple)
        for graph, triple in batch.additions:
            self._graph_index(graph).add_triple(*triple)
        for graph in batch.dropped:
            if graph in self._indexes:
                self.drop_graph(graph)

    def _graph_index(self, graph: GraphName):  # type: ignore[no-untyped-def]
        """The graph's index, creating a client graph on its first mention."""
        if graph not in self._indexes:
            self.create_graph(graph)
        return self._indexes[graph]

    def attach(self, kb: KnowledgeBase) -> None:
        self._kb = kb
        if self.engine.shared and self._follower is None:
            self._follower = threading.Thread(
                target=self._follow, name=f"artprof-log-follower-{self.replica}", daemon=True
            )
            self._follower.start()

    # ------------------------------------------------------------- replicating

    def _apply_replicated(self, entries: list[tuple[int, str]]) -> int:
        """Apply rows written by others, in order, through the knowledge base (so its
        type index, caches and listeners see them); rows already applied are skipped.
        Called with the knowledge base's lock held."""
        from artprof_server.kb.batches import Batch

        kb = self._kb
        applied = 0
        for position, record in entries:
            if position <= self.position:
                continue
            if position != self.position + 1:
                self._broken = (
                    f"log row {self.position + 1} is gone (compacted away while this "
                    "replica was behind); restart the replica to reload from the snapshot"
                )
                raise StoreError(f"{self.engine.description}: {self._broken}")
            batch = self._decode(position, record)
            if kb is None:
                self._apply_direct(batch)
            else:
                self._schedule(batch.expiries)
                known = set(self.graph_names())
                new_graphs = list(
                    dict.fromkeys(
                        [g for g in batch.created if g not in known]
                        + [g for g, _ in batch.additions if g not in known]
                    )
                )
                kb.apply(
                    Batch(
                        graph_removals=[(g, t) for g, t in batch.removals if g in known],
                        graph_additions=batch.additions,
                        create_graphs=new_graphs,
                        drop_graphs=[g for g in batch.dropped if g in known],
                    ),
                    record=False,
                )
            self.position = position
            self.batches_replicated += 1
            self._recent.append(time.monotonic())
            applied += 1
        if applied:
            with self._applied:
                self._applied.notify_all()
        return applied

    def catch_up(self) -> int:
        """Apply every row others wrote since this replica last looked; returns how many."""
        entries = self.engine_read(lambda: self.engine.entries_after(self.position))
        if not entries:
            return 0
        lock = self._kb.lock if self._kb is not None else self._mutex
        with lock, self._mutex:
            if self._in_transaction:
                return 0  # the writer in this process catches up under the head lock
            return self._apply_replicated(entries)

    def engine_read(self, read: Callable[[], _Read]) -> _Read:
        """Run a read on the engine, mapping its failures to :class:`StoreError`."""
        try:
            return read()
        except StoreError:
            raise
        except Exception as exc:
            raise StoreError(f"{self.engine.description}: {exc}") from exc

    def _follow(self) -> None:
        report_every = max(self.poll_interval, 1.0)
        last_report = 0.0
        while not self._stop.is_set():
            try:
                self.engine.wait_for_news(self.poll_interval)
                if self._stop.is_set():
                    break
                self.catch_up()
                now = time.monotonic()
                if now - last_report >= report_every:
                    self.head_seen = self.engine.head()
                    self.engine.report_position(self.replica, self.position)
                    last_report = now
            except Exception as exc:  # the engine reconnects on the next round
                if self._stop.is_set():
                    break
                log.warning("following %s: %s (retrying)", self.engine.description, exc)
                self._stop.wait(min(1.0, self.poll_interval * 2))

    def wait_for(self, position: int, timeout: float) -> bool:
        """Block until this replica has applied ``position`` (read-your-writes for a
        client that wrote on another replica); False after ``timeout`` seconds."""
        if position <= self.position:
            return True
        deadline = time.monotonic() + timeout
        while True:
            self.catch_up()
            if position <= self.position:
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            with self._applied:
                self._applied.wait(min(remaining, 0.05))

    # ---------------------------------------------------------------- writing

    def begin_write(self) -> None:
        with self._mutex:
            self._writable()
            try:
                head = self.engine.begin()
            except Exception as exc:
                self.engine.rollback()
                raise StoreError(f"{self.engine.description}: cannot start a write: {exc}") from exc
            self._in_transaction = True
            try:
                if head > self.position:
                    self._apply_replicated(self.engine.entries_after(self.position))
                if head != self.position:
                    raise StoreError(
                        f"{self.engine.description}: this replica is at position "
                        f"{self.position} but the log's head is {head}"
                    )
            except BaseException as exc:
                self.abort_write()
                if isinstance(exc, StoreError):
                    raise
                raise StoreError(f"{self.engine.description}: {exc}") from exc

    def abort_write(self) -> None:
        with self._mutex:
            self._staged = []
            if self._in_transaction:
                self._in_transaction = False
                self.engine.rollback()

    def commit(
        self,
        added: list[tuple[GraphName, Triple]],
        removed: list[tuple[GraphName, Triple]],
        expiries: list[list[object]] | None = None,
        created: Sequence[GraphName] = (),
        dropped: Sequence[GraphName] = (),
    ) -> None:
        """Append one batch's row and commit it (a group of one; the caller holds the
        knowledge base's write lock, as for every write)."""
        self.append(added, removed, expiries, created, dropped)
        self.commit_appended()

    def append(
        self,
        added: list[tuple[GraphName, Triple]],
        removed: list[tuple[GraphName, Triple]],
        expiries: list[list[object]] | None = None,
        created: Sequence[GraphName] = (),
        dropped: Sequence[GraphName] = (),
    ) -> None:
        """Stage one batch as the row after the ones staged before it in this write
        transaction (group commit); nothing reaches the engine before
        :meth:`commit_appended`."""
        with self._mutex:
            if not self._in_transaction:
                raise StoreError(f"{self.engine.description}: append without begin_write")
            record = encode_batch(
                added,
                removed,
                batch_id=uuid.uuid4().hex,
                expiries=expiries,
                created=created,
                dropped=dropped,
            )
            self._staged.append((self.position + len(self._staged) + 1, record, expiries))

    def commit_appended(self) -> None:
        """Write every staged row and commit them in one transaction: one disk sync for
        the whole group. All of them land or none (a lost answer is settled by reading
        the group's last row back)."""
        with self._mutex:
            if not self._in_transaction:
                raise StoreError(f"{self.engine.description}: commit without begin_write")
            staged, self._staged = self._staged, []
            if not staged:
                self.abort_write()
                return
            last, last_record, _ = staged[-1]
            try:
                self.engine.append_rows([(position, record) for position, record, _ in staged])
                self._in_transaction = False
                self.engine.commit()
            except UnknownCommit as exc:
                self._in_transaction = False
                if not self._landed(last, last_record, exc):
                    raise StoreError(
                        f"{self.engine.description}: the commit did not land: {exc}"
                    ) from exc
            except BaseException:
                self.abort_write()
                raise
            self.position = last
            for _, _, expiries in staged:
                if expiries:
                    self._schedule(expiries)
            self.batches_written += len(staged)
            now = time.monotonic()
            self._recent.extend([now] * len(staged))
        with self._applied:
            self._applied.notify_all()
        if last - self._snapshot_position >= self.compact_batches:
            try:
                self.compact()
            except Exception:  # the batch is in the log; compaction tries again later
                log.exception("automatic compaction of %s failed", self.engine.description)

    def _landed(self, position: int, record: str, cause: Exception) -> bool:
        """Whether an interrupted commit landed: the row at ``position`` is ours."""
        deadline = time.monotonic() + 10
        while True:
            try:
                return self.engine.record_at(position) == record
            except Exception as exc:
                if time.monotonic() > deadline:
                    self._broken = (
                        f"cannot tell whether batch {position} was committed ({cause}; {exc})"
                    )
                    raise StoreError(f"{self.engine.description}: {self._broken}") from exc
                time.sleep(0.2)

    def _writable(self) -> None:
        if self._closed:
            raise StoreError(f"the store {self.engine.description} is closed")
        if self._broken is not None:
            raise StoreError(
                f"the store {self.engine.description} stopped accepting writes: {self._broken}"
            )

    # ------------------------------------------------------------- compaction

    def compact(self) -> None:
        """Write a snapshot of every graph at the current position and delete log rows
        no live replica still needs. Takes the knowledge base's lock and the head lock,
        so a snapshot never holds half of a batch."""
        lock = self._kb.lock if self._kb is not None else self._mutex
        with lock, self._mutex:
            self.begin_write()
            try:
                position = self.position
                count = sum(len(self._indexes[g]) for g in self.graph_names())
                count += len(self.expiries)
                self.engine.write_snapshot(position, self.snapshot_chunks(), count)
                keep_from = position
                for replica in self.engine.replica_positions():
                    if replica.name != self.replica and (
                        replica.seen_seconds_ago < LIVE_REPLICA_SECONDS
                    ):
                        keep_from = min(keep_from, replica.position)
                self.engine.delete_entries_through(keep_from)
                self._in_transaction = False
                self.engine.commit()
            except BaseException:
                self.abort_write()
                raise
            self._snapshot_position = position
            log.info("%s: snapshot at position %d", self.engine.description, position)

    def snapshot_chunks(self) -> Iterator[SnapshotChunk]:
        """The graphs as a snapshot stored by ids (the caller holds the write lock):
        each graph's term table, then its triples; the expiry schedule last."""
        seq = itertools.count()
        for graph in self.graph_names():
            index = self._indexes[graph]
            if not len(index):
                if graph not in GRAPH_NAMES:  # an empty client graph exists all the same
                    yield SnapshotChunk(next(seq), graph, "[]", b"")
                continue
            numbered = index.node_ids()
            for start in range(0, len(numbered), TERMS_PER_CHUNK):
                terms = _json(term_groups(numbered[start : start + TERMS_PER_CHUNK]))
                yield SnapshotChunk(next(seq), graph, terms, b"")
            for packed in index.packed_triples(TRIPLES_PER_CHUNK):
                yield SnapshotChunk(next(seq), graph, "[]", packed)
        schedule = [[key, at] for key, at in self.expiries.items()]
        for start in range(0, len(schedule), TERMS_PER_CHUNK):
            yield SnapshotChunk(
                next(seq), EXPIRIES, _json(schedule[start : start + TERMS_PER_CHUNK]), b""
            )

    # ----------------------------------------------------------------- status

    def status(self) -> LogStatus:
        """This replica's position against the log's head, and every replica's."""
        head = self.engine_read(self.engine.head)
        self.head_seen = max(self.head_seen, head)
        replicas = self.engine_read(self.engine.replica_positions)
        if not any(r.name == self.replica for r in replicas):
            replicas = [*replicas, ReplicaPosition(self.replica, self.position, 0.0)]
        else:  # this replica's own row may be up to a second old: use the live figure
            replicas = [
                ReplicaPosition(r.name, self.position, 0.0) if r.name == self.replica else r
                for r in replicas
            ]
        return LogStatus(
            engine=self.engine.description,
            replica=self.replica,
            position=self.position,
            head=max(head, self.position),
            snapshot_position=self._snapshot_position,
            batches_written=self.batches_written,
            batches_replicated=self.batches_replicated,
            batches_per_second=self.batches_per_second(),
            replicas=replicas,
        )

    def batches_per_second(self, window: float = 10.0) -> float:
        """Batches written or replicated per second over the last ``window`` seconds."""
        since = time.monotonic() - window
        return sum(1 for at in list(self._recent) if at >= since) / window

    def close(self) -> None:
        """Stop following, snapshot when the log grew, close the engine (idempotent)."""
        if self._closed:
            return
        self._stop.set()
        if self._follower is not None:
            self._follower.join(timeout=5)
        try:
            if self._broken is None and self.position > self._snapshot_position:
                self.compact()
        except Exception:  # the log still holds everything
            log.exception("compaction of %s at close failed", self.engine.description)
        with self._mutex:
            self._closed = True
            try:
                self.engine.report_position(self.replica, self.position)
            except Exception:  # best effort: the replica is going away
                log.debug("could not report the final position", exc_info=True)
            self.engine.close()


def _is_graph(name: str) -> bool:
    """Whether a log may name this graph (a built-in graph's word or an absolute IRI)."""
    try:
        return graph_reference(name) == name
    except Exception:  # InvalidTerm: not a graph name
        return False


def _json(value: object) -> str:
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"))
