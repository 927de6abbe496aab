"""Helpers the built-in families share: ISO-style errors, argument checks, text."""

from __future__ import annotations

from collections.abc import Iterator

from artprof_server.errors import InstantiationError, QuerySyntaxError, ResourceLimitExceeded
from artprof_server.query import iso
from artprof_server.query import parser as _parser
from artprof_server.query.terms import (
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_end,
    list_to_python,
)
from artprof_server.query.writer import format_float

Gen = Iterator[None]


# ----------------------------------------------------------------- errors


type_error = iso.type_error
domain_error = iso.domain_error


def inst_error() -> InstantiationError:
    return iso.instantiation_error()


def need_bound(*terms: Term) -> None:
    for term in terms:
        if type(term) is Var:
            raise inst_error()


def need_callable(goal: Term) -> None:
    """A goal a built-in will call: an instantiation error when unbound, else a type
    error unless an atom or a compound (before anything runs, as in SWI-Prolog)."""
    if type(goal) is Var:
        raise inst_error()
    if type(goal) is not Atom and type(goal) is not Struct:
        raise type_error("callable", goal)


def need_int(term: Term) -> int:
    if type(term) is Var:
        raise inst_error()
    if type(term) is not int:
        raise type_error("integer", term)
    return term


def need_list(term: Term) -> list[Term]:
    """The items of a proper list; a partial list (``[a|_]``) is an instantiation error,
    anything else a type error, as in SWI-Prolog."""
    items = list_to_python(term)
    if items is None:
        if type(list_end(term)) is Var:
            raise inst_error()
        raise type_error("list", term)  # a cyclic list too, as in SWI-Prolog
    return items


def text_of(term: Term, what: str = "atomic") -> str:
    """The text of an atomic term (atom, string, number); errors otherwise."""
    if type(term) is Atom:
        return term.name
    if type(term) is str:
        return term
    if type(term) is int:
        return str(term)
    if type(term) is float:
        return format_float(term)
    if type(term) is Var:
        raise inst_error()
    if type(term) is Struct and term.name == "." and len(term.args) == 2:
        return text_of_list(term)
    raise type_error(what, term)


def text_of_list(term: Term) -> str:
    """The text of a list of one-char atoms or character codes, with SWI's errors: a
    partial list or an unbound element is an instantiation error."""
    items = list_to_python(term)
    if items is None:
        if type(list_end(term)) is Var:
            raise inst_error()
        raise type_error("list", term)  # a cyclic list too, as in SWI-Prolog
    out = []
    # The first element says which the list holds, characters or codes (not both); an
    # element that is not one is a type error naming that kind, as in SWI-Prolog.
    first = deref(items[0]) if items else None
    chars = type(first) is Atom and len(first.name) == 1
    for item in items:
        item = deref(item)
        if type(item) is Var:
            raise inst_error()
        if chars:
            if type(item) is not Atom or len(item.name) != 1:
                raise type_error("character", item)
            out.append(item.name)
        else:
            if type(item) is not int or not 0 <= item <= 0x10FFFF:
                raise type_error("character_code", item)
            out.append(chr(item))
    return "".join(out)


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
        if type(inner) is int or type(inner) is float:
            return -inner if value.name == "-" else inner
    return value if type(value) is int or type(value) is float else None


# ------------------------------------------------------------ registration


class TextLimit:
    """The longest atom or string a query may build at run time, in characters
    (``ARTPROF_MAX_ATOM_LENGTH``; one per process, set by the server at start). Atoms in
    the query text are bounded by the text's own limit; this bounds what atom_concat/3,
    atomic_list_concat/2,3, format/2,3, atom_codes/2, tab/1 ... make, checked from the
    parts' lengths *before* the text is built (CPython's string building holds the
    interpreter)."""

    def __init__(self, max_chars: int = 1024 * 1024) -> None:
        self.max_chars = max_chars

    def check(self, length: int) -> int:
        if length > self.max_chars:
            raise iso.with_ball(
                ResourceLimitExceeded(
                    f"Resource error: an atom or string of {length} characters is longer "
                    f"than max_atom_length ({self.max_chars}, ARTPROF_MAX_ATOM_LENGTH)",
                    limit=self.max_chars,
                ),
                Struct("resource_error", (Atom("max_atom_length"),)),
            )
        return length


text_limit = TextLimit()


def bounded(text: str) -> str:
    """``text``, if it is within the atom length bound (for texts built already)."""
    text_limit.check(len(text))
    return text
