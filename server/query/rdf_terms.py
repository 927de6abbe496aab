"""Conversion between rdflib nodes and Prolog terms (the semweb ``rdf_db`` conventions).

=========================================  =============================================
rdflib node                                term
=========================================  =============================================
``URIRef(iri)``                            ``Atom(iri)`` (the full IRI)
``BNode(id)``                              ``Atom('_:' + id)``
plain or ``xsd:string`` literal            ``literal(Atom(text))``
language-tagged literal                    ``literal(lang(Atom(lang), Atom(text)))``
numeric XSD literal                        ``literal(type(Atom(datatype), int|float))``
``xsd:boolean`` literal                    ``literal(type(Atom(xsd:boolean), true|false))``
other typed literal                        ``literal(type(Atom(datatype), Atom(lexical)))``
=========================================  =============================================

Towards rdflib, ``literal('apple')`` and ``literal("apple")`` are the plain literal,
``literal(type(T, V))`` is the typed literal with V's lexical form, and a bare Prolog
number or string (a convenience for ``rdf_assert/3``) is an ``xsd:integer`` /
``xsd:double`` / plain literal.
"""

from __future__ import annotations

import math
import re

from rdflib import XSD, BNode, Literal, URIRef
from rdflib.term import Node

from artprof_server.errors import InstantiationError, InvalidTerm
from artprof_server.namespaces import is_valid_iri
from artprof_server.query.terms import FALSE, TRUE, Atom, Struct, Term, Var, deref
from artprof_server.query.writer import term_to_text

__all__ = [
    "LITERAL",
    "from_node",
    "is_literal_term",
    "literal_value_term",
    "to_node",
]

LITERAL = "literal"
_INTEGER_TYPES = frozenset(
    XSD[name]
    for name in (
        "integer", "int", "long", "short", "byte", "nonNegativeInteger", "positiveInteger",
        "negativeInteger", "nonPositiveInteger", "unsignedLong", "unsignedInt",
        "unsignedShort", "unsignedByte",
    )
)  # fmt: skip
_FLOAT_TYPES = frozenset((XSD.double, XSD.float, XSD.decimal))
_LANG = re.compile(r"^[A-Za-z]{1,8}(-[A-Za-z0-9]{1,8})*$")
_XSD_BOOLEAN_ATOM = Atom(str(XSD.boolean))

# URIRef -> Atom. rdflib hands out the same URIRef objects over and over (the store's
# keys), so this identity-hit cache makes node -> atom conversion a dict probe.
_atom_cache: dict[Node, Atom] = {}
_ATOM_CACHE_LIMIT = 1_000_000


def from_node(node: Node) -> Term:
    """The term for an rdflib node (see the module table)."""
    found = _atom_cache.get(node)
    if found is not None:
        return found
    if isinstance(node, URIRef):
        atom = Atom(str.__str__(node))
        if len(_atom_cache) >= _ATOM_CACHE_LIMIT:
            _atom_cache.clear()
        _atom_cache[node] = atom
        return atom
    if isinstance(node, BNode):
        return Atom("_:" + str.__str__(node))
    if isinstance(node, Literal):
        return _literal_term(node)
    raise InvalidTerm(f"cannot represent RDF node {node!r} as a term")


def _literal_term(node: Literal) -> Term:
    text = str.__str__(node)
    if node.language:
        return Struct(LITERAL, (Struct("lang", (Atom(node.language), Atom(text))),))
    datatype = node.datatype
    if datatype is None or datatype == XSD.string:
        return Struct(LITERAL, (Atom(text),))
    value: Term
    if datatype in _INTEGER_TYPES:
        try:
            value = int(text.strip())
        except ValueError:
            value = Atom(text)
    elif datatype in _FLOAT_TYPES:
        try:
            value = float(text.strip())
        except ValueError:
            value = Atom(text)
    elif datatype == XSD.boolean:
        value = TRUE if text.strip() in ("true", "1") else FALSE
    else:
        value = Atom(text)
    return Struct(LITERAL, (Struct("type", (Atom(str(datatype)), value)),))


