"""An in-memory triple index that is also an rdflib ``Store``.

Three nested-dict indexes (subject→predicate→object, predicate→object→subject,
object→subject→predicate) answer every pattern with one unbound position by dictionary
lookups. The innermost level is a dict, not a set, so iteration follows insertion order
and a query's solutions come in the same order on every run (Python randomises str
hashes). Patterns with two or three unbound positions are answered from flat
insertion-ordered maps (subject→triples, predicate→triples, object→triples, all
triples), so every pattern enumerates its triples in the order they were added, as
SWI-Prolog's semweb ``rdf_db`` does (issue 12), and without building a tuple per triple.

The knowledge base calls the direct methods (:meth:`match`, :meth:`add_triple`, ...):
they skip rdflib's per-triple event dispatch and generator layers, about 5x cheaper
than ``Graph.add``/``Graph.triples`` on rdflib's SimpleMemory. rdflib itself (SPARQL,
serialisation) sees an ordinary context-unaware store through the ``Store`` API.
"""

from __future__ import annotations

import contextlib
import itertools
from collections.abc import Generator, Iterable, Iterator
from typing import Any

from rdflib.graph import Graph
from rdflib.store import Store as RdflibStore
from rdflib.term import Node, URIRef

Triple = tuple[Node, Node, Node]
_Level = dict[Node, dict[Node, dict[Node, None]]]
_Flat = dict[Node, dict[Triple, None]]

# one counter for every index, so that triples of several graphs can be put in the
# order they were added (rdf_has/3 over a property and its subproperties)
_insertions = itertools.count()


