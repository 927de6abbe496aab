"""Small knowledge-base helpers shared by the similarity model and operator selection.

Caching, two dictionaries per knowledge base: :func:`kb_cache` is emptied whenever
``kb.generation`` moves (anything about individuals: their measured sizes and types);
:func:`schema_cache` only when ``kb.schema_generation`` does (class features, the
similarity model, operator records), so the stream of perception writes does not throw
the operator ranking's work away.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Iterable
from typing import Any

from rdflib import RDFS, Literal, URIRef
from rdflib.term import Node

from artprof_server.kb import KnowledgeBase
from artprof_server.kb.ontology import is_schema_term
from artprof_server.namespaces import ARTPROF
from artprof_server.query import hints

_CACHES: weakref.WeakKeyDictionary[KnowledgeBase, list[tuple[int, dict[Any, Any]]]] = (
    weakref.WeakKeyDictionary()
)
_CACHES_LOCK = threading.Lock()


def _cache(kb: KnowledgeBase, slot: int, generation: int) -> dict[Any, Any]:
    entries = _CACHES.get(kb)
    if entries is not None and entries[slot][0] == generation:
        return entries[slot][1]
    with _CACHES_LOCK:
        entries = _CACHES.get(kb)
        if entries is None:
            entries = [(-1, {}), (-1, {})]
            _CACHES[kb] = entries
            # Operators are Algorithm individuals: typing one is a schema-level change.
            kb.watch_types([ARTPROF.Algorithm])
        if entries[slot][0] != generation:
            entries[slot] = (generation, {})
        return entries[slot][1]


def kb_cache(kb: KnowledgeBase) -> dict[Any, Any]:
    """Derived data about individuals, valid for the KB's current generation (a fresh dict
    after any write). Values stored in it must never be mutated.

    A thread recording its reads (a live subscription finding what its goal depends on)
    gets a throw-away dict: a value cached by someone else would hide the reads behind it.
    """
    if kb.is_recording():
        return {}
    return _cache(kb, 0, kb.generation)


def schema_cache(kb: KnowledgeBase) -> dict[Any, Any]:
    """Derived data about classes, operators and the similarity model, valid until a
    schema-level write (``kb.schema_generation``): perception and robot-state writes
    leave it alone, so a ranking after a detection reuses it."""
    return _cache(kb, 1, kb.schema_generation)


def show(node: Node | None) -> str:
    """A node for messages: its IRI, lexical form, or 'nothing'."""
    return "nothing" if node is None else str(node)


def require_known(kb: KnowledgeBase, node: Node, what: str) -> None:
    """Raise NotFound unless the KB says something about ``node`` (it is the subject of at
    least one triple)."""
    if kb.value(node, None) is None:
        raise hints.unknown_iri(kb, node, what)


def direct_superclasses(kb: KnowledgeBase, cls: Node) -> list[Node]:
    """Named direct superclasses (restrictions and schema terms left out), sorted by IRI."""
    return sorted(
        (
            s
            for s in kb.objects(cls, RDFS.subClassOf)
            if isinstance(s, URIRef) and not is_schema_term(s) and s != cls
        ),
        key=str,
    )


def class_distances(kb: KnowledgeBase, start: Iterable[Node]) -> dict[Node, int]:
    """Each named class at or above ``start`` with its subclass distance (start = 0).

    Classes reached only through owl:equivalentClass get the distance of the deepest
    reached class plus one, so every member of the superclass closure is present.
    """
    distances: dict[Node, int] = {}
    frontier = sorted(set(start), key=str)
    level = 0
    while frontier:
        nxt: list[Node] = []
        for cls in frontier:
            if cls in distances:
                continue
            distances[cls] = level
            nxt.extend(s for s in direct_superclasses(kb, cls) if s not in distances)
        frontier = sorted(set(nxt), key=str)
        level += 1
    closure: set[Node] = set()
    for cls in list(distances):
        closure |= kb.superclasses_of(cls)
    for cls in closure:
        distances.setdefault(cls, level)
    return distances


def nearest_value(kb: KnowledgeBase, start: Iterable[Node], prop: Node) -> Node | None:
    """The value of ``prop`` on the nearest class at or above ``start`` that has one
    (breadth first; within one level, and among several values, the smallest IRI or
    lexical form wins)."""
    seen: set[Node] = set()
    frontier = sorted(set(start), key=str)
    while frontier:
        for cls in frontier:
            values = kb.objects(cls, prop)
            if values:
                return min(values, key=str)
        seen.update(frontier)
        frontier = sorted(
            {s for cls in frontier for s in direct_superclasses(kb, cls) if s not in seen},
            key=str,
        )
    return None


def number(node: Node | None) -> float | None:
    """The float value of a numeric literal, else None."""
    if not isinstance(node, Literal):
        return None
    value = node.toPython()
    if isinstance(value, bool) or not isinstance(value, int | float):
        try:
            return float(str(node))
        except ValueError:
            return None
    return float(value)


def string(node: Node | None) -> str | None:
    """The lexical form of a literal, else None."""
    return str(node) if isinstance(node, Literal) else None
