"""The knowledge base: TBox, ABox and temporary (plan) knowledge over one store.

Semantics worth knowing:

* Reads see the union of all graphs (the three built-in ones and client graphs).
  Every read method returns a snapshot (a list or frozenset), so a caller may go on
  iterating while others write.
* All writes go through :meth:`KnowledgeBase.apply` under one lock; a batch is applied
  whole, and no reader sees half of it (readers take the same lock for their snapshot).
* The subclass / subproperty closures are caches, dropped only by a write that adds or
  removes an ``rdfs:subClassOf``, ``rdfs:subPropertyOf`` or ``owl:equivalent*`` triple;
  an ordinary ABox write never re-materialises anything.
* ``rdf:type`` triples are indexed by class, so instance enumeration of a class and its
  subclasses costs one dictionary walk per subclass.
* Two change counters: :attr:`~KnowledgeBase.generation` moves with every write;
  :attr:`~KnowledgeBase.schema_generation` only with writes that can change
  schema-level derived data (class features, operators, model parameters). A write is
  a schema change unless its predicate was marked volatile (:meth:`mark_volatile`:
  what perception and the robot report all the time) — and an ``rdf:type`` triple is one
  only when its class is watched (:meth:`watch_types`, e.g. operators' ``Algorithm``)
  or a meta-class such as ``owl:Class``. TBox writes always are.
* :meth:`~KnowledgeBase.generation_excluding` moves only with writes that changed a
  graph other than the one named (perception's optimistic check ignores the planner's
  writes to the plans graph).
* :meth:`~KnowledgeBase.atomic` makes several batches one: one store transaction (one
  log row), all applied or none (a plan step's ingest, effects and decision).
* Change listeners (:meth:`add_listener`) see every applied batch as a
  :class:`ChangeSummary` with the triples it really added and removed. Every change of
  the knowledge — HTTP writes, perception, plans, rules' ``rdf_assert``, expiries, and
  batches replayed from a shared log — goes through :meth:`apply`, the one hook.
* Read recording (:meth:`recording_reads`): while a thread records, every read it makes
  notes its triple pattern, so live subscriptions know which writes can affect a goal.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from itertools import groupby
from operator import itemgetter
from pathlib import Path
from threading import get_ident

from rdflib import OWL, RDF, RDFS, Graph, URIRef
from rdflib.term import Node

from artprof_server.access import Role, acting_allows, demand
from artprof_server.errors import (
    InvalidInput,
    InvalidTerm,
    NotFound,
    StoreError,
)
from artprof_server.kb.batches import (
    AtomicWrite,
    Batch,
    ChangeListener,
    ChangeSummary,
    RecordHook,
    Triple,
    check_graphs,
    touches_tbox,
)
from artprof_server.kb.documents import (
    RDF_FORMATS_BY_SUFFIX,
    document_triples,
    parse_document,
    read_rdf_file,
    refuse_unsafe_document,
)
from artprof_server.kb.group_commit import GroupCommit
from artprof_server.kb.index import TripleIndex
from artprof_server.kb.nodes import is_non_finite, literal_value
from artprof_server.kb.store import GraphName, MemoryStore, Store
from artprof_server.namespaces import PrefixMap

# Defined in kb/batches.py and kb/documents.py; importers of this module keep using them.
__all__ = [
    "RDF_FORMATS_BY_SUFFIX",
    "RDF_TYPE",
    "AtomicWrite",
    "Batch",
    "ChangeListener",
    "ChangeSummary",
    "KnowledgeBase",
    "Pattern",
    "Triple",
    "literal_value",
    "refuse_unsafe_document",
]

Pattern = tuple[Node | None, Node | None, Node | None]

# rdflib builds a new URIRef on every ``RDF.type`` attribute access: look it up once.
RDF_TYPE = RDF.type
# ``p in _IS_RDF_TYPE`` rather than ``p == RDF_TYPE`` on the per-triple paths: rdflib's
# ``__eq__`` is Python code run on every comparison, a set lookup compares hashes (C) and
# calls it only when they match; a batch of 1,000 triples made ~4,000 such calls.
_IS_RDF_TYPE = frozenset({RDF_TYPE})

_META_CLASSES = frozenset(
    {
        OWL.Class,
        RDFS.Class,
        OWL.ObjectProperty,
        OWL.DatatypeProperty,
        OWL.AnnotationProperty,
        RDF.Property,
        OWL.Restriction,
    }
)

_HIERARCHY_PREDICATES = frozenset(
    {RDFS.subClassOf, RDFS.subPropertyOf, OWL.equivalentClass, OWL.equivalentProperty}
)


class KnowledgeBase:
    """Thread-safe façade over a :class:`Store` with reasoning caches."""

    def __init__(self, store: Store | None = None, prefixes: PrefixMap | None = None) -> None:
        self.store = store if store is not None else MemoryStore()
        self.prefixes = prefixes if prefixes is not None else PrefixMap()
        self.lock = threading.RLock()
        self._indexes = {name: self.store.index(name) for name in self.store.graph_names()}
        self._index_list = list(self._indexes.values())
        for index in self._index_list:
            index.lock = self.lock  # rdflib's reads (serialisation) take it per lookup
        self._generation = 0
        self._schema_generation = 0
        # graph -> a counter moved by every write that changed another graph
        self._generation_excluding: dict[GraphName, int] = {}
        self._atomic: AtomicWrite | None = None
        self._group_commit = GroupCommit(self)
        self._volatile: set[Node] = set()
        self._watched_types: set[Node] = set()
        self._listeners: list[ChangeListener] = []
        self._batch_hooks: list[Callable[[Batch], None]] = []
        self._record_hooks: list[RecordHook] = []
        self._taken_back_hooks: list[Callable[[], None]] = []
        # thread id -> the patterns its reads matched, while it records (recording_reads)
        self._recorders: dict[int, set[Pattern]] = {}
        self._subclass_cache: dict[Node, tuple[frozenset[Node], tuple[Node, ...]]] = {}
        self._superclass_cache: dict[Node, tuple[frozenset[Node], tuple[Node, ...]]] = {}
        self._subproperty_cache: dict[Node, tuple[frozenset[Node], tuple[Node, ...]]] = {}
        self._superproperty_cache: dict[Node, tuple[frozenset[Node], tuple[Node, ...]]] = {}
        # class -> individuals typed with it directly (insertion-ordered, no duplicates)
        self._instances: dict[Node, dict[Node, None]] = {}
        self._rebuild_type_index()
        self.store.attach(self)

    # ------------------------------------------------------------------ reads

    @property
    def generation(self) -> int:
        """A counter bumped by every applied write (cheap change detection for caches)."""
        return self._generation

    def generation_excluding(self, graph: GraphName) -> int:
        """A counter moved by every write that changed a graph other than ``graph``
        (writes confined to ``graph`` leave it); compare it for equality only."""
        with self.lock:
            return self._generation_excluding.setdefault(graph, 0)

    @property
    def schema_generation(self) -> int:
        """A counter bumped only by writes that can change schema-level derived data
        (see the module docstring)."""
        return self._schema_generation

    def mark_volatile(self, predicates: Iterable[Node]) -> None:
        """Declare predicates whose writes never change schema-level derived data (object
        poses, sizes, timestamps, robot state ...)."""
        with self.lock:
            self._volatile.update(predicates)

    def watch_types(self, classes: Iterable[Node]) -> None:
        """Declare classes whose membership is schema-level: typing something with one
        of them (or a subclass) moves :attr:`schema_generation`."""
        with self.lock:
            self._watched_types.update(classes)

    def _judge(self, triples: list[Triple]) -> tuple[bool, bool, list[Triple]]:
        """What a batch's added (or removed) triples change: (schema-level data, the class
        or property hierarchy, and the ``rdf:type`` triples among them), judged once per
        predicate and class that occurs."""
        predicates = {p for _, p, _ in triples}
        if not predicates.isdisjoint(_HIERARCHY_PREDICATES):
            typed = [t for t in triples if t[1] in _IS_RDF_TYPE]
            return True, True, typed
        if predicates.isdisjoint(_IS_RDF_TYPE):
            return not predicates <= self._volatile, False, []
        typed = [t for t in triples if t[1] in _IS_RDF_TYPE]
        schema = not (predicates - _IS_RDF_TYPE) <= self._volatile or any(
            self._is_schema_change(RDF_TYPE, o) for o in {o for _, _, o in typed}
        )
        return schema, False, typed

    def _is_schema_change(self, p: Node, o: Node) -> bool:
        if p in _IS_RDF_TYPE:
            if o in _META_CLASSES:
                return True
            watched = self._watched_types
            return bool(watched) and not watched.isdisjoint(self.superclasses_of(o))
        return p not in self._volatile

    @contextmanager
    def recording_reads(self) -> Iterator[set[Pattern]]:
        """Record the triple pattern of every read the calling thread makes inside the
        block (``None`` a wildcard): what the reads' answers depend on. Caches built on
        :attr:`generation` must not serve a recording thread (:meth:`is_recording`)."""
        patterns: set[Pattern] = set()
        thread = get_ident()
        self._recorders[thread] = patterns
        try:
            yield patterns
        finally:
            del self._recorders[thread]

    def is_recording(self) -> bool:
        """True while the calling thread records its reads."""
        return bool(self._recorders) and get_ident() in self._recorders

    def _record(self, s: Node | None, p: Node | None, o: Node | None) -> None:
        patterns = self._recorders.get(get_ident())
        if patterns is not None:
            patterns.add((s, p, o))

    def triples(self, s: Node | None, p: Node | None, o: Node | None) -> list[Triple]:
        """All triples matching the pattern (None is a wildcard), as a snapshot; a triple
        held by several graphs is listed once."""
        if self._recorders:
            self._record(s, p, o)
        with self.lock:
            found: list[Triple] = []
            parts = 0
            for index in self._index_list:
                matched = index.match(s, p, o)
                if matched:
                    found = matched if not found else found + matched
                    parts += 1
            return list(dict.fromkeys(found)) if parts > 1 else found

    def triples_of_properties(
        self, s: Node | None, properties: Iterable[Node], o: Node | None
    ) -> list[Triple]:
        """The triples matching ``(s, P, o)`` for each ``P`` of ``properties``, in the order
        they were added (semweb's rdf_has/3 over a property's subproperty cloud)."""
        found = [t for prop in properties for t in self.triples(s, prop, o)]
        with self.lock:
            found.sort(key=self._added_at)
        return found

    def _added_at(self, triple: Triple) -> int:
        for index in self._index_list:
            when = index.added_at(triple)
            if when is not None:
                return when
        return -1  # removed since it was read: anywhere will do

    def contains(self, s: Node, p: Node, o: Node) -> bool:
        if self._recorders:
            self._record(s, p, o)
        with self.lock:
            return any(index.has(s, p, o) for index in self._index_list)

    def mentions(self, node: Node, graph: GraphName | None = None) -> bool:
        """True when a triple of ``graph`` (of some graph: None) has ``node`` as
        subject, predicate or object."""
        if self._recorders:
            self._record(None, None, None)
        with self.lock:
            if graph is not None:
                return self._index(graph).mentions(node)
            return any(index.mentions(node) for index in self._index_list)

    def mentioned_nodes(self) -> list[Node]:
        """Every node a triple of some graph mentions, once each."""
        if self._recorders:
            self._record(None, None, None)
        with self.lock:
            return list(dict.fromkeys(n for index in self._index_list for n in index.nodes()))

    def objects(self, s: Node, p: Node) -> list[Node]:
        if self._recorders:
            self._record(s, p, None)
        with self.lock:
            found = [o for index in self._index_list for o in index.objects_of(s, p)]
        return list(dict.fromkeys(found)) if len(found) > 1 else found

    def subjects(self, p: Node, o: Node) -> list[Node]:
        if self._recorders:
            self._record(None, p, o)
        with self.lock:
            found = [s for index in self._index_list for s in index.subjects_of(p, o)]
        return list(dict.fromkeys(found)) if len(found) > 1 else found

    def value(self, s: Node, p: Node | None) -> Node | None:
        """One object of (s, p, ?), or None; ``p`` None matches any predicate."""
        if self._recorders:
            self._record(s, p, None)
        with self.lock:
            for index in self._index_list:
                if p is None:
                    matched = index.match(s, None, None)
                    if matched:
                        return matched[0][2]
                else:
                    found = index.objects_of(s, p)
                    if found:
                        return found[0]
        return None

    def graph_triples(self, graph: GraphName) -> list[Triple]:
        if self._recorders:
            self._record(None, None, None)
        with self.lock:
            return self._index(graph).match(None, None, None)

    def graph_names(self) -> list[GraphName]:
        """Every graph: the built-in ones, then client graphs in creation order."""
        with self.lock:
            return list(self._indexes)

    def has_graph(self, graph: GraphName) -> bool:
        return graph in self._indexes

    def graph_size(self, graph: GraphName) -> int:
        if self._recorders:
            self._record(None, None, None)
        with self.lock:
            return len(self._index(graph))

    def triples_in(
        self, graphs: Iterable[GraphName], s: Node | None, p: Node | None, o: Node | None
    ) -> list[Triple]:
        """Triples matching the pattern in the merge of some graphs (unknown names are
        empty graphs); a triple held by several of them is listed once."""
        if self._recorders:
            self._record(s, p, o)
        with self.lock:
            found: list[Triple] = []
            parts = 0
            for graph in graphs:
                index = self._indexes.get(graph)
                matched = index.match(s, p, o) if index is not None else None
                if matched:
                    found = matched if not found else found + matched
                    parts += 1
            return list(dict.fromkeys(found)) if parts > 1 else found

    def _index(self, graph: GraphName) -> TripleIndex:
        try:
            return self._indexes[graph]
        except KeyError:
            raise NotFound(f"no graph named <{graph}>", graph=graph) from None

    def __len__(self) -> int:
        if self._recorders:
            self._record(None, None, None)
        with self.lock:
            return sum(len(index) for index in self._index_list)

    # ------------------------------------------------------------ hierarchies

    def _closure(self, start: Node, edges: Callable[[Node], Iterable[Node]]) -> tuple[Node, ...]:
        # breadth-first, edges in insertion order: the order semweb's rdfs walks report
        seen = {start: None}
        frontier = [start]
        while frontier:
            nxt_frontier = []
            for node in frontier:
                for nxt in edges(node):
                    if nxt not in seen:
                        seen[nxt] = None
                        nxt_frontier.append(nxt)
            frontier = nxt_frontier
        return tuple(seen)

    def _cached_closure(
        self,
        cache: dict[Node, tuple[frozenset[Node], tuple[Node, ...]]],
        start: Node,
        forward: URIRef,
        equivalent: URIRef,
        downward: bool,
    ) -> tuple[frozenset[Node], tuple[Node, ...]]:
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
            ordered = self._closure(start, edges)
            found = cache[start] = (frozenset(ordered), ordered)
        return found

    def ordered_closure(self, node: Node, relation: str) -> tuple[Node, ...]:
        """``node`` and what lies below (``relation`` "subclasses", "subproperties") or
        above it ("superclasses", "superproperties"), breadth-first, each level in
        insertion order (semweb's order for ``rdfs_subclass_of/2`` and friends)."""
        cache, forward, equivalent, downward = {
            "subclasses": (self._subclass_cache, RDFS.subClassOf, OWL.equivalentClass, True),
            "superclasses": (self._superclass_cache, RDFS.subClassOf, OWL.equivalentClass, False),
            "subproperties": (
                self._subproperty_cache,
                RDFS.subPropertyOf,
                OWL.equivalentProperty,
                True,
            ),
            "superproperties": (
                self._superproperty_cache,
                RDFS.subPropertyOf,
                OWL.equivalentProperty,
                False,
            ),
        }[relation]
        return self._cached_closure(cache, node, forward, equivalent, downward)[1]

    def subclasses_of(self, cls: Node) -> frozenset[Node]:
        """``cls`` and every class below it (reflexive, transitive, with equivalences)."""
        return self._cached_closure(
            self._subclass_cache, cls, RDFS.subClassOf, OWL.equivalentClass, True
        )[0]

    def superclasses_of(self, cls: Node) -> frozenset[Node]:
        """``cls`` and every class above it (reflexive, transitive, with equivalences)."""
        return self._cached_closure(
            self._superclass_cache, cls, RDFS.subClassOf, OWL.equivalentClass, False
        )[0]

    def subproperties_of(self, prop: Node) -> frozenset[Node]:
        return self._cached_closure(
            self._subproperty_cache, prop, RDFS.subPropertyOf, OWL.equivalentProperty, True
        )[0]

    def superproperties_of(self, prop: Node) -> frozenset[Node]:
        return self._cached_closure(
            self._superproperty_cache, prop, RDFS.subPropertyOf, OWL.equivalentProperty, False
        )[0]

    def is_subclass_of(self, sub: Node, sup: Node) -> bool:
        return sup in self.superclasses_of(sub)

    def direct_types(self, individual: Node) -> list[Node]:
        return self.objects(individual, RDF_TYPE)

    def types_of(self, individual: Node) -> frozenset[Node]:
        """Every class the individual belongs to: its types and all their superclasses."""
        found: set[Node] = set()
        for cls in self.direct_types(individual):
            found |= self.superclasses_of(cls)
        return frozenset(found)

    def individuals_of(self, cls: Node) -> list[Node]:
        """Individuals of ``cls`` or any subclass of it (``rdfs_individual_of/2``)."""
        subclasses = self.subclasses_of(cls)
        if self._recorders:
            for sub in subclasses:
                self._record(None, RDF_TYPE, sub)
        with self.lock:
            if len(subclasses) == 1:
                return list(self._instances.get(cls, ()))
            seen: dict[Node, None] = {}
            for sub in self.ordered_closure(cls, "subclasses"):
                members = self._instances.get(sub)
                if members:
                    seen.update(members)
            return list(seen)

    def is_individual_of(self, individual: Node, cls: Node) -> bool:
        subclasses = self.subclasses_of(cls)
        if self._recorders:
            self._record(individual, RDF_TYPE, None)
        with self.lock:
            return any(individual in self._instances.get(c, ()) for c in subclasses)

    # ----------------------------------------------------------------- writes

    def add_listener(self, listener: ChangeListener) -> None:
        """Call ``listener`` after every applied write that changed something, under the
        write lock (so listeners see batches in the order they were applied); it must be
        quick and must not write."""
        self._listeners.append(listener)

    def remove_listener(self, listener: ChangeListener) -> None:
        with self.lock:
            self._listeners.remove(listener)

    def add_batch_hook(self, hook: Callable[[Batch], None]) -> None:
        """Call ``hook`` with every batch applied, whether or not it changed anything
        (under the write lock, after the change): lifespans refresh the expiry of a
        triple asserted again."""
        self._batch_hooks.append(hook)

    def add_record_hook(
        self,
        hook: RecordHook,
        taken_back: Callable[[], None] | None = None,
    ) -> None:
        """Call ``hook`` with every batch, the (graph, triples) it really removed and the
        nodes its removals left a graph without (under the write lock, after its change
        and before the store commits it); what it returns is committed with the batch
        (the lifespans' schedule changes), on a persistent store.
        ``taken_back`` is called when the batches it saw are taken back: the last one
        (its commit failed), or those of the atomic section this thread is in."""
        self._record_hooks.append(hook)
        if taken_back is not None:
            self._taken_back_hooks.append(taken_back)

    @property
    def section(self) -> AtomicWrite | None:
        """The atomic section this thread is inside, if any (its batches may still be
        taken back together)."""
        atomic = self._atomic
        return atomic if atomic is not None and atomic.thread == get_ident() else None

    def apply(self, batch: Batch, *, record: bool = True) -> ChangeSummary:
        """Apply a batch atomically: graphs created, removals, additions, graphs dropped.

        Every graph a change names must exist (or be created by the same batch), else
        :class:`NotFound` and nothing changes. On a persistent store the effective
        changes are committed to it before this returns (so what the caller
        acknowledges survives a crash); when that commit fails, the in-memory change is
        rolled back and :class:`StoreError` raised. The store's write transaction is
        opened first (:meth:`Store.begin_write`: a shared log applies what other
        replicas wrote before this batch is computed). ``record=False`` applies a batch
        the store already holds (replication: checked on the replica that wrote it).
        """
        if not (record and self.store.persistent):
            return self._apply(batch, record=record)
        atomic = self._atomic
        if atomic is not None and atomic.thread == get_ident():
            with self.lock:
                return self._apply(batch, record=True)  # the section's transaction
        if self.store.groups_commits and not batch.drop_graphs:
            self._check_write(batch)  # in the writer's thread: the role is the writer's
            return self._group_commit.submit(batch)
        with self.lock:
            self.store.begin_write()
            try:
                return self._apply(batch, record=True)
            finally:
                self.store.abort_write()  # a no-op once the batch was committed

    def _check_write(self, batch: Batch) -> None:
        """Refuse a write the caller may not make, or a non-finite number, before
        anything changes."""
        demand(Role.WRITE, "changing the knowledge base")
        if not acting_allows(Role.ADMIN) and touches_tbox(batch, self._indexes["tbox"]):
            # the TBox is the ontology: changing it needs admin, whichever way it comes
            demand(Role.ADMIN, "changing the TBox (the ontology)")
        added = [*batch.additions, *(triple for _, triple in batch.graph_additions)]
        for number, (_, _, o) in enumerate(added):
            if is_non_finite(o):
                raise InvalidTerm(
                    f"triple {number} of the change has the object {o.n3()}: NaN and "
                    "infinities are not accepted",
                    index=number,
                )

    def _apply(self, batch: Batch, *, record: bool, checked: bool = False) -> ChangeSummary:
        """Apply under the write lock; ``checked``: :meth:`_check_write` ran already (in
        the writer's thread, for a batch applied by a group commit)."""
        if record and not checked:
            self._check_write(batch)
        journal = record and self.store.persistent
        with self.lock:
            listeners = self._listeners
            atomic = self._atomic if record else None
            if atomic is not None and atomic.thread != get_ident():
                atomic = None
            if atomic is not None and batch.drop_graphs:
                raise InvalidInput("a graph cannot be dropped inside an atomic section")
            check_graphs(batch, self._indexes)
            for name in batch.create_graphs:
                self._create_index(name)
            sources = (
                [(batch.remove_from, self._indexes[batch.remove_from])]
                if batch.remove_from is not None
                else list(self._indexes.items())
            )
            # Removals and additions go to each index a run of triples at a time, and what
            # they change is judged per predicate and per class, not per triple: the
            # per-triple work of a batch is the indexes' own.
            removal_runs: list[tuple[list[tuple[GraphName, TripleIndex]], Sequence[Triple]]] = []
            if batch.removals:
                removal_runs.append((sources, batch.removals))
            for name, run in groupby(batch.graph_removals, key=itemgetter(0)):
                removal_runs.append(([(name, self._indexes[name])], [t for _, t in run]))
            for name in batch.drop_graphs:
                index = self._indexes[name]
                removal_runs.append(([(name, index)], index.match(None, None, None)))
            changed: set[GraphName] = set()
            removed_runs: list[tuple[GraphName, list[Triple]]] = []
            released: dict[GraphName, list[Node]] = {}  # nodes a graph no longer mentions
            gone: list[Triple] = []  # each removed triple once per run, in the run's order
            for graphs, triples in removal_runs:
                hits: list[int] | set[int] = []
                for name, index in graphs:
                    positions = index.remove_each(triples, released.setdefault(name, []))
                    if positions:
                        removed_runs.append((name, [triples[i] for i in positions]))
                        changed.add(name)
                        hits = positions if not hits else {*hits, *positions}
                if hits:
                    gone += [triples[i] for i in (sorted(hits) if isinstance(hits, set) else hits)]
            removed = len(gone)
            schema = "tbox" in changed
            touched_hierarchy = False
            if gone:
                schema_change, touched_hierarchy, typed = self._judge(gone)
                schema = schema or schema_change
                for s, _, o in typed:
                    if not self.contains(s, RDF_TYPE, o):
                        members = self._instances.get(o)
                        if members is not None:
                            members.pop(s, None)
            addition_runs: list[tuple[GraphName, Sequence[Triple]]] = []
            if batch.additions:
                addition_runs.append((batch.graph, batch.additions))
            for name, run in groupby(batch.graph_additions, key=itemgetter(0)):
                addition_runs.append((name, [t for _, t in run]))
            added_runs: list[tuple[GraphName, list[Triple]]] = []
            new: list[Triple] = []
            for name, triples in addition_runs:
                added_here = self._indexes[name].add_each(triples)
                if added_here:
                    added_runs.append((name, added_here))
                    changed.add(name)
                    new += added_here
            added = len(new)
            if new:
                schema_change, hierarchy_change, typed = self._judge(new)
                schema = schema or schema_change or "tbox" in changed
                touched_hierarchy = touched_hierarchy or hierarchy_change
                instances = self._instances
                for s, _, o in typed:
                    members = instances.get(o)
                    if members is None:
                        members = instances[o] = {}
                    members[s] = None
            # (graph, triple) pairs, made only where a store or an atomic section keeps them
            need_pairs = atomic is not None or journal
            added_to = [(n, t) for n, run in added_runs for t in run] if need_pairs else []
            removed_from = [(n, t) for n, run in removed_runs for t in run] if need_pairs else []
            hooks = self._record_hooks
            expiries = [e for hook in hooks for e in hook(batch, removed_runs, released)]
            if atomic is not None:
                atomic.applied.append((batch, added_to, removed_from))
                atomic.expiries += expiries
                atomic.expiries_each.append(expiries)
            elif journal and (
                added_to or removed_from or expiries or batch.create_graphs or batch.drop_graphs
            ):
                try:
                    self.store.commit(
                        added_to, removed_from, expiries, batch.create_graphs, batch.drop_graphs
                    )
                except Exception as exc:
                    self._take_back([(batch, added_to, removed_from)])
                    raise StoreError(
                        f"the store could not record the change, nothing was applied: {exc}"
                    ) from exc
            for name in batch.drop_graphs:  # emptied above, and the emptying is durable
                self._drop_index(name)
            if touched_hierarchy:
                self._drop_hierarchy_caches()
                schema = True
            changed_graphs = bool(batch.create_graphs or batch.drop_graphs)
            if added or removed or changed_graphs:
                self._generation += 1
                self._count_change(changed | {*batch.create_graphs, *batch.drop_graphs})
            if schema:
                self._schema_generation += 1
                schema = True
            if listeners and (added or removed):
                summary = ChangeSummary(
                    added=added,
                    removed=removed,
                    graph=batch.graph,
                    additions=tuple(new),
                    removals=tuple(gone) if len(removal_runs) < 2 else tuple(dict.fromkeys(gone)),
                    schema=schema,
                )
                if atomic is not None:
                    atomic.summaries.append(summary)
                else:
                    for listener in listeners:
                        listener(summary)
            else:
                summary = ChangeSummary(added=added, removed=removed, graph=batch.graph)
            if atomic is not None:
                atomic.hooks.append(batch)
            else:
                for hook in self._batch_hooks:
                    hook(batch)
            return summary

    def _count_change(self, graphs: set[GraphName]) -> None:
        counters = self._generation_excluding
        for name in counters:
            if graphs - {name}:
                counters[name] += 1

    @contextmanager
    def atomic(self) -> Iterator[None]:
        """Make every batch applied by this thread inside the block one write: one store
        transaction and one log row, committed when the block ends; when the block
        raises (or the commit fails), every batch of it is undone and nothing reaches
        the store. The write lock is held throughout, so no reader sees part of it;
        listeners and batch hooks run after the commit. A nested block joins the
        outer one. Graphs cannot be dropped inside."""
        with self.lock:
            if self._atomic is not None:
                yield
                return
            persistent = self.store.persistent
            if persistent:
                self.store.begin_write()
            section = self._atomic = AtomicWrite(get_ident())
            try:
                try:
                    yield
                finally:
                    self._atomic = None
                if persistent:
                    added, removed = section.net_changes()
                    created = [g for batch, _, _ in section.applied for g in batch.create_graphs]
                    if added or removed or section.expiries or created:
                        try:
                            self.store.commit(added, removed, section.expiries, created=created)
                        except Exception as exc:
                            raise StoreError(
                                f"the store could not record the change, nothing was applied: {exc}"
                            ) from exc
            except BaseException:
                self._undo(section)
                raise
            finally:
                if persistent:
                    self.store.abort_write()  # a no-op once committed
            self._notify(section)

    def _notify(self, section: AtomicWrite) -> None:
        """Run the listeners and batch hooks a committed section held back, in order."""
        for summary in section.summaries:
            for listener in self._listeners:
                listener(summary)
        for batch in section.hooks:
            for hook in self._batch_hooks:
                hook(batch)

    def _undo(self, section: AtomicWrite) -> None:
        """Take back every batch of a failed atomic section, newest first."""
        if section.applied:
            self._take_back(section.applied)
            self._generation += 1
            self._schema_generation += 1
            self._count_change({name for b, a, r in section.applied for name, _ in (*a, *r)})

    def _create_index(self, name: GraphName) -> None:
        index = self.store.create_graph(name)
        index.lock = self.lock
        self._indexes[name] = index
        self._index_list = list(self._indexes.values())

    def _drop_index(self, name: GraphName) -> None:
        self.store.drop_graph(name)
        del self._indexes[name]
        self._index_list = list(self._indexes.values())

    def _take_back(
        self,
        applied: list[tuple[Batch, list[tuple[GraphName, Triple]], list[tuple[GraphName, Triple]]]],
    ) -> None:
        """Take back applied batches, each with the (graph, triple) pairs it added and
        removed, newest first (a batch the store refused, a failed atomic section)."""
        for batch, added, removed in reversed(applied):
            for name, triple in added:
                self._indexes[name].remove_triple(*triple)
            for name, triple in removed:
                self._indexes[name].add_triple(*triple)
            for name in batch.create_graphs:
                if name in self._indexes:
                    self._drop_index(name)
        for hook in self._taken_back_hooks:
            hook()
        self._rebuild_type_index()
        self._drop_hierarchy_caches()

    def create_graph(self, graph: GraphName) -> ChangeSummary:
        """Add an empty client graph (Conflict when it exists)."""
        return self.apply(Batch(create_graphs=[graph]))

    def drop_graph(self, graph: GraphName) -> ChangeSummary:
        """Remove a client graph with all its triples."""
        return self.apply(Batch(drop_graphs=[graph]))

    @contextmanager
    def transaction(self, graph: GraphName = "abox") -> Iterator[Batch]:
        """Collect changes in a :class:`Batch`; applied at the end of the block, or not at
        all when the block raises."""
        batch = Batch(graph=graph)
        yield batch
        self.apply(batch)

    def add(
        self, triples: Iterable[Triple], graph: GraphName = "abox", lifespan: float | None = None
    ) -> ChangeSummary:
        """Add triples; ``lifespan`` (seconds) makes them expire (:mod:`.lifespans`)."""
        return self.apply(Batch(graph=graph, additions=list(triples), lifespan=lifespan))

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

    def parse(
        self, data: str | bytes, rdf_format: str, source: str = "<data>", base: str | None = None
    ) -> Graph:
        """Parse RDF text into a fresh graph (:func:`~.documents.parse_document`); nothing
        is added to the knowledge base."""
        return parse_document(data, rdf_format, source, base)

    def load(
        self,
        data: str | bytes,
        rdf_format: str,
        source: str = "<data>",
        graph: GraphName = "tbox",
        *,
        replace: bool = False,
        base: str | None = None,
    ) -> ChangeSummary:
        """Parse and add a whole RDF document, or nothing of it; a client graph named
        here is created by the same write, and ``replace`` makes the document the
        graph's whole content (what it held before and the document lacks is removed).

        Blank nodes get labels derived from the document's content (canonical
        labelling), so loading the same document again — at every start, or a second
        POST — adds nothing instead of a fresh copy of every OWL restriction.
        """
        parsed = self.parse(data, rdf_format, source, base)
        for prefix, namespace in parsed.namespaces():
            if prefix and self.prefixes.get(prefix) is None:
                self.prefixes.register(prefix, str(namespace))
        additions = document_triples(parsed, rdf_format)
        with self.lock:
            create = [] if self.has_graph(graph) else [graph]
            removals: list[tuple[GraphName, Triple]] = []
            if replace and not create:
                keep = set(additions)
                removals = [(graph, t) for t in self.graph_triples(graph) if t not in keep]
            return self.apply(
                Batch(
                    graph=graph,
                    additions=additions,
                    create_graphs=create,
                    graph_removals=removals,
                )
            )

    def load_file(self, path: Path, graph: GraphName = "tbox") -> ChangeSummary:
        """Load an RDF file, its format chosen by suffix; a ``.owl`` file may be RDF/XML or
        Turtle (sniffed: XML starts with ``<``)."""
        data, rdf_format = read_rdf_file(path)
        return self.load(data, rdf_format, source=str(path), graph=graph)

    # ---------------------------------------------------------------- helpers

    def _drop_hierarchy_caches(self) -> None:
        self._subclass_cache.clear()
        self._superclass_cache.clear()
        self._subproperty_cache.clear()
        self._superproperty_cache.clear()

    def _rebuild_type_index(self) -> None:
        with self.lock:
            self._instances.clear()
            for s, _, o in self.triples(None, RDF_TYPE, None):
                self._instances.setdefault(o, {})[s] = None