class TripleIndex(RdflibStore):
    context_aware = False
    formula_aware = False
    transaction_aware = False
    graph_aware = False

    def __init__(self, configuration: Any = None, identifier: Any = None) -> None:
        super().__init__(configuration)
        self.identifier = identifier
        self._spo: _Level = {}
        self._pos: _Level = {}
        self._osp: _Level = {}
        # insertion order for patterns with several unbound positions
        self._by_s: _Flat = {}
        self._by_p: _Flat = {}
        self._by_o: _Flat = {}
        self._all: dict[Triple, int] = {}  # triple -> when it was added
        # The owner's lock, taken by the rdflib-facing reads below so that SPARQL can run
        # beside writers; the direct methods leave locking to the caller.
        self.lock: Any = contextlib.nullcontext()
        self._namespaces: dict[str, URIRef] = {}
        self._prefixes: dict[URIRef, str] = {}

    # ---------------------------------------------------------- direct access

    def has(self, s: Node, p: Node, o: Node) -> bool:
        ps = self._spo.get(s)
        if ps is None:
            return False
        objects = ps.get(p)
        return objects is not None and o in objects

    def add_triple(self, s: Node, p: Node, o: Node) -> bool:
        """Add a triple; False when it was there already."""
        ps = self._spo.get(s)
        if ps is None:
            ps = self._spo[s] = {}
        objects = ps.get(p)
        if objects is None:
            objects = ps[p] = {}
        elif o in objects:
            return False
        objects[o] = None
        self._pos.setdefault(p, {}).setdefault(o, {})[s] = None
        self._osp.setdefault(o, {}).setdefault(s, {})[p] = None
        triple = (s, p, o)
        self._all[triple] = next(_insertions)
        _flat_add(self._by_s, s, triple)
        _flat_add(self._by_p, p, triple)
        _flat_add(self._by_o, o, triple)
        return True

    def add_triples(self, triples: Iterable[Triple]) -> int:
        """Add many triples (reopening a store: a million at a time); returns how many
        were new. :meth:`add_triple` inlined, each key hashed once per level."""
        spo, pos, osp = self._spo, self._pos, self._osp
        by_s, by_p, by_o, every = self._by_s, self._by_p, self._by_o, self._all
        counter = _insertions
        added = 0
        # Every lookup hashes its key once (setdefault, a length check for "was it
        # there"): a literal's hash is a Python method, the most part of the cost.
        for triple in triples:
            s, p, o = triple
            objects = spo.setdefault(s, {}).setdefault(p, {})
            before = len(objects)
            objects.setdefault(o)
            if len(objects) == before:
                continue
            pos.setdefault(p, {}).setdefault(o, {})[s] = None
            osp.setdefault(o, {}).setdefault(s, {})[p] = None
            every[triple] = next(counter)
            by_s.setdefault(s, {})[triple] = None
            by_p.setdefault(p, {})[triple] = None
            by_o.setdefault(o, {})[triple] = None
            added += 1
        return added

    def remove_triple(self, s: Node, p: Node, o: Node) -> bool:
        """Remove a triple; False when it was not there."""
        if not self.has(s, p, o):
            return False
        _drop(self._spo, s, p, o)
        _drop(self._pos, p, o, s)
        _drop(self._osp, o, s, p)
        triple = (s, p, o)
        del self._all[triple]
        _flat_drop(self._by_s, s, triple)
        _flat_drop(self._by_p, p, triple)
        _flat_drop(self._by_o, o, triple)
        return True

    def match(self, s: Node | None, p: Node | None, o: Node | None) -> list[Triple]:
        """Every triple matching the pattern (None is a wildcard), as a new list."""
        if s is not None:
            ps = self._spo.get(s)
            if not ps:
                return []
            if p is not None:
                objects = ps.get(p)
                if not objects:
                    return []
                if o is not None:
                    return [(s, p, o)] if o in objects else []
                return [(s, p, x) for x in objects]
            if o is not None:
                return [(s, x, o) for x in self._osp.get(o, {}).get(s, ())]
            return list(self._by_s[s])
        if p is not None:
            if o is not None:
                by_object = self._pos.get(p)
                return [(x, p, o) for x in by_object.get(o, ())] if by_object else []
            return list(self._by_p.get(p, ()))
        if o is not None:
            return list(self._by_o.get(o, ()))
        return list(self._all)

    def added_at(self, triple: Triple) -> int | None:
        """When the triple was added (a number that grows with every addition to any
        index), or None when the index does not hold it."""
        return self._all.get(triple)

    def mentions(self, node: Node) -> bool:
        """True when some triple has ``node`` as its subject, predicate or object."""
        return node in self._spo or node in self._pos or node in self._osp

    def nodes(self) -> list[Node]:
        """Every node some triple mentions, once each (subjects, predicates, objects)."""
        return list(dict.fromkeys((*self._spo, *self._pos, *self._osp)))

    def subjects_of(self, p: Node, o: Node) -> list[Node]:
        return list(self._pos.get(p, {}).get(o, ()))

    def objects_of(self, s: Node, p: Node) -> list[Node]:
        return list(self._spo.get(s, {}).get(p, ()))

    # ------------------------------------------------------ rdflib Store API

    def add(self, triple: Triple, context: Any, quoted: bool = False) -> None:
        self.add_triple(*triple)

    def remove(
        self, triple: tuple[Node | None, Node | None, Node | None], context: Any = None
    ) -> None:
        for found in self.match(*triple):
            self.remove_triple(*found)

    def triples(
        self, triple_pattern: tuple[Node | None, Node | None, Node | None], context: Any = None
    ) -> Iterator[tuple[Triple, Iterator[Any]]]:
        with self.lock:
            found = self.match(*triple_pattern)
        for triple in found:
            yield triple, iter(())

    def __len__(self, context: Any = None) -> int:
        return len(self._all)

    def contexts(self, triple: Any = None) -> Generator[Graph, None, None]:
        yield from ()  # context-unaware: no named graphs

    def bind(self, prefix: str, namespace: URIRef, override: bool = True) -> None:
        if not override and (prefix in self._namespaces or namespace in self._prefixes):
            return
        old = self._namespaces.pop(prefix, None)
        if old is not None:
            self._prefixes.pop(old, None)
        self._prefixes.pop(namespace, None)
        self._namespaces[prefix] = namespace
        self._prefixes[namespace] = prefix

    def namespace(self, prefix: str) -> URIRef | None:
        return self._namespaces.get(prefix)

    def prefix(self, namespace: URIRef) -> str | None:
        return self._prefixes.get(namespace)

    def namespaces(self) -> Iterator[tuple[str, URIRef]]:
        yield from list(self._namespaces.items())


def _flat_add(flat: _Flat, key: Node, triple: Triple) -> None:
    triples = flat.get(key)
    if triples is None:
        flat[key] = {triple: None}
    else:
        triples[triple] = None


def _flat_drop(flat: _Flat, key: Node, triple: Triple) -> None:
    triples = flat[key]
    del triples[triple]
    if not triples:
        del flat[key]


def _drop(level: _Level, a: Node, b: Node, c: Node) -> None:
    inner = level[a]
    leaf = inner[b]
    del leaf[c]
    if not leaf:
        del inner[b]
        if not inner:
            del level[a]
