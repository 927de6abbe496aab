"""Validated construction of RDF nodes from user input (JSON triples, query terms)."""

from __future__ import annotations

import math

from rdflib import XSD, BNode, Literal, URIRef
from rdflib.term import Node

from artprof_server.errors import InvalidTerm
from artprof_server.namespaces import PrefixMap, is_valid_iri

_LANG = __import__("re").compile(r"^[A-Za-z]{1,8}(-[A-Za-z0-9]{1,8})*$")


def resource(text: str, prefixes: PrefixMap, *, where: str | None = None) -> URIRef | BNode:
    """A full IRI, ``prefix:local`` or ``_:label`` to a node; InvalidTerm otherwise."""
    if text.startswith("_:") and len(text) > 2:
        return BNode(text[2:])
    try:
        return URIRef(prefixes.resolve(text))
    except InvalidTerm as exc:
        raise InvalidTerm(
            f"{where + ': ' if where else ''}{exc.message}", **exc.details, where=where
        ) from None


def literal(
    value: str | int | float | bool,
    prefixes: PrefixMap,
    *,
    datatype: str | None = None,
    lang: str | None = None,
    where: str | None = None,
) -> Literal:
    """A literal from a JSON value. Without a datatype, JSON numbers and booleans get
    xsd:integer / xsd:double / xsd:boolean; a lexical form that does not fit its datatype
    (``"abc"`` as xsd:integer) is an error, not a silently ill-typed literal."""
    prefix = f"{where}: " if where else ""
    if datatype is not None and lang is not None:
        raise InvalidTerm(f"{prefix}a literal has a datatype or a language, not both", where=where)
    if lang is not None:
        if not _LANG.match(lang):
            raise InvalidTerm(f"{prefix}invalid language tag {lang!r}", where=where)
        return Literal(str(value), lang=lang)
    if datatype is None:
        if isinstance(value, bool):
            return Literal(value, datatype=XSD.boolean)
        if isinstance(value, int):
            return Literal(value, datatype=XSD.integer)
        if isinstance(value, float):
            if not math.isfinite(value):
                raise InvalidTerm(f"{prefix}NaN and infinities are not accepted", where=where)
            return Literal(value, datatype=XSD.double)
        return Literal(value)
    dt = prefixes.resolve(datatype) if ":" in datatype else datatype
    if not is_valid_iri(dt):
        raise InvalidTerm(f"{prefix}invalid datatype IRI {datatype!r}", where=where)
    lexical = (
        value
        if isinstance(value, str)
        else (
            str(value).lower()
            if isinstance(value, bool)
            else repr(value)
            if isinstance(value, float)
            else str(value)
        )
    )
    node = Literal(lexical, datatype=URIRef(dt))
    if node.ill_typed:
        raise InvalidTerm(
            f"{prefix}{lexical!r} is not a valid {datatype}", where=where, datatype=dt
        )
    if is_non_finite(node):
        raise InvalidTerm(f"{prefix}NaN and infinities are not accepted", where=where)
    return node


FLOATING_TYPES = frozenset({XSD.double, XSD.float})


def is_non_finite(node: Node) -> bool:
    """Whether ``node`` is an xsd:double / xsd:float NaN or infinity. XSD allows them,
    but no measurement is one, and NaN is not even equal to itself: the knowledge base
    refuses them."""
    if type(node) is not Literal or node.datatype not in FLOATING_TYPES:
        return False
    value = node.value
    return isinstance(value, float) and not math.isfinite(value)


def is_resource(node: Node) -> bool:
    return isinstance(node, URIRef | BNode)


LiteralParts = dict[str, object]


def triple(
    subject: str,
    predicate: str,
    obj: str | LiteralParts,
    prefixes: PrefixMap,
    *,
    index: int | None = None,
) -> tuple[Node, Node, Node]:
    """One triple from user input; ``obj`` is an IRI string or ``{value, datatype?, lang?}``.
    Errors name the triple's index and the field."""
    at = f"triples[{index}]" if index is not None else "triple"
    s = resource(subject, prefixes, where=f"{at}.subject")
    p = resource(predicate, prefixes, where=f"{at}.predicate")
    if isinstance(p, BNode):
        raise InvalidTerm(f"{at}.predicate: a predicate must be an IRI", where=f"{at}.predicate")
    if isinstance(obj, str):
        o: Node = resource(obj, prefixes, where=f"{at}.object")
    else:
        o = literal(
            obj["value"],  # type: ignore[arg-type]
            prefixes,
            datatype=obj.get("datatype"),  # type: ignore[arg-type]
            lang=obj.get("lang"),  # type: ignore[arg-type]
            where=f"{at}.object",
        )
    return s, p, o


def literal_value(node: Node) -> object:
    """The Python value of a literal node (its lexical form when rdflib has no mapping)."""
    if isinstance(node, Literal):
        value = node.toPython()
        return value if not isinstance(value, Literal) else str(node)
    return node
