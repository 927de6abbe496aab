"""Namespaces and the prefix table that queries and triples use.

As in semweb, a resource in a query is an atom: a full IRI, or ``prefix:local``.
The :class:`PrefixMap` turns ``prefix:local`` into the full IRI and back.
"""

from __future__ import annotations

import re
import threading

from rdflib import OWL, RDF, RDFS, SKOS, XSD, Namespace

from artprof_server.access import Role, demand

ARTPROF = Namespace("http://artprof.org/ontology#")

DEFAULT_PREFIXES: dict[str, str] = {
    "rdf": str(RDF),
    "rdfs": str(RDFS),
    "owl": str(OWL),
    "xsd": str(XSD),
    "skos": str(SKOS),
    "artprof": str(ARTPROF),
}

_PREFIX_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")
_IRI_FORBIDDEN = re.compile(r'[\s<>"{}|\\^`]')


def is_valid_iri(text: str) -> bool:
    """True when ``text`` is an absolute IRI (a scheme, a colon, no forbidden characters)."""
    if not text or _IRI_FORBIDDEN.search(text):
        return False
    scheme, sep, rest = text.partition(":")
    return bool(sep and rest and re.match(r"^[A-Za-z][A-Za-z0-9+.-]*$", scheme))


class PrefixMap:
    """Thread-safe prefix registry (``rdf_register_prefix/2``)."""

    def __init__(self, prefixes: dict[str, str] | None = None) -> None:
        self._lock = threading.Lock()
        self._by_prefix: dict[str, str] = dict(DEFAULT_PREFIXES if prefixes is None else prefixes)

    def register(self, prefix: str, iri: str) -> None:
        from artprof_server.errors import InvalidTerm

        demand(Role.ADMIN, "registering a prefix")
        if not _PREFIX_NAME.match(prefix):
            raise InvalidTerm(f"invalid prefix name {prefix!r}", prefix=prefix)
        if not is_valid_iri(iri):
            raise InvalidTerm(f"invalid namespace IRI {iri!r} for prefix {prefix!r}", iri=iri)
        with self._lock:
            self._by_prefix[prefix] = iri

    def get(self, prefix: str) -> str | None:
        return self._by_prefix.get(prefix)

    def expand(self, prefix: str, local: str) -> str:
        """``prefix:local`` to the full IRI; raises UnknownPrefix for an unregistered prefix."""
        from artprof_server.errors import UnknownPrefix

        base = self._by_prefix.get(prefix)
        if base is None:
            raise UnknownPrefix(f"unknown prefix {prefix!r}", prefix=prefix)
        return base + local

    def resolve(self, text: str) -> str:
        """A full IRI, or ``prefix:local`` with a registered prefix, to the full IRI.

        A string whose part before the first colon is a registered prefix is read as a
        prefixed name; anything else must be a valid absolute IRI.
        """
        from artprof_server.errors import InvalidTerm

        prefix, sep, local = text.partition(":")
        if sep and prefix in self._by_prefix and not local.startswith("//"):
            return self._by_prefix[prefix] + local
        if not is_valid_iri(text):
            raise InvalidTerm(f"not an IRI or a known prefix:local name: {text!r}", iri=text)
        return text

    def items(self) -> list[tuple[str, str]]:
        with self._lock:
            return sorted(self._by_prefix.items())
