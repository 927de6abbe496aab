"""Stores: where the knowledge base's named graphs live.

A :class:`Store` holds the built-in named graphs (TBox, ABox and the temporary
knowledge of running plans) and the graphs clients create, each a
:class:`TripleIndex`. A built-in graph is named by a short word (``"abox"``) and has
the IRI ``urn:artprof:graph:<word>``; a client graph is named by its IRI. Backends
register themselves in :data:`STORES` by name, so the ``ARTPROF_STORE`` setting picks
one without an if-chain.
Only this package touches rdflib's store layer; everything else goes through
:class:`~artprof_server.kb.knowledge_base.KnowledgeBase`.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from rdflib import Graph, URIRef
from rdflib.term import Node

from artprof_server.errors import InvalidTerm, StoreError
from artprof_server.kb.index import TripleIndex
from artprof_server.namespaces import is_valid_iri

if TYPE_CHECKING:
    from artprof_server.config import Settings
    from artprof_server.kb.knowledge_base import KnowledgeBase

# A graph's name: one of GRAPH_NAMES for a built-in graph, else the graph's IRI.
GraphName = str
GRAPH_NAMES: tuple[GraphName, ...] = ("tbox", "abox", "plans")
GRAPH_IRIS: dict[GraphName, URIRef] = {
    name: URIRef(f"urn:artprof:graph:{name}") for name in GRAPH_NAMES
}
_BUILTIN_BY_IRI = {iri: name for name, iri in GRAPH_IRIS.items()}


def graph_iri(name: GraphName) -> URIRef:
    """The IRI of a graph given its name."""
    return GRAPH_IRIS.get(name) or URIRef(name)


def graph_name(iri: str) -> GraphName:
    """The name of the graph with this IRI (a built-in graph's short word, else the IRI)."""
    return _BUILTIN_BY_IRI.get(URIRef(iri), str(iri))


def graph_reference(text: str) -> GraphName:
    """The graph a client names by a built-in graph's word or by an absolute IRI;
    InvalidTerm for anything else."""
    if text in GRAPH_NAMES:
        return text
    if not is_valid_iri(text):
        raise InvalidTerm(
            f"a graph is named by one of {', '.join(GRAPH_NAMES)} or by an absolute IRI, "
            f"not {text!r}",
            graph=text,
        )
    return graph_name(text)


class Store(ABC):
    """A backend holding the knowledge base's named graphs.

    ``persistent`` says whether what is written survives a restart; ``supports_sparql``
    whether rdflib can answer SPARQL over :meth:`dataset` directly.
    """

    name: ClassVar[str]
    persistent: ClassVar[bool] = False
    # whether several batches may share one write transaction (append + commit_appended)
    groups_commits: ClassVar[bool] = False
    supports_sparql: ClassVar[bool] = True

    @abstractmethod
    def index(self, name: GraphName) -> TripleIndex:
        """The triple index holding the named graph (what the knowledge base reads and
        writes); KeyError when there is no such graph."""

    @abstractmethod
    def graph(self, name: GraphName) -> Graph:
        """The named graph as an rdflib ``Graph`` over the same index (for serialisation)."""

    @abstractmethod
    def graph_names(self) -> list[GraphName]:
        """Every graph: the built-in ones first, then client graphs in creation order."""

    @abstractmethod
    def create_graph(self, name: GraphName) -> TripleIndex:
        """Add an empty client graph (the caller checks that it is new) and return its
        index."""

    @abstractmethod
    def drop_graph(self, name: GraphName) -> None:
        """Forget an (emptied) client graph."""

    @classmethod
    def from_settings(cls, settings: Settings) -> Store:
        """A store configured by the server settings (``store_*``); by default the
        backend takes no settings."""
        return cls()

    def union(self) -> Graph:
        """Every graph's triples merged into one new in-memory graph (a copy, for tools
        that want a single rdflib ``Graph``; SPARQL uses :mod:`artprof_server.sparql`'s
        live view instead)."""
        merged = Graph()
        for name in self.graph_names():
            for triple in self.index(name).match(None, None, None):
                merged.add(triple)
        return merged

    def commit(  # noqa: B027 - a no-op unless persistent
        self,
        added: list[tuple[GraphName, tuple[Node, Node, Node]]],
        removed: list[tuple[GraphName, tuple[Node, Node, Node]]],
        expiries: list[list[object]] | None = None,
        created: Sequence[GraphName] = (),
        dropped: Sequence[GraphName] = (),
    ) -> None:
        """Make one applied batch durable (called under the knowledge base's write lock,
        after the indexes changed and before the write is acknowledged; only when
        ``persistent``). Each addition and removal names its graph; a client graph
        exists while it holds triples. ``expiries``: the changes the batch made to the
        expiry schedule (``[key, wall-clock time or None]``, :mod:`.lifespans`), kept
        with it. Raising makes the knowledge base roll the batch back."""

    def append(
        self,
        added: list[tuple[GraphName, tuple[Node, Node, Node]]],
        removed: list[tuple[GraphName, tuple[Node, Node, Node]]],
        expiries: list[list[object]] | None = None,
        created: Sequence[GraphName] = (),
        dropped: Sequence[GraphName] = (),
    ) -> None:
        """Add one applied batch to the open write transaction without committing it
        (group commit: several batches, one :meth:`commit_appended`). Only called when
        ``groups_commits``."""
        raise NotImplementedError(f"the {self.name} store does not commit in groups")

    def commit_appended(self) -> None:
        """Commit every batch :meth:`append` added since :meth:`begin_write`, all of them
        or none (raising makes the knowledge base roll all of them back)."""
        raise NotImplementedError(f"the {self.name} store does not commit in groups")

    def attach(self, kb: KnowledgeBase) -> None:  # noqa: B027 - a no-op unless shared
        """Called once by the knowledge base built over this store (a replica of a shared
        log applies what other replicas write through it)."""

    def begin_write(self) -> None:  # noqa: B027 - a no-op unless persistent
        """Open the store's write transaction before a batch is computed (under the
        knowledge base's write lock; only when ``persistent``). Raising refuses the
        batch; :meth:`commit` or :meth:`abort_write` ends the transaction."""

    def abort_write(self) -> None:  # noqa: B027 - a no-op unless persistent
        """End a write transaction without recording anything (a no-op after a commit)."""

    def close(self) -> None:  # noqa: B027 - optional hook, a no-op for memory
        """Release what the backend holds (files, connections)."""


class MemoryStore(Store):
    """The embedded default: everything in this process's memory, lost on exit."""

    name = "memory"

    def __init__(self) -> None:
        # One context-unaware index per named graph: no per-triple context bookkeeping.
        self._indexes: dict[GraphName, TripleIndex] = {}
        self._graphs: dict[GraphName, Graph] = {}
        for name in GRAPH_NAMES:
            self.create_graph(name)

    def index(self, name: GraphName) -> TripleIndex:
        return self._indexes[name]

    def graph(self, name: GraphName) -> Graph:
        return self._graphs[name]

    def graph_names(self) -> list[GraphName]:
        return list(self._indexes)

    def create_graph(self, name: GraphName) -> TripleIndex:
        iri = graph_iri(name)
        index = self._indexes[name] = TripleIndex(identifier=iri)
        self._graphs[name] = Graph(store=index, identifier=iri)
        return index

    def drop_graph(self, name: GraphName) -> None:
        if name in GRAPH_NAMES:
            raise ValueError(f"the built-in graph {name!r} cannot be dropped")
        self._indexes.pop(name, None)
        self._graphs.pop(name, None)


STORES: dict[str, type[Store]] = {}


def register_store(cls: type[Store]) -> type[Store]:
    """Class decorator (or plain call) adding a backend to :data:`STORES` under its name."""
    STORES[cls.name] = cls
    return cls


register_store(MemoryStore)


def open_store(name: str, settings: Settings | None = None) -> Store:
    """A new store of the named backend, configured by ``settings`` when given; raises
    KeyError listing the known names."""
    try:
        cls = STORES[name]
    except KeyError:
        known = ", ".join(sorted(STORES))
        raise KeyError(f"unknown store {name!r}; known stores: {known}") from None
    return cls.from_settings(settings) if settings is not None else cls()


def exclusive_lock(lock_path: Path, *, store: Path, refusal: str) -> int:
    """Take the flock that keeps a second server off a store kept in files, and write
    this process's id into the lock file; the descriptor (closing it drops the lock).
    A held lock raises StoreError: ``the store STORE is already open by process N
    (lock on LOCK_PATH is held); REFUSAL``."""
    fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = ""
        with contextlib.suppress(OSError):
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        os.close(fd)
        by = f" by process {holder}" if holder else ""
        raise StoreError(
            f"the store {store} is already open{by} (lock on {lock_path} is held); {refusal}",
            path=str(store),
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


# The bundled backends register themselves on import.
from artprof_server.kb import disk as _disk  # noqa: E402, F401
from artprof_server.kb import postgres_log as _postgres_log  # noqa: E402, F401
from artprof_server.kb import sqlite_log as _sqlite_log  # noqa: E402, F401
