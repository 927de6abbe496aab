"""The "did you mean" hints: the nearest defined predicates for an unknown one, and warnings
for IRIs a query names that the knowledge base never mentions.

Both are computed only where they help a person (an error that is raised anyway, an
IRI that is missing), so the cost on an ordinary query is one dictionary lookup per IRI
the query names. Matching is rapidfuzz's normalised Indel similarity (``fuzz.ratio``),
on predicate names and on IRIs' local names within their namespace.
"""

from __future__ import annotations

import threading
import time
import weakref
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from rapidfuzz import fuzz, process
from rdflib import OWL, RDF, RDFS, SKOS, XSD, URIRef
from rdflib.term import Node

from artprof_server.errors import NotFound
from artprof_server.kb.ontology import split_iri
from artprof_server.namespaces import PrefixMap
from artprof_server.query.terms import Atom, Struct, Term, deref

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase

__all__ = [
    "MAX_SUGGESTIONS",
    "iri_warnings",
    "nearest",
    "nearest_iris",
    "predicate_suggestions",
    "unknown_iri",
]

# at most this many candidates in a hint
MAX_SUGGESTIONS = 3
# the least rapidfuzz ratio (0..100) for a candidate to count as near
_CUTOFF = 70.0
# the W3C vocabularies' defined terms count as known even when no triple uses them
_VOCABULARIES = (RDF, RDFS, OWL, XSD, SKOS)
_VOCABULARY_TERMS: frozenset[str] = frozenset(
    str(ns._NS) + name
    for ns in _VOCABULARIES
    for name in (*ns.__annotations__, *getattr(ns, "_extras", ()))
)
_VOCABULARY_BY_NAMESPACE: dict[str, list[str]] = {
    str(ns._NS): [*ns.__annotations__, *getattr(ns, "_extras", ())] for ns in _VOCABULARIES
}
# the arguments of these goals are not resources the query looks for
_NOT_RESOURCES = frozenset({("literal", 1), ("rdf_register_prefix", 2), ("rdf_register_prefix", 3)})


def nearest(word: str, choices: Iterable[str], limit: int = MAX_SUGGESTIONS) -> list[str]:
    """Up to ``limit`` of ``choices`` nearest to ``word`` (best first, ties in the order
    given), leaving out ``word`` itself and everything below the similarity cutoff."""
    candidates = [c for c in dict.fromkeys(choices) if c != word]
    found = process.extract(word, candidates, scorer=fuzz.ratio, score_cutoff=_CUTOFF, limit=limit)
    return [choice for choice, _score, _index in found]


def predicate_suggestions(name: str, arity: int, defined: Iterable[tuple[str, int]]) -> list[str]:
    """Indicators (``name/arity``) of defined predicates nearest to ``name/arity``: the
    same name with another arity first, then near names (their arity ``arity`` first)."""
    arities: dict[str, list[int]] = {}
    for key_name, key_arity in defined:
        if not key_name.startswith("$"):  # the library's internal helpers
            arities.setdefault(key_name, []).append(key_arity)
    near = nearest(name, arities, limit=2 * MAX_SUGGESTIONS)
    out = [f"{name}/{a}" for a in sorted(arities.get(name, ())) if a != arity]
    out += [f"{n}/{arity}" for n in near if arity in arities[n]]
    out += [f"{n}/{a}" for n in near for a in sorted(arities[n]) if a != arity]
    return out[:MAX_SUGGESTIONS]


def _looks_like_iri(name: str) -> bool:
    """An absolute IRI with a local name: ``scheme://...`` or ``urn:...`` (a prefixed
    name in a query is already the full IRI), not a bare namespace."""
    scheme, sep, rest = name.partition(":")
    if not sep or not (rest.startswith("//") or scheme == "urn") or not scheme.isalpha():
        return False
    return not name.endswith(("#", "/"))


def _named_iris(goal: Term) -> list[str]:
    """The IRIs a goal names, in order of appearance, once each."""
    found: dict[str, None] = {}
    stack: list[Term] = [goal]
    while stack:
        term = deref(stack.pop())
        if type(term) is Atom:
            if ":" in term.name and _looks_like_iri(term.name):
                found[term.name] = None
        elif type(term) is Struct and (term.name, len(term.args)) not in _NOT_RESOURCES:
            stack.extend(reversed(term.args))
    return list(found)


