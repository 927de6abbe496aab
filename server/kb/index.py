"""An in-memory triple index that is also an rdflib ``Store``.

Every node is given a small integer id when it first appears in the index (and loses it
when its last triple goes), and the indexes are keyed by those ids: rdflib's ``Literal``
hashes and compares in Python code, so a literal is hashed once per operation (to find
its id) instead of once per index level, and the rest is C-level integer hashing.

Two nested-dict indexes (subject→predicate→object, predicate→object→subject) answer
the patterns with a bound subject and predicate, or a bound predicate and object, by
dictionary lookups; their innermost level (a *leaf*) maps to the stored triple itself,
so a match is a list of the leaf's values. Innermost levels are dicts, not sets, so
iteration follows insertion order and a query's solutions come in the same order on
every run (Python randomises str hashes). Patterns with two or three unbound positions
are answered from flat insertion-ordered maps (subject→triples, predicate→triples,
object→triples, and every triple's key with when it was added, from which a pattern
with nothing bound makes the triples again), so every pattern enumerates its triples in
the order they were added, as SWI-Prolog's semweb ``rdf_db`` does (issue 12). A bound subject and
object with any predicate, rare in queries, looks at the subject's predicates instead
of a third nested index that every write would maintain. A stored triple holds the
index's one copy of each node (the first equal node it was given), so a million
triples that mention the same class hold one object for it.

A leaf, and an object's entry in the object→triples map, that holds one triple is the
triple itself, not a one-entry dict: most are (a functional property's one value, a
literal that one triple mentions), and a million one-entry dicts cost a reopen seconds
and a few hundred bytes each. A second triple turns it into a dict; removals leave a
dict a dict. Whether a one-triple leaf holds a node is an identity test, since the
stored triple holds the index's one copy of each node, the one its id names.

The knowledge base calls the direct methods (:meth:`match`, :meth:`add_each`,
:meth:`remove_each`, ...): they skip rdflib's per-triple event dispatch and generator
layers, about 5x cheaper than ``Graph.add``/``Graph.triples`` on rdflib's SimpleMemory,
and a batch's triples go to an index in one call, a loop with its lookups hoisted.
rdflib itself (SPARQL, serialisation) sees an ordinary context-unaware store through
the ``Store`` API.
"""

from __future__ import annotations

import contextlib
import itertools
import sys
from array import array
from collections.abc import Generator, Iterable, Iterator, Sequence
from itertools import repeat
from operator import and_, rshift
from typing import Any

from rdflib.graph import Graph
from rdflib.store import Store as RdflibStore
from rdflib.term import Node, URIRef

Triple = tuple[Node, Node, Node]
# A triple by its nodes' ids, packed in one int (ids stay below 2**32: freed ids are
# reused): an int key hashes in C and, unlike a tuple, is not tracked by the cyclic GC.
_Key = int
# a leaf: one triple, or several by the id of the node the level does not key
_Leaf = Triple | dict[int, Triple]
_Level = dict[int, dict[int, _Leaf]]
_Flat = dict[int, dict[_Key, Triple]]
_Objects = dict[int, Triple | dict[_Key, Triple]]  # object id -> its triple(s)

# one counter for every index, so that triples of several graphs can be put in the
# order they were added (rdf_has/3 over a property and its subproperties)
_insertions = itertools.count()

_NO_ID = -1  # the id looked up for a node the index does not hold: no level has it
_LOW = 0xFFFFFFFF  # a key's lowest id (the object's); the predicate's once shifted by 32

# A packed triple list (a snapshot's rows): three unsigned 32-bit ids per triple,
# little-endian whatever the machine.
_PACKED = "I"
assert array(_PACKED).itemsize == 4
_SWAP = sys.byteorder == "big"


