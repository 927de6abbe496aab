"""The knowledge base: TBox, ABox and temporary (plan) knowledge over one store.

Semantics worth knowing:

* Reads see the union of the three graphs. Every read method returns a snapshot
  (a list or frozenset), so a caller may go on iterating while others write.
* All writes go through :meth:`KnowledgeBase.apply` under one lock; a batch is applied
  whole, and no reader sees half of it (readers take the same lock for their snapshot).
* The subclass / subproperty closures are caches, dropped only by a write that adds or
  removes an ``rdfs:subClassOf``, ``rdfs:subPropertyOf`` or ``owl:equivalent*`` triple;
  an ordinary ABox write never re-materialises anything.
* ``rdf:type`` triples are indexed by class, so instance enumeration of a class and its
  subclasses costs one dictionary walk per subclass.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from artprof_server.errors import OntologyLoadError
from artprof_server.kb.store import GRAPH_NAMES, GraphName, MemoryStore, Store
from artprof_server.namespaces import PrefixMap
from rdflib import OWL, RDF, RDFS, Graph, Literal, URIRef
from rdflib.term import Node

Triple = tuple[Node, Node, Node]
Pattern = tuple[Node | None, Node | None, Node | None]

_HIERARCHY_PREDICATES = frozenset(
    {RDFS.subClassOf, RDFS.subPropertyOf, OWL.equivalentClass, OWL.equivalentProperty}
)

RDF_FORMATS_BY_SUFFIX = {
    ".ttl": "turtle",
    ".owl": "xml",
    ".rdf": "xml",
    ".xml": "xml",
    ".nt": "nt",
    ".n3": "n3",
    ".jsonld": "json-ld",
    ".trig": "trig",
}


@dataclass
class Batch:
    """Triples to add and remove, applied together by :meth:`KnowledgeBase.apply`.

    Removals are exact triples; ``remove_from`` None means every graph holding them.
    """

    graph: GraphName = "abox"
    additions: list[Triple] = field(default_factory=list)
    removals: list[Triple] = field(default_factory=list)
    remove_from: GraphName | None = None

    def add(self, s: Node, p: Node, o: Node) -> None:
        self.additions.append((s, p, o))

    def remove(self, s: Node, p: Node, o: Node) -> None:
        self.removals.append((s, p, o))


@dataclass(frozen=True)
class ChangeSummary:
    added: int
    removed: int


class KnowledgeBase:
    """Thread-safe façade over a :class:`Store` with reasoning caches."""

    def __init__(self, store: Store | None = None, prefixes: PrefixMap | None = None) -> None:
        self.store = store if store is not None else MemoryStore()
        self.prefixes = prefixes if prefixes is not None else PrefixMap()
        self.lock = threading.RLock()
        self._graphs = {name: self.store.graph(name) for name in GRAPH_NAMES}
        self._graph_list = list(self._graphs.values())
        self._union = self.store.union()
        self._generation = 0
        self._listeners: list[Callable[[ChangeSummary], None]] = []
        self._subclass_cache: dict[Node, frozenset[Node]] = {}
        self._superclass_cache: dict[Node, frozenset[Node]] = {}
        self._subproperty_cache: dict[Node, frozenset[Node]] = {}
        self._superproperty_cache: dict[Node, frozenset[Node]] = {}
        # class -> individuals typed with it directly (insertion-ordered, no duplicates)
        self._instances: dict[Node, dict[Node, None]] = {}
        self._rebuild_type_index()

    # ------------------------------------------------------------------ reads

    @property
    def generation(self) -> int:
        """A counter bumped by every applied write (cheap change detection for caches)."""
        return self._generation

    def triples(self, s: Node | None, p: Node | None, o: Node | None) -> list[Triple]:
        """All triples matching the pattern (None is a wildcard), as a snapshot; a triple
        held by several graphs is listed once."""
        pattern = (s, p, o)
        with self.lock:
            found: list[Triple] = []
            parts = 0
            for graph in self._graph_list:
                before = len(found)
                found.extend(graph.triples(pattern))
                parts += len(found) > before
            return list(dict.fromkeys(found)) if parts > 1 else found

    def contains(self, s: Node, p: Node, o: Node) -> bool:
        triple = (s, p, o)
        with self.lock:
            return any(triple in graph for graph in self._graph_list)

    def objects(self, s: Node, p: Node) -> list[Node]:
        return [t[2] for t in self.triples(s, p, None)]

    def subjects(self, p: Node, o: Node) -> list[Node]:
        return [t[0] for t in self.triples(None, p, o)]

    def value(self, s: Node, p: Node) -> Node | None:
        """One object of (s, p, ?), or None."""
        with self.lock:
            for graph in self._graph_list:
                for obj in graph.objects(s, p):
                    return obj
        return None

    def graph_triples(self, graph: GraphName) -> list[Triple]:
        with self.lock:
            return list(self._graphs[graph])

    def __len__(self) -> int:
        with self.lock:
            return sum(len(g) for g in self._graphs.values())

    # ------------------------------------------------------------ hierarchies

    def _closure(self, start: Node, edges: Callable[[Node], Iterable[Node]]) -> frozenset[Node]:
        seen = {start}
        frontier = [start]
        while frontier:
            node = frontier.pop()
            for nxt in edges(node):
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append(nxt)
        return frozenset(seen)

    def _cached_closure(
        self,
        cache: dict[Node, frozenset[Node]],
        start: Node,
        forward: URIRef,
        equivalent: URIRef,
        downward: bool,
    ) -> frozenset[Node]:
        found = cache.get(start)
        if found is not None:
            return found

        def edges(node: Node) -> Iterator[Node]:
            if downward:
                yield from self.subjects(forward, node)
            else:
                yield from self.objects(node, forward)
            yield from self.objects(node, equivalent)
            yield from self.subjects(equivalent, node)

        with self.lock:
            found = self._closure(start, edges)
            cache[start] = found
        return found

    def subclasses_of(self, cls: Node) -> frozenset[Node]:
        """``cls`` and every class below it (reflexive, transitive, with equivalences)."""
        return self._cached_closure(
            self._subclass_cache, cls, RDFS.subClassOf, OWL.equivalentClass, True
        )

    def superclasses_of(self, cls: Node) -> frozenset[Node]:
        """``cls`` and every class above it (reflexive, transitive, with equivalences)."""
        return self._cached_closure(
            self._superclass_cache, cls, RDFS.subClassOf, OWL.equivalentClass, False
        )

    def subproperties_of(self, prop: Node) -> frozenset[Node]:
        return self._cached_closure(
            self._subproperty_cache, prop, RDFS.subPropertyOf, OWL.equivalentProperty, True
        )

    def superproperties_of(self, prop: Node) -> frozenset[Node]:
        return self._cached_closure(
            self._superproperty_cache, prop, RDFS.subPropertyOf, OWL.equivalentProperty, False
        )

    def is_subclass_of(self, sub: Node, sup: Node) -> bool:
        return sup in self.superclasses_of(sub)

    def direct_types(self, individual: Node) -> list[Node]:
        return self.objects(individual, RDF.type)

    def types_of(self, individual: Node) -> frozenset[Node]:
        """Every class the individual belongs to: its types and all their superclasses."""
        found: set[Node] = set()
        for cls in self.direct_types(individual):
            found |= self.superclasses_of(cls)
        return frozenset(found)

    def individuals_of(self, cls: Node) -> list[Node]:
        """Individuals of ``cls`` or any subclass of it (``rdfs_individual_of/2``)."""
        subclasses = self.subclasses_of(cls)
        with self.lock:
            if len(subclasses) == 1:
                return list(self._instances.get(cls, ()))
            seen: dict[Node, None] = {}
            for sub in subclasses:
                members = self._instances.get(sub)
                if members:
                    seen.update(members)
            return list(seen)

    def is_individual_of(self, individual: Node, cls: Node) -> bool:
        subclasses = self.subclasses_of(cls)
        with self.lock:
            return any(individual in self._instances.get(c, ()) for c in subclasses)

    # ----------------------------------------------------------------- writes

    def add_listener(self, listener: Callable[[ChangeSummary], None]) -> None:
        """Call ``listener`` after every applied write (under the write lock)."""
        self._listeners.append(listener)

    def apply(self, batch: Batch) -> ChangeSummary:
        """Apply a validated batch atomically: removals first, then additions."""
        with self.lock:
            target = self._graphs[batch.graph]
            removed = 0
            touched_hierarchy = False
            for triple in batch.removals:
                graphs = (
                    [self._graphs[batch.remove_from]]
                    if batch.remove_from is not None
                    else list(self._graphs.values())
                )
                hit = False
                for graph in graphs:
                    if triple in graph:
                        graph.remove(triple)
                        hit = True
                if hit:
                    removed += 1
                    touched_hierarchy |= triple[1] in _HIERARCHY_PREDICATES
                    if triple[1] == RDF.type and not self.contains(*triple):
                        members = self._instances.get(triple[2])
                        if members is not None:
                            members.pop(triple[0], None)
            added = 0
            for triple in batch.additions:
                if triple in target:
                    continue
                target.add(triple)
                added += 1
                touched_hierarchy |= triple[1] in _HIERARCHY_PREDICATES
                if triple[1] == RDF.type:
                    self._instances.setdefault(triple[2], {})[triple[0]] = None
            if touched_hierarchy:
                self._drop_hierarchy_caches()
            if added or removed:
                self._generation += 1
            summary = ChangeSummary(added=added, removed=removed)
            for listener in self._listeners:
                listener(summary)
            return summary

    @contextmanager
    def transaction(self, graph: GraphName = "abox") -> Iterator[Batch]:
        """Collect changes in a :class:`Batch`; applied at the end of the block, or not at
        all when the block raises."""
        batch = Batch(graph=graph)
        yield batch
        self.apply(batch)

    def add(self, triples: Iterable[Triple], graph: GraphName = "abox") -> ChangeSummary:
        return self.apply(Batch(graph=graph, additions=list(triples)))

    def remove(self, triples: Iterable[Triple], graph: GraphName | None = None) -> ChangeSummary:
        return self.apply(Batch(removals=list(triples), remove_from=graph))

    def remove_matching(self, pattern: Pattern, graph: GraphName | None = None) -> ChangeSummary:
        """Remove every triple matching a pattern (None is a wildcard)."""
        with self.lock:
            return self.remove(self.triples(*pattern), graph=graph)

    def clear(self, graph: GraphName) -> ChangeSummary:
        with self.lock:
            return self.remove(self.graph_triples(graph), graph=graph)

    # ------------------------------------------------------------ ontologies

    def parse(self, data: str | bytes, rdf_format: str, source: str = "<data>") -> Graph:
        """Parse RDF text into a fresh graph, raising OntologyLoadError with the parser's
        message; nothing is added to the knowledge base."""
        parsed = Graph()
        try:
            parsed.parse(data=data, format=rdf_format)
        except Exception as exc:  # rdflib raises many unrelated types for bad input
            raise OntologyLoadError(
                f"cannot parse {source} as {rdf_format}: {exc}", source=source, format=rdf_format
            ) from exc
        return parsed

    def load(
        self, data: str | bytes, rdf_format: str, source: str = "<data>", graph: GraphName = "tbox"
    ) -> ChangeSummary:
        """Parse and add a whole RDF document, or nothing of it."""
        parsed = self.parse(data, rdf_format, source)
        for prefix, namespace in parsed.namespaces():
            if prefix and self.prefixes.get(prefix) is None:
                self.prefixes.register(prefix, str(namespace))
        return self.add(parsed, graph=graph)

    def load_file(self, path: Path, graph: GraphName = "tbox") -> ChangeSummary:
        """Load an RDF file, its format chosen by suffix; a ``.owl`` file may be RDF/XML or
        Turtle (sniffed: XML starts with ``<``)."""
        rdf_format = RDF_FORMATS_BY_SUFFIX.get(path.suffix.lower())
        if rdf_format is None:
            raise OntologyLoadError(
                f"unknown ontology file type {path.suffix!r} for {path}", source=str(path)
            )
        data = path.read_bytes()
        if path.suffix.lower() == ".owl" and not data.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(
            b"<"
        ):
            rdf_format = "turtle"
        return self.load(data, rdf_format, source=str(path), graph=graph)

    # ---------------------------------------------------------------- SPARQL

    def sparql(self, query: str):  # -> rdflib.query.Result
        """Evaluate a SPARQL 1.1 query over the union graph; results are materialised
        under the lock so the caller can serialise them at leisure."""
        from rdflib.plugins.sparql import prepareQuery

        parsed = prepareQuery(query, initNs=dict(self.prefixes.items()))
        with self.lock:
            result = self._union.query(parsed)
            if result.type in ("SELECT",):
                result.bindings = list(result.bindings)
            elif result.type in ("CONSTRUCT", "DESCRIBE"):
                graph = Graph()
                for triple in result.graph or ():
                    graph.add(triple)
                result.graph = graph
            return result

    # ---------------------------------------------------------------- helpers

    def _drop_hierarchy_caches(self) -> None:
        self._subclass_cache.clear()
        self._superclass_cache.clear()
        self._subproperty_cache.clear()
        self._superproperty_cache.clear()

    def _rebuild_type_index(self) -> None:
        with self.lock:
            self._instances.clear()
            for s, _, o in self.triples(None, RDF.type, None):
                self._instances.setdefault(o, {})[s] = None


def literal_value(node: Node) -> object:
    """The Python value of a literal node (its lexical form when rdflib has no mapping)."""
    if isinstance(node, Literal):
        value = node.toPython()
        return value if not isinstance(value, Literal) else str(node)
    return node
