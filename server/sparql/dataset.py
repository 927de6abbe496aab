"""The RDF dataset SPARQL sees: a live, read-through view of the knowledge base's graphs.

:class:`DatasetView` is an rdflib ``Store`` (context- and graph-aware) that answers
every lookup from the knowledge base's own :class:`~artprof_server.kb.index.TripleIndex`
objects, so nothing is copied:

* the **default graph** is the set union of the selected graphs — all of them unless
  ``FROM`` / ``default-graph-uri`` name some — with a triple held by several graphs seen
  once (``COUNT``, ``DISTINCT`` and property paths count it once);
* each graph is a **named graph** under its IRI (``urn:artprof:graph:tbox`` ... and the
  IRIs of client graphs), restricted by ``FROM NAMED`` / ``named-graph-uri`` when given.
  A name that is not one of the server's graphs is an empty graph: nothing is ever
  fetched or read from a file.

For SPARQL Update a view carries :class:`PendingChanges`: reads see the knowledge base
with the request's earlier operations applied, writes are collected there and become
one :class:`~artprof_server.kb.Batch` at the end (all or nothing). Writes to the
default graph go to ``abox``, where every write without a graph goes.
"""

from __future__ import annotations

from collections.abc import Generator, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from rdflib import Dataset, Graph, URIRef
from rdflib.graph import DATASET_DEFAULT_GRAPH_ID
from rdflib.store import Store as RdflibStore
from rdflib.term import Node

from artprof_server.kb import Batch
from artprof_server.kb.store import GraphName, graph_iri, graph_name
from artprof_server.sparql import limits

if TYPE_CHECKING:
    from artprof_server.kb import KnowledgeBase

Triple = tuple[Node, Node, Node]
Pattern = tuple[Node | None, Node | None, Node | None]

WRITE_DEFAULT: GraphName = "abox"  # where a write to the default graph goes


def _matches(triple: Triple, pattern: Pattern) -> bool:
    return all(want is None or want == have for want, have in zip(pattern, triple, strict=True))


@dataclass
class PendingChanges:
    """What one update request has done so far, per graph, over the knowledge base."""

    kb: KnowledgeBase
    added: dict[GraphName, dict[Triple, None]] = field(default_factory=dict)
    removed: dict[GraphName, set[Triple]] = field(default_factory=dict)
    created: list[GraphName] = field(default_factory=list)
    dropped: list[GraphName] = field(default_factory=list)

    def exists(self, name: GraphName) -> bool:
        if name in self.created:
            return True
        return self.kb.has_graph(name) and name not in self.dropped

    def graph_names(self) -> list[GraphName]:
        names = [n for n in self.kb.graph_names() if n not in self.dropped]
        return names + [n for n in self.created if n not in names]

    def match(self, name: GraphName, pattern: Pattern) -> list[Triple]:
        removed = self.removed.get(name)
        found = [] if name in self.created else self.kb.triples_in([name], *pattern)
        if removed:
            found = [t for t in found if t not in removed]
        added = self.added.get(name)
        if added:
            found += [t for t in added if _matches(t, pattern)]
        return found

    def create(self, name: GraphName) -> None:
        if name in self.dropped:
            self.dropped.remove(name)  # dropped earlier in the request: it is empty now
        elif not self.exists(name):
            self.created.append(name)

    def add(self, name: GraphName, triple: Triple) -> None:
        self.create(name)
        removed = self.removed.get(name)
        if removed and triple in removed:
            removed.discard(triple)
            return
        if name in self.created or not self.kb.triples_in([name], *triple):
            self.added.setdefault(name, {})[triple] = None

    def remove(self, name: GraphName, triple: Triple) -> None:
        added = self.added.get(name)
        if added and triple in added:
            del added[triple]
        elif name not in self.created and self.kb.triples_in([name], *triple):
            self.removed.setdefault(name, set()).add(triple)

    def drop(self, name: GraphName) -> None:
        for triple in self.match(name, (None, None, None)):
            self.remove(name, triple)
        if name in self.created:
            self.created.remove(name)
            self.added.pop(name, None)
        elif self.kb.has_graph(name) and name not in self.dropped:
            self.dropped.append(name)

    def to_batch(self) -> Batch:
        """The request's net effect as one knowledge-base batch."""
        builtin_dropped = [n for n in self.dropped if n in ("tbox", "abox", "plans")]
        return Batch(
            graph_additions=[(n, t) for n, triples in self.added.items() for t in triples],
            graph_removals=[(n, t) for n, triples in self.removed.items() for t in triples],
            create_graphs=[n for n in self.created if not self.kb.has_graph(n)],
            drop_graphs=[n for n in self.dropped if n not in builtin_dropped],
        )