def _shown(iri: str, prefixes: list[tuple[str, str]]) -> str:
    """``prefix:local`` for an IRI in a registered namespace (the longest one), else the
    IRI as it is."""
    best = max((p for p in prefixes if iri.startswith(p[1])), key=lambda p: len(p[1]), default=None)
    return f"{best[0]}:{iri[len(best[1]) :]}" if best is not None else iri


# How stale the suggestions may be after ABox-only writes (perception, robot state):
# rebuilding the names is a walk over every node, too much for each query after each
# detection; a schema-level write (a new class, property, ...) rebuilds at once. Whether
# an IRI is mentioned is always checked against the knowledge base as it is.
NAMES_REFRESH_SECONDS = 2.0


class _Names:
    """The local names of every IRI one knowledge base mentions, by namespace, and the
    suggestions already worked out from them (only a missing IRI asks for either)."""

    def __init__(self) -> None:
        self.generation = -1
        self.schema_generation = -1
        self.built = 0.0
        self.by_namespace: dict[str, list[str]] = {}
        self.near: dict[str, list[str]] = {}

    def stale(self, kb: KnowledgeBase) -> bool:
        if self.schema_generation != kb.schema_generation:
            return True
        return (
            self.generation != kb.generation
            and time.monotonic() - self.built > NAMES_REFRESH_SECONDS
        )

    def rebuild(self, kb: KnowledgeBase) -> None:
        self.generation, self.schema_generation = kb.generation, kb.schema_generation
        by_namespace: dict[str, list[str]] = {}
        for node in kb.mentioned_nodes():
            if type(node) is URIRef:
                space, local = split_iri(str(node))
                by_namespace.setdefault(space, []).append(local)
        for space, names in _VOCABULARY_BY_NAMESPACE.items():
            by_namespace[space] = [*by_namespace.get(space, ()), *names]
        self.by_namespace = by_namespace
        self.near = {}
        self.built = time.monotonic()


_NAMES: weakref.WeakKeyDictionary[Any, _Names] = weakref.WeakKeyDictionary()
_NAMES_LOCK = threading.Lock()


def nearest_iris(iri: str, kb: KnowledgeBase, prefixes: PrefixMap) -> list[str]:
    """The IRIs the knowledge base mentions whose local names are nearest to ``iri``'s,
    in its namespace (W3C vocabulary terms too), shown as ``prefix:local``."""
    with _NAMES_LOCK:
        names = _NAMES.get(kb)
        if names is None:
            names = _NAMES[kb] = _Names()
        if names.stale(kb):
            names.rebuild(kb)
        found = names.near.get(iri)
        if found is None:
            namespace, local = split_iri(iri)
            table = prefixes.items()
            candidates = names.by_namespace.get(namespace, ())
            found = [_shown(namespace + name, table) for name in nearest(local, candidates)]
            names.near[iri] = found
    return list(found)


def unknown_iri(kb: KnowledgeBase, node: Node, what: str) -> NotFound:
    """The NotFound for an IRI the knowledge base knows nothing of, naming the nearest
    ones it does (``details.suggestions`` and "did you mean ...?" in the message)."""
    near = nearest_iris(str(node), kb, kb.prefixes)
    hint = f"; did you mean {' or '.join(near)}?" if near else ""
    return NotFound(f"unknown {what} {node}{hint}", iri=str(node), suggestions=near or None)


def iri_warnings(goal: Term, kb: KnowledgeBase, prefixes: PrefixMap) -> list[str]:
    """A warning for each IRI ``goal`` names that no triple of ``kb`` mentions (and that
    is no term of the RDF, RDFS, OWL, XSD or SKOS vocabularies), with the nearest
    mentioned IRIs of its namespace: ``artprof:Aple is not mentioned anywhere; did you
    mean artprof:Apple?``."""
    warnings: list[str] = []
    for iri in _named_iris(goal):
        if iri in _VOCABULARY_TERMS or kb.mentions(URIRef(iri)):
            continue
        near = nearest_iris(iri, kb, prefixes)
        hint = f"; did you mean {' or '.join(near)}?" if near else ""
        warnings.append(f"{_shown(iri, prefixes.items())} is not mentioned anywhere{hint}")
    return warnings