def _iri(term: Term, what: str, strict: bool) -> URIRef:
    if type(term) is not Atom:
        raise InvalidTerm(f"{what} must be an IRI atom, found {term_to_text(term, True)}")
    if strict and not is_valid_iri(term.name):
        raise InvalidTerm(f"invalid IRI {term.name!r} as {what}", iri=term.name)
    return URIRef(term.name)


def _lexical(value: Term) -> str:
    if type(value) is int:
        return str(value)
    if type(value) is float:
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "INF" if value > 0 else "-INF"
        return repr(value)
    if type(value) is Atom:
        return value.name
    if type(value) is str:
        return value
    if type(value) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated (literal value)")
    raise InvalidTerm(f"invalid literal value {term_to_text(value, True)}")


def to_node(term: Term, strict: bool = True) -> Node:
    """The rdflib node for a term.

    ``strict`` (asserting) validates IRIs, datatypes and language tags and raises
    InvalidTerm; non-strict (matching) maps any atom to a URIRef, which then simply
    matches nothing. Unbound parts raise InstantiationError.
    """
    term = deref(term)
    if type(term) is Atom:
        name = term.name
        if name.startswith("_:"):
            return BNode(name[2:])
        if strict and not is_valid_iri(name):
            raise InvalidTerm(f"invalid IRI {name!r}", iri=name)
        return URIRef(name)
    if type(term) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated")
    if type(term) is Struct and term.name == LITERAL and len(term.args) == 1:
        return _literal_node(deref(term.args[0]), strict)
    if type(term) is int:
        return Literal(term)
    if type(term) is float:
        return Literal(term, datatype=XSD.double)
    if type(term) is str:
        return Literal(term)
    raise InvalidTerm(
        f"not an RDF resource or literal: {term_to_text(term, quoted=True, max_depth=5)}"
    )


def _literal_node(value: Term, strict: bool) -> Literal:
    if type(value) is Atom or type(value) is str:
        return Literal(value.name if type(value) is Atom else value)
    if type(value) is int:
        return Literal(value)
    if type(value) is float:
        return Literal(_lexical(value), datatype=XSD.double)
    if type(value) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated (literal)")
    if type(value) is Struct and len(value.args) == 2:
        first = deref(value.args[0])
        second = deref(value.args[1])
        if value.name == "lang":
            if type(first) is Var:
                raise InstantiationError("Arguments are not sufficiently instantiated (lang)")
            lang = first.name if type(first) is Atom else str(first)
            if strict and not _LANG.match(lang):
                raise InvalidTerm(f"invalid language tag {lang!r}")
            return Literal(_lexical(second), lang=lang)
        if value.name == "type":
            if type(first) is Var:
                raise InstantiationError("Arguments are not sufficiently instantiated (type)")
            datatype = _iri(first, "datatype", strict)
            if datatype == XSD.boolean and type(second) is Atom:
                return Literal(second.name, datatype=datatype)
            if datatype in _FLOAT_TYPES and type(second) is int:
                second = float(second)
            lexical = _lexical(second)
            if strict and datatype in _INTEGER_TYPES and type(second) is not int:
                try:
                    int(lexical)
                except ValueError:
                    raise InvalidTerm(
                        f"{lexical!r} is not a valid {datatype}", datatype=str(datatype)
                    ) from None
            if strict and datatype in _FLOAT_TYPES and type(second) not in (int, float):
                try:
                    float(lexical)
                except ValueError:
                    raise InvalidTerm(
                        f"{lexical!r} is not a valid {datatype}", datatype=str(datatype)
                    ) from None
            return Literal(lexical, datatype=datatype)
    raise InvalidTerm(f"invalid literal {term_to_text(value, quoted=True, max_depth=5)}")


def is_literal_term(term: Term) -> bool:
    term = deref(term)
    return type(term) is Struct and term.name == LITERAL and len(term.args) == 1


def literal_value_term(term: Term) -> Term | None:
    """The value inside ``literal(...)``: the text, the typed value, or None."""
    term = deref(term)
    if type(term) is not Struct or term.name != LITERAL or len(term.args) != 1:
        return None
    inner = deref(term.args[0])
    if type(inner) is Struct and len(inner.args) == 2 and inner.name in ("lang", "type"):
        return deref(inner.args[1])
    return inner
