"""Helpers the built-in families share: ISO-style errors, argument checks, text."""

from __future__ import annotations

from collections.abc import Iterator

from artprof_server.errors import InstantiationError, QuerySyntaxError, QueryTypeError
from artprof_server.query import parser as _parser
from artprof_server.query.arith import describe_type
from artprof_server.query.terms import (
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
)
from artprof_server.query.writer import format_float, term_to_text

Gen = Iterator[None]


# ----------------------------------------------------------------- errors


_describe = describe_type


def type_error(expected: str, culprit: Term) -> QueryTypeError:
    return QueryTypeError(
        f"Type error: `{expected}' expected, found `{term_to_text(culprit, True, 6)}' "
        f"({_describe(culprit)})",
        expected=expected,
    )


def inst_error() -> InstantiationError:
    return InstantiationError("Arguments are not sufficiently instantiated")


def need_bound(*terms: Term) -> None:
    for term in terms:
        if type(term) is Var:
            raise inst_error()


def need_int(term: Term) -> int:
    if type(term) is Var:
        raise inst_error()
    if type(term) is not int:
        raise type_error("integer", term)
    return term


def need_list(term: Term) -> list[Term]:
    items = list_to_python(term)
    if items is None:
        if type(deref(term)) is Var:
            raise inst_error()
        raise type_error("list", term)
    return items


def text_of(term: Term, what: str = "atomic") -> str:
    """The text of an atomic term (atom, string, number); errors otherwise."""
    t = type(term)
    if t is Atom:
        return term.name
    if t is str:
        return term
    if t is int:
        return str(term)
    if t is float:
        return format_float(term)
    if t is Var:
        raise inst_error()
    chars = list_to_python(term)
    if chars is not None and all(type(c) is Atom and len(c.name) == 1 for c in chars):
        return "".join(c.name for c in chars)
    if chars is not None and all(type(c) is int for c in chars):
        return "".join(chr(c) for c in chars)
    raise type_error(what, term)


def parse_number(text: str) -> int | float | None:
    stripped = text.strip()
    if not stripped:
        return None
    try:
        value = _parser.parse_term(stripped)
    except QuerySyntaxError:
        return None
    if type(value) is Struct and value.name in ("-", "+") and len(value.args) == 1:
        inner = deref(value.args[0])
        if type(inner) in (int, float):
            return -inner if value.name == "-" else inner
    return value if type(value) in (int, float) else None


# ------------------------------------------------------------ registration