class TripleIndex(RdflibStore):
    context_aware = False
    formula_aware = False
    transaction_aware = False
    graph_aware = False

    def __init__(self, configuration: Any = None, identifier: Any = None) -> None:
        super().__init__(configuration)
        self.identifier = identifier
        self._ids: dict[Node, int] = {}
        self._nodes: dict[int, Node] = {}
        self._new_ids = itertools.count()
        self._free_ids: list[int] = []
        self._spo: _Level = {}
        self._pos: _Level = {}
        # insertion order for patterns with several unbound positions
        self._by_s: _Flat = {}
        self._by_p: _Flat = {}
        self._by_o: _Objects = {}
        # every triple's key -> when it was added (the triple itself is in the other
        # levels: a million (triple, when) pairs cost a reopen a few hundred ms)
        self._all: dict[_Key, int] = {}
        # The owner's lock, taken by the rdflib-facing reads below so that SPARQL can run
        # beside writers; the direct methods leave locking to the caller.
        self.lock: Any = contextlib.nullcontext()
        self._namespaces: dict[str, URIRef] = {}
        self._prefixes: dict[URIRef, str] = {}

    # ---------------------------------------------------------- direct access

    def has(self, s: Node, p: Node, o: Node) -> bool:
        ids = self._ids
        ps = self._spo.get(ids.get(s, _NO_ID))
        if ps is None:
            return False
        objects = ps.get(ids.get(p, _NO_ID))
        if objects is None:
            return False
        if isinstance(objects, tuple):
            return objects[2] is self._nodes.get(ids.get(o, _NO_ID))
        return ids.get(o, _NO_ID) in objects

    def _take_id(self) -> int:
        free = self._free_ids
        return free.pop() if free else next(self._new_ids)

    def add_triple(self, s: Node, p: Node, o: Node) -> bool:
        """Add a triple; False when it was there already."""
        return bool(self.add_each(((s, p, o),)))

    def add_each(self, triples: Iterable[Triple]) -> list[Triple]:
        """Add triples one after another; returns those that were new, in order, as the
        index stores them (its own copy of each node). A batch's additions in one call:
        a detection message adds a thousand triples or more."""
        return self._fill(self._with_ids(triples))

    def add_triples(self, triples: Iterable[Triple]) -> int:
        """Add many triples (a document, an old-format snapshot); returns how many were
        new."""
        return len(self._fill(self._with_ids(triples)))

    def _with_ids(self, triples: Iterable[Triple]) -> Iterator[tuple[int, int, int]]:
        """The triples' node ids, giving new nodes theirs."""
        ids, nodes = self._ids, self._nodes
        # one hash per node (a literal's is Python code): setdefault with the id the node
        # gets if it is new
        spare = self._take_id()
        try:
            for s, p, o in triples:
                si = ids.setdefault(s, spare)
                if si == spare:
                    nodes[si] = s
                    spare = self._take_id()
                pi = ids.setdefault(p, spare)
                if pi == spare:
                    nodes[pi] = p
                    spare = self._take_id()
                oi = ids.setdefault(o, spare)
                if oi == spare:
                    nodes[oi] = o
                    spare = self._take_id()
                yield si, pi, oi
        finally:
            self._free_ids.append(spare)

    def _fill(self, id_triples: Iterable[tuple[int, int, int]]) -> list[Triple]:
        """Add triples given by node ids (every id in ``_nodes``; KeyError for one that
        is not); returns those that were new, as stored. The one loop that adds triples:
        a batch's additions, a document, and a reopen's million."""
        ids, nodes = self._ids, self._nodes
        spo, pos = self._spo, self._pos
        by_s, by_p, by_o, every = self._by_s, self._by_p, self._by_o, self._all
        counter = _insertions
        new: list[Triple] = []
        for si, pi, oi in id_triples:
            ps = spo.get(si)
            if ps is None:
                ps = spo[si] = {}
            objects = ps.get(pi)
            if objects is None:
                triple = ps[pi] = (nodes[si], nodes[pi], nodes[oi])
            elif isinstance(objects, tuple):
                if objects[2] is nodes[oi]:
                    continue
                triple = (nodes[si], nodes[pi], nodes[oi])
                ps[pi] = {ids[objects[2]]: objects, oi: triple}
            elif oi in objects:
                continue
            else:
                triple = objects[oi] = (nodes[si], nodes[pi], nodes[oi])
            # the leaves' "one triple, else a dict" steps inline: a function call per
            # level was a tenth of a detection's ingest
            by_object = pos.get(pi)
            if by_object is None:
                pos[pi] = {oi: triple}
            else:
                leaf = by_object.get(oi)
                if leaf is None:
                    by_object[oi] = triple
                elif isinstance(leaf, tuple):
                    by_object[oi] = {ids[leaf[0]]: leaf, si: triple}
                else:
                    leaf[si] = triple
            key = si << 64 | pi << 32 | oi
            every[key] = next(counter)
            found = by_s.get(si)
            if found is None:
                by_s[si] = {key: triple}
            else:
                found[key] = triple
            found = by_p.get(pi)
            if found is None:
                by_p[pi] = {key: triple}
            else:
                found[key] = triple
            of_object = by_o.get(oi)
            if of_object is None:
                by_o[oi] = triple
            elif isinstance(of_object, tuple):
                first = ids[of_object[0]] << 64 | ids[of_object[1]] << 32 | oi
                by_o[oi] = {first: of_object, key: triple}
            else:
                of_object[key] = triple
            new.append(triple)
        return new

    # ------------------------------------------------- snapshots (by ids)

    def node_ids(self) -> list[tuple[int, Node]]:
        """Every node the index holds with its id (the ids :meth:`packed_triples`
        writes)."""
        return list(self._nodes.items())

    def packed_triples(self, per_chunk: int) -> Iterator[bytes]:
        """The triples in the order they were added, as ids packed in chunks of at most
        ``per_chunk`` triples (12 bytes each: subject, predicate, object)."""
        packed = array(_PACKED)
        for key in self._all:
            packed.append(key >> 64)
            packed.append(key >> 32 & _LOW)
            packed.append(key & _LOW)
            if len(packed) >= 3 * per_chunk:
                yield _to_bytes(packed)
                packed = array(_PACKED)
        if packed:
            yield _to_bytes(packed)

    def load_packed(self, nodes: dict[int, Node], chunks: Iterable[bytes]) -> int:
        """Fill the index from a snapshot: ``nodes`` by id and chunks of
        :meth:`packed_triples` naming them. An empty index (as on every reopen) keeps
        the ids as they are and takes ``nodes`` as its own: no node is hashed per
        triple, the reason a snapshot is stored by ids. Returns how many triples the
        chunks held; ValueError for a chunk that is cut or names an id ``nodes`` lacks,
        or two ids of one node."""
        fresh = not self._ids
        if fresh:
            ids = dict(zip(nodes.values(), nodes.keys(), strict=True))  # a C loop
            if len(ids) != len(nodes):
                raise ValueError("the term table names a term twice")
            self._ids, self._nodes = ids, nodes
        read = 0
        for chunk in chunks:
            packed = _unpacked(chunk)
            read += len(packed) // 3
            numbers = iter(packed)
            stored = zip(numbers, numbers, numbers, strict=True)
            try:
                if fresh:
                    self._fill(stored)
                else:  # an index holding triples already (never so on reopen): by node
                    self._fill(self._with_ids((nodes[s], nodes[p], nodes[o]) for s, p, o in stored))
            except KeyError as exc:
                raise _unknown_id(exc) from None
        if fresh:
            # ids the table defines but no triple uses are forgotten, as a removal would
            spo, pos, by_o = self._spo, self._pos, self._by_o
            if len(spo.keys() | pos.keys() | by_o.keys()) < len(nodes):  # C loops: cheap
                for number in [n for n in nodes if n not in spo and n not in pos and n not in by_o]:
                    del self._ids[nodes.pop(number)]
            top = max(nodes, default=-1) + 1
            self._new_ids = itertools.count(top)
            # ids below the highest that no node has (none when they are dense, as a
            # snapshot of an index that never lost a node writes them)
            self._free_ids = (
                [n for n in range(top - 1, -1, -1) if n not in nodes] if len(nodes) < top else []
            )
        return read

    def remove_triple(self, s: Node, p: Node, o: Node) -> bool:
        """Remove a triple; False when it was not there."""
        return bool(self.remove_each(((s, p, o),)))

    def remove_each(
        self, triples: Sequence[Triple], released: list[Node] | None = None
    ) -> list[int]:
        """Remove triples one after another; returns the positions in ``triples`` of
        those that were there (a triple listed twice is removed at its first position).
        The loop of a batch's removals, inlined; the nodes the removed triples mention
        lose their ids (if nothing else mentions them) once, at the end, not once per
        triple: an evicted sighting's subject is in a dozen of them. Those nodes, which
        no triple of the index mentions any longer, are appended to ``released``."""
        ids, nodes = self._ids, self._nodes
        spo, pos, every = self._spo, self._pos, self._all
        by_s, by_p, by_o = self._by_s, self._by_p, self._by_o
        hits: list[int] = []
        mentioned: dict[int, None] = {}
        for position, (s, p, o) in enumerate(triples):
            # step by step: the knowledge base tries every graph, most of which miss early
            si = ids.get(s)
            if si is None:
                continue
            ps = spo.get(si)
            if ps is None:
                continue
            pi = ids.get(p)
            if pi is None:
                continue
            objects = ps.get(pi)
            if objects is None:
                continue
            oi = ids.get(o)
            if oi is None:
                continue
            # subject -> predicate -> object
            if isinstance(objects, tuple):
                if objects[2] is not nodes[oi]:
                    continue
                del ps[pi]
            elif oi not in objects:
                continue
            else:
                del objects[oi]
                if not objects:
                    del ps[pi]
            if not ps:
                del spo[si]
            # predicate -> object -> subject
            by_object = pos[pi]
            leaf = by_object[oi]
            if isinstance(leaf, tuple):
                del by_object[oi]
            else:
                del leaf[si]
                if not leaf:
                    del by_object[oi]
            if not by_object:
                del pos[pi]
            key = si << 64 | pi << 32 | oi
            del every[key]
            # A node can lose its id only when it loses its last entry in a role (the
            # flat maps have one per role), so only those are checked at the end.
            found = by_s[si]
            del found[key]
            if not found:
                del by_s[si]
                mentioned[si] = None
            found = by_p[pi]
            del found[key]
            if not found:
                del by_p[pi]
                mentioned[pi] = None
            of_object = by_o[oi]
            if isinstance(of_object, tuple):
                del by_o[oi]
                mentioned[oi] = None
            else:
                del of_object[key]
                if not of_object:
                    del by_o[oi]
                    mentioned[oi] = None
            hits.append(position)
        if mentioned:
            self._release(mentioned, released)
        return hits

    def _release(self, numbers: Iterable[int], released: list[Node] | None = None) -> None:
        """Forget the ids of the nodes no triple mentions any longer (a stream of new
        literals would otherwise keep every value it ever wrote)."""
        spo, pos, by_o = self._spo, self._pos, self._by_o
        ids, nodes, free = self._ids, self._nodes, self._free_ids
        for number in numbers:
            if number in spo or number in pos or number in by_o:
                continue
            node = nodes.pop(number)
            del ids[node]
            free.append(number)
            if released is not None:
                released.append(node)

    def match(self, s: Node | None, p: Node | None, o: Node | None) -> list[Triple]:
        """Every triple matching the pattern (None is a wildcard), as a new list."""
        ids = self._ids
        if s is not None:
            si = ids.get(s, _NO_ID)
            ps = self._spo.get(si)
            if not ps:
                return []
            if p is not None:
                objects = ps.get(ids.get(p, _NO_ID))
                if not objects:
                    return []
                if isinstance(objects, tuple):
                    if o is None or objects[2] is self._nodes.get(ids.get(o, _NO_ID)):
                        return [objects]
                    return []
                if o is not None:
                    triple = objects.get(ids.get(o, _NO_ID))
                    return [triple] if triple is not None else []
                return list(objects.values())
            if o is not None:
                # rare (a link of any property between two nodes): the subject's leaves,
                # filtered, rather than a third nested index that every write maintains
                oi = ids.get(o, _NO_ID)
                node = self._nodes.get(oi)
                found = []
                for leaf in ps.values():
                    if isinstance(leaf, tuple):
                        if leaf[2] is node:
                            found.append(leaf)
                    else:
                        triple = leaf.get(oi)
                        if triple is not None:
                            found.append(triple)
                if len(found) > 1:  # several properties: put them in the order they came
                    every = self._all
                    found.sort(key=lambda t: every[_key_of(ids, t)])
                return found
            return list(self._by_s[si].values())
        if p is not None:
            pi = ids.get(p, _NO_ID)
            if o is not None:
                by_object = self._pos.get(pi)
                return _listed(by_object.get(ids.get(o, _NO_ID)) if by_object else None)
            found_p = self._by_p.get(pi)
            return list(found_p.values()) if found_p else []
        if o is not None:
            return _listed(self._by_o.get(ids.get(o, _NO_ID)))
        return self._every_triple()

    def added_at(self, triple: Triple) -> int | None:
        """When the triple was added (a number that grows with every addition to any
        index), or None when the index does not hold it."""
        ids = self._ids
        s, p, o = triple
        si, pi, oi = ids.get(s), ids.get(p), ids.get(o)
        if si is None or pi is None or oi is None:
            return None
        return self._all.get(si << 64 | pi << 32 | oi)

    def _every_triple(self) -> list[Triple]:
        """Every triple in the order they were added, made again from their keys (C
        loops; each triple's nodes are the index's own, as in the stored triples)."""
        keys = list(self._all)
        node = self._nodes.__getitem__
        subjects = map(node, map(rshift, keys, repeat(64)))
        predicates = map(node, map(and_, map(rshift, keys, repeat(32)), repeat(_LOW)))
        objects = map(node, map(and_, keys, repeat(_LOW)))
        return list(zip(subjects, predicates, objects, strict=True))

    def mentions(self, node: Node) -> bool:
        """True when some triple has ``node`` as its subject, predicate or object."""
        return node in self._ids

    def nodes(self) -> list[Node]:
        """Every node some triple mentions, once each (subjects, predicates, objects)."""
        nodes = self._nodes
        return [nodes[n] for n in dict.fromkeys((*self._spo, *self._pos, *self._by_o))]

    def subjects_of(self, p: Node, o: Node) -> list[Node]:
        ids = self._ids
        by_object = self._pos.get(ids.get(p, _NO_ID))
        found = by_object.get(ids.get(o, _NO_ID)) if by_object else None
        if isinstance(found, tuple):
            return [found[0]]
        return [triple[0] for triple in found.values()] if found else []

    def objects_of(self, s: Node, p: Node) -> list[Node]:
        ids = self._ids
        ps = self._spo.get(ids.get(s, _NO_ID))
        found = ps.get(ids.get(p, _NO_ID)) if ps else None
        if isinstance(found, tuple):
            return [found[2]]
        return [triple[2] for triple in found.values()] if found else []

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


def _unpacked(chunk: bytes) -> array[int]:
    if len(chunk) % 12:
        raise ValueError(f"a chunk of triples is cut ({len(chunk)} bytes)")
    packed = array(_PACKED)
    packed.frombytes(chunk)
    if _SWAP:
        packed.byteswap()
    return packed


def _unknown_id(exc: KeyError) -> ValueError:
    return ValueError(f"a triple names term {exc.args[0]}, which the term table lacks")


def _to_bytes(packed: array[int]) -> bytes:
    if _SWAP:
        packed.byteswap()
    return packed.tobytes()


def _key_of(ids: dict[Node, int], triple: Triple) -> _Key:
    s, p, o = triple
    return ids[s] << 64 | ids[p] << 32 | ids[o]


def _listed(found: Triple | dict[Any, Triple] | None) -> list[Triple]:
    """A leaf's (or an object's) triples as a new list."""
    if found is None:
        return []
    if isinstance(found, tuple):
        return [found]
    return list(found.values())
