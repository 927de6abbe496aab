"""Stores: where the knowledge base's named graphs live.

A :class:`Store` holds three named rdflib graphs (TBox, ABox and the temporary
knowledge of running plans) and a read-only union of them for SPARQL. Backends
register themselves in :data:`STORES` by name, so the ``ARTPROF_STORE`` setting picks
one without an if-chain.
Only this package touches rdflib's store layer; everything else goes through
:class:`~artprof_server.kb.knowledge_base.KnowledgeBase`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar, Literal

from rdflib import Graph, URIRef
from rdflib.graph import ReadOnlyGraphAggregate
from rdflib.term import Node

from artprof_server.kb.index import TripleIndex

if TYPE_CHECKING:
    from artprof_server.config import Settings

GraphName = Literal["tbox", "abox", "plans"]
GRAPH_NAMES: tuple[GraphName, ...] = ("tbox", "abox", "plans")
GRAPH_IRIS: dict[GraphName, URIRef] = {
    name: URIRef(f"urn:artprof:graph:{name}") for name in GRAPH_NAMES
}


class Store(ABC):
    """A backend holding the knowledge base's named graphs.

    ``persistent`` says whether what is written survives a restart; ``supports_sparql``
    whether rdflib can answer SPARQL over :meth:`dataset` directly.
    """

    name: ClassVar[str]
    persistent: ClassVar[bool] = False
    supports_sparql: ClassVar[bool] = True

    @abstractmethod
    def index(self, name: GraphName) -> TripleIndex:
        """The triple index holding the named graph (what the knowledge base reads and
        writes)."""

    @abstractmethod
    def graph(self, name: GraphName) -> Graph:
        """The named graph as an rdflib ``Graph`` over the same index (for SPARQL and
        serialisation)."""

    @classmethod
    def from_settings(cls, settings: Settings) -> Store:
        """A store configured by the server settings (``store_*``); by default the
        backend takes no settings."""
        return cls()

    def union(self) -> Graph:
        """A read-only graph over all named graphs (what SPARQL queries see)."""
        return ReadOnlyGraphAggregate([self.graph(name) for name in GRAPH_NAMES])

    def commit(  # noqa: B027 - a no-op unless persistent
        self,
        graph: GraphName,
        added: list[tuple[Node, Node, Node]],
        removed: list[tuple[GraphName, tuple[Node, Node, Node]]],
    ) -> None:
        """Make one applied batch durable (called under the knowledge base's write lock,
        after the indexes changed and before the write is acknowledged; only when
        ``persistent``). ``added`` went into ``graph``; each removal names its graph.
        Raising makes the knowledge base roll the batch back."""

    def close(self) -> None:  # noqa: B027 - optional hook, a no-op for memory
        """Release what the backend holds (files, connections)."""


class MemoryStore(Store):
    """The embedded default: everything in this process's memory, lost on exit."""

    name = "memory"

    def __init__(self) -> None:
        # One context-unaware index per named graph: no per-triple context bookkeeping.
        self._indexes = {name: TripleIndex(identifier=GRAPH_IRIS[name]) for name in GRAPH_NAMES}
        self._graphs = {
            name: Graph(store=self._indexes[name], identifier=GRAPH_IRIS[name])
            for name in GRAPH_NAMES
        }

    def index(self, name: GraphName) -> TripleIndex:
        return self._indexes[name]

    def graph(self, name: GraphName) -> Graph:
        return self._graphs[name]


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


# The bundled backends register themselves on import.
from artprof_server.kb import disk as _disk  # noqa: E402, F401