class DatasetView(RdflibStore):
    """One request's dataset over a knowledge base (see the module docstring)."""

    context_aware = True
    graph_aware = True
    formula_aware = False
    transaction_aware = False

    def __init__(
        self,
        kb: KnowledgeBase,
        *,
        default_graphs: Sequence[GraphName] | None = None,
        named_graphs: Sequence[GraphName] | None = None,
        pending: PendingChanges | None = None,
    ) -> None:
        super().__init__()
        self.kb = kb
        self.default_graphs = None if default_graphs is None else list(default_graphs)
        self.named_graphs = None if named_graphs is None else list(named_graphs)
        self.pending = pending

    # ------------------------------------------------------------ what exists

    def _all_graphs(self) -> list[GraphName]:
        if self.pending is not None:
            return self.pending.graph_names()
        return self.kb.graph_names()

    def _named(self) -> list[GraphName]:
        existing = self._all_graphs()
        if self.named_graphs is None:
            return existing
        return [n for n in self.named_graphs if n in existing]

    def exists(self, name: GraphName) -> bool:
        return name in self._all_graphs()

    def _graphs_of(self, context: Any) -> list[GraphName]:
        """The graphs a context stands for: the default graph's selection, or one named
        graph (none when it is not in the dataset)."""
        identifier = getattr(context, "identifier", context)
        if identifier is None or identifier == DATASET_DEFAULT_GRAPH_ID:
            return self._all_graphs() if self.default_graphs is None else self.default_graphs
        name = graph_name(identifier)
        return [name] if name in self._named() else []

    def _write_graph(self, context: Any) -> GraphName:
        identifier = getattr(context, "identifier", context)
        if identifier is None or identifier == DATASET_DEFAULT_GRAPH_ID:
            return WRITE_DEFAULT
        return graph_name(identifier)

    # ------------------------------------------------------------------ reads

    def match(self, graphs: Iterable[GraphName], pattern: Pattern) -> list[Triple]:
        """Triples matching the pattern in the merge of ``graphs``, each once."""
        limits.check()
        if self.pending is None:
            return self.kb.triples_in(graphs, *pattern)
        found: dict[Triple, None] = {}
        for name in graphs:
            found.update(dict.fromkeys(self.pending.match(name, pattern)))
        return list(found)

    def triples(
        self, triple_pattern: Pattern, context: Any = None
    ) -> Iterator[tuple[Triple, Iterator[Any]]]:
        for triple in self.match(self._graphs_of(context), triple_pattern):
            yield triple, iter(())

    def __len__(self, context: Any = None) -> int:
        return len(self.match(self._graphs_of(context), (None, None, None)))

    def contexts(self, triple: Any = None) -> Generator[Graph, None, None]:
        for name in self._named():
            if triple is None or self.match([name], triple):
                yield Graph(store=self, identifier=graph_iri(name))

    # ----------------------------------------------------------------- writes

    def _changes(self) -> PendingChanges:
        if self.pending is None:
            raise TypeError("this dataset view is read-only")
        return self.pending

    def add(self, triple: Triple, context: Any, quoted: bool = False) -> None:
        self._changes().add(self._write_graph(context), triple)

    def addN(self, quads: Iterable[tuple[Node, Node, Node, Any]]) -> None:
        for s, p, o, context in quads:
            self.add((s, p, o), context)

    def remove(self, triple: Pattern, context: Any = None) -> None:
        changes = self._changes()
        graphs = self._all_graphs() if context is None else [self._write_graph(context)]
        for name in graphs:
            for found in changes.match(name, triple):
                changes.remove(name, found)

    def add_graph(self, graph: Graph) -> None:
        if graph.identifier == DATASET_DEFAULT_GRAPH_ID:
            return  # rdflib's Dataset "adds" its default graph whenever it lists graphs
        self._changes().create(self._write_graph(graph))

    def remove_graph(self, graph: Graph) -> None:
        self._changes().drop(self._write_graph(graph))

    # ------------------------------------------------------------- namespaces

    def bind(self, prefix: str, namespace: URIRef, override: bool = True) -> None:
        pass  # prefixes belong to the knowledge base, not to one request's view

    def namespace(self, prefix: str) -> URIRef | None:
        value = self.kb.prefixes.get(prefix)
        return URIRef(value) if value is not None else None

    def prefix(self, namespace: URIRef) -> str | None:
        for prefix, value in self.kb.prefixes.items():
            if str(value) == str(namespace):
                return prefix
        return None

    def namespaces(self) -> Iterator[tuple[str, URIRef]]:
        for prefix, value in list(self.kb.prefixes.items()):
            yield prefix, URIRef(str(value))


class _ViewDataset(Dataset):
    """rdflib's evaluator reads ``Dataset.default_context`` and ``contexts()``, which
    rdflib 7 deprecates with a warning on every call: answer them without one (the
    contexts are the named graphs; SPARQL's default graph is not one of them)."""

    # rdflib's attribute is settable; this view's default graph is fixed on purpose
    @property  # type: ignore[misc]
    def default_context(self) -> Graph:
        return self._default_context

    def contexts(self, triple: Any = None) -> Iterator[Graph]:  # type: ignore[override]
        yield from self.store.contexts(triple)


def dataset_of(view: DatasetView) -> Dataset:
    """An rdflib ``Dataset`` over a view (what rdflib's evaluator walks)."""
    return _ViewDataset(store=view)
