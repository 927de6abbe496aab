"""The former durable store: the in-memory indexes plus a JSON-lines journal on disk.

No longer a store a server opens: ``ARTPROF_STORE=disk`` is now the SQLite store in a
folder (:class:`~artprof_server.kb.sqlite_log.FolderStore`), which reads an existing
journal folder with this class once and migrates it (``migrate_journal``). The format,
as written by earlier versions:

Reads never touch the disk: the three graphs live in the same :class:`TripleIndex`
objects as in the memory store. Durability comes from the folder ``path``::

    path/LOCK               flock'ed while a store has the folder open (holds its pid)
    path/journal.log        one JSON line per committed batch, appended and fsync'ed
                            before the knowledge base acknowledges the write
    path/snapshot/<g>.nt    each built-in graph as N-Triples, written by :meth:`DiskStore.compact`
    path/snapshot/named/<hash>.nt   each client graph, its IRI in a first ``# <iri>`` line

A journal line is ``{"g": graph, "add": [[s, p, o], ...], "del": [[graph, s, p, o], ...]}``
(an addition into another graph than ``g`` is ``[graph, s, p, o]``) with every term in
N-Triples syntax (read back with ``rdflib.util.from_n3``; blank
node labels are kept, so a blank node is the same node across graphs and restarts).
Replay applies a line's removals before its additions, as the knowledge base does. A
client graph exists on disk while it holds triples: one left empty is not recreated
on open (SPARQL 1.1 Update allows a store that does not keep empty graphs).

Opening loads the snapshots, then replays the journal. A torn last line (a crash in
the middle of a write that was therefore never acknowledged) is dropped with a
warning; any other bad line stops the open with an error naming it, since the lines
after it hold acknowledged data. Replaying the journal over a newer snapshot gives the
same result (each line's effect is decided by its last operation on a triple), so a
crash part-way through a compaction loses nothing.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rdflib import Literal, URIRef
from rdflib.term import Node

from artprof_server.errors import StoreError
from artprof_server.kb.index import TripleIndex
from artprof_server.kb.records import term_from_nt, term_to_nt
from artprof_server.kb.store import GRAPH_NAMES, GraphName, MemoryStore, exclusive_lock

if TYPE_CHECKING:
    from artprof_server.config import Settings

log = logging.getLogger("artprof.store.disk")

JOURNAL = "journal.log"
SNAPSHOTS = "snapshot"
NAMED = "named"  # client graphs' snapshots, under SNAPSHOTS
LOCK = "LOCK"
DEFAULT_COMPACT_BYTES = 64 * 1024 * 1024

Triple = tuple[Node, Node, Node]


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        written = os.write(fd, view)
        view = view[written:]


class DiskStore(MemoryStore):
    """A :class:`MemoryStore` whose committed batches survive restarts and crashes."""

    name = "journal"
    persistent = True

    def __init__(
        self,
        path: Path | str,
        *,
        fsync: bool = True,
        compact_bytes: int = DEFAULT_COMPACT_BYTES,
    ) -> None:
        super().__init__()
        self.path = Path(path)
        self.fsync = fsync
        self.compact_bytes = compact_bytes
        self._mutex = threading.RLock()
        self._journal_fd: int | None = None
        self._broken: BaseException | None = None
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock_fd: int | None = self._take_lock()
        try:
            self._recover()
            self._journal_fd = os.open(
                self._journal_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644
            )
            self._journal_size = os.fstat(self._journal_fd).st_size
        except BaseException:
            self._release_lock()
            raise

    @classmethod
    def from_settings(cls, settings: Settings) -> DiskStore:
        if settings.store_path is None:
            raise ValueError("the disk store needs a folder (ARTPROF_STORE_PATH)")
        return cls(settings.store_path, fsync=settings.store_fsync)

    # ------------------------------------------------------------------ files

    @property
    def _journal_path(self) -> Path:
        return self.path / JOURNAL

    def _snapshot_path(self, graph: GraphName) -> Path:
        if graph in GRAPH_NAMES:
            return self.path / SNAPSHOTS / f"{graph}.nt"
        digest = hashlib.sha256(graph.encode()).hexdigest()[:32]
        return self.path / SNAPSHOTS / NAMED / f"{digest}.nt"

    def _graph_index(self, graph: GraphName) -> TripleIndex:
        """The graph's index, creating a client graph on first mention."""
        if graph not in self._indexes:
            self.create_graph(graph)
        return self._indexes[graph]

    @property
    def journal_bytes(self) -> int:
        """The journal's current size (what automatic compaction compares with)."""
        return self._journal_size

    def _take_lock(self) -> int:
        return exclusive_lock(
            self.path / LOCK,
            store=self.path,
            refusal="two servers cannot share one folder",
        )

    def _release_lock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing the descriptor drops the flock
            self._lock_fd = None

    # --------------------------------------------------------------- recovery

    def _recover(self) -> None:
        for stale in [
            *self.path.glob(f"{SNAPSHOTS}/*.tmp"),
            *self.path.glob(f"{SNAPSHOTS}/{NAMED}/*.tmp"),
            self.path / f"{JOURNAL}.tmp",
        ]:
            stale.unlink(missing_ok=True)
        for graph in GRAPH_NAMES:
            snapshot = self._snapshot_path(graph)
            if snapshot.exists():
                self._load_snapshot(graph, snapshot)
        for snapshot in sorted(self.path.glob(f"{SNAPSHOTS}/{NAMED}/*.nt")):
            self._load_snapshot(None, snapshot)
        if self._journal_path.exists():
            self._replay(self._journal_path)
        for graph in self.graph_names():
            if graph not in GRAPH_NAMES and not len(self._indexes[graph]):
                self.drop_graph(graph)

    def _load_snapshot(self, graph: GraphName | None, snapshot: Path) -> None:
        """Load one snapshot; ``graph`` None reads the name from its ``# <iri>`` line."""
        data = snapshot.read_bytes()
        if data and not data.endswith(b"\n"):
            raise StoreError(f"{snapshot}: truncated (no final newline)", path=str(snapshot))
        lines = data.split(b"\n")[:-1] if data else []
        first = 1
        if graph is None:
            header = lines[0].decode("utf-8", "replace") if lines else ""
            if not (header.startswith("# <") and header.endswith(">")):
                raise StoreError(f"{snapshot}: no '# <graph IRI>' first line", path=str(snapshot))
            graph = _checked_graph(header[3:-1])
            lines, first = lines[1:], 2
        add = self._graph_index(graph).add_triple
        for number, raw in enumerate(lines, first):
            try:
                s, p, rest = raw.decode("utf-8").split(" ", 2)
                if not rest.endswith(" ."):
                    raise ValueError("a line must end with ' .'")
                add(term_from_nt(s), term_from_nt(p), term_from_nt(rest[:-2]))
            except ValueError as exc:  # includes UnicodeDecodeError and bad unpacking
                raise StoreError(
                    f"{snapshot}: line {number} is corrupt: {exc}", path=str(snapshot), line=number
                ) from exc

    def _replay(self, journal: Path) -> None:
        data = journal.read_bytes()
        lines = data.split(b"\n")  # the piece after the last newline is b"" when intact
        complete, tail = lines[:-1], lines[-1]
        torn_at: int | None = None
        if tail:
            torn_at = len(complete) + 1
        for number, raw in enumerate(complete, 1):
            try:
                removals, additions = self._decode(raw)
            except ValueError as exc:
                if number == len(complete) and not tail and not _is_json(raw):
                    # A torn write whose garbage happened to end in a newline.
                    torn_at = number
                    break
                raise StoreError(
                    f"{journal}: line {number} is corrupt: {exc}; refusing to open, since "
                    "the lines after it hold acknowledged writes (repair or remove the line)",
                    path=str(journal),
                    line=number,
                ) from exc
            for name, triple in removals:
                self._graph_index(name).remove_triple(*triple)
            for name, triple in additions:
                self._graph_index(name).add_triple(*triple)
        if torn_at is not None:
            keep = sum(len(line) + 1 for line in lines[: torn_at - 1])
            log.warning(
                "%s: ignoring the torn last line %d (%d bytes, a write interrupted by a "
                "crash, never acknowledged) and truncating it away",
                journal,
                torn_at,
                len(data) - keep,
            )
            fd = os.open(journal, os.O_WRONLY)
            try:
                os.ftruncate(fd, keep)
                os.fsync(fd)
            finally:
                os.close(fd)

    @staticmethod
    def _decode(
        raw: bytes,
    ) -> tuple[list[tuple[GraphName, Triple]], list[tuple[GraphName, Triple]]]:
        try:
            record = json.loads(raw)
        except ValueError as exc:
            raise ValueError(f"not JSON ({exc})") from exc
        if not isinstance(record, dict) or set(record) != {"g", "add", "del"}:
            raise ValueError("not a batch record")
        graph = _checked_graph(record["g"])
        additions: list[tuple[GraphName, Triple]] = []
        for item in record["add"]:
            if isinstance(item, list) and len(item) == 3:
                additions.append((graph, _triple(item)))
            elif isinstance(item, list) and len(item) == 4:
                additions.append((_checked_graph(item[0]), _triple(item[1:])))
            else:
                raise ValueError(f"bad addition {item!r}")
        removals: list[tuple[GraphName, Triple]] = []
        for item in record["del"]:
            if not isinstance(item, list) or len(item) != 4:
                raise ValueError(f"bad removal {item!r}")
            removals.append((_checked_graph(item[0]), _triple(item[1:])))
        return removals, additions

    # ---------------------------------------------------------------- writing

    def commit(
        self,
        added: list[tuple[GraphName, Triple]],
        removed: list[tuple[GraphName, Triple]],
        expiries: list[list[object]] | None = None,  # the journal never kept them
        created: Sequence[GraphName] = (),  # nor graphs apart from their triples
        dropped: Sequence[GraphName] = (),
    ) -> None:
        nt = term_to_nt
        graph = added[0][0] if added else "abox"
        record = {
            "g": graph,
            "add": [
                [nt(s), nt(p), nt(o)] if name == graph else [name, nt(s), nt(p), nt(o)]
                for name, (s, p, o) in added
            ],
            "del": [[name, nt(s), nt(p), nt(o)] for name, (s, p, o) in removed],
        }
        line = (json.dumps(record, ensure_ascii=False, separators=(",", ":")) + "\n").encode()
        with self._mutex:
            fd = self._writable_journal()
            offset = self._journal_size
            try:
                _write_all(fd, line)
                if self.fsync:
                    os.fsync(fd)
            except BaseException:
                self._undo_append(fd, offset)
                raise
            self._journal_size = offset + len(line)
            if self._journal_size > self.compact_bytes:
                try:
                    self.compact()
                except Exception:  # the batch is durable in the journal; keep going
                    log.exception("automatic compaction of %s failed", self.path)

    def _writable_journal(self) -> int:
        if self._broken is not None:
            raise StoreError(
                f"the store {self.path} stopped accepting writes after an earlier failure: "
                f"{self._broken}",
                path=str(self.path),
            )
        if self._journal_fd is None:
            raise StoreError(f"the store {self.path} is closed", path=str(self.path))
        return self._journal_fd

    def _undo_append(self, fd: int, offset: int) -> None:
        """Cut a failed append off the journal so that the next line does not follow a
        half-written one; if even that fails, refuse every later write."""
        try:
            os.ftruncate(fd, offset)
            if self.fsync:
                os.fsync(fd)
        except OSError as exc:
            self._broken = exc
            log.error("cannot truncate %s after a failed write: %s", self._journal_path, exc)

    def compact(self) -> None:
        """Write every graph to its snapshot and empty the journal.

        Takes the owning knowledge base's lock (the indexes' ``lock``), so a snapshot
        never holds half of a batch."""
        with self._indexes[GRAPH_NAMES[0]].lock, self._mutex:
            fd = self._writable_journal()
            snapshots = self.path / SNAPSHOTS
            snapshots.mkdir(exist_ok=True)
            named = snapshots / NAMED
            if any(graph not in GRAPH_NAMES for graph in self.graph_names()):
                named.mkdir(exist_ok=True)
            written: set[Path] = set()
            for graph in self.graph_names():
                final = self._snapshot_path(graph)
                written.add(final)
                tmp = final.with_name(final.name + ".tmp")
                with open(tmp, "wb") as out:
                    nt = term_to_nt
                    if graph not in GRAPH_NAMES:
                        out.write(f"# <{graph}>\n".encode())
                    for s, p, o in self._indexes[graph].match(None, None, None):
                        out.write(f"{nt(s)} {nt(p)} {nt(o)} .\n".encode())
                    out.flush()
                    os.fsync(out.fileno())
                os.replace(tmp, final)
            _fsync_dir(snapshots)
            if named.exists():
                _fsync_dir(named)
            tmp_journal = self.path / f"{JOURNAL}.tmp"
            new_fd = os.open(
                tmp_journal, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_TRUNC, 0o644
            )
            try:
                os.fsync(new_fd)
                os.replace(tmp_journal, self._journal_path)
            except BaseException:
                os.close(new_fd)
                raise
            self._journal_fd, self._journal_size = new_fd, 0
            os.close(fd)
            _fsync_dir(self.path)
            # Snapshots of dropped graphs go only once the journal that dropped them is
            # folded in (before, replaying it over them gives the same empty result).
            for stale in set(named.glob("*.nt")) - written:
                stale.unlink(missing_ok=True)

    def close(self) -> None:
        """Compact, close the journal and release the folder's lock (idempotent)."""
        with self._mutex:
            if self._journal_fd is not None:
                if self._broken is None:
                    try:
                        self.compact()
                    except Exception:  # the journal still holds everything
                        log.exception("compaction of %s at close failed", self.path)
                os.close(self._journal_fd)
                self._journal_fd = None
            self._release_lock()


def _is_json(raw: bytes) -> bool:
    try:
        json.loads(raw)
    except ValueError:
        return False
    return True


def _checked_graph(name: Any) -> GraphName:
    """A graph name read back from disk: a built-in graph's word or an absolute IRI."""
    if isinstance(name, str) and (name in GRAPH_NAMES or (":" in name and " " not in name)):
        return name
    raise ValueError(f"unknown graph {name!r}")


def _triple(terms: list[Any]) -> Triple:
    s, p, o = (term_from_nt(t) for t in terms)
    if isinstance(s, Literal) or not isinstance(p, URIRef):
        raise ValueError(f"not a triple: {terms!r}")
    return s, p, o
