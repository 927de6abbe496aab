"""SWI-Prolog's library(error) type checks: ``must_be/2`` and ``is_of_type/2``.

``is_of_type(Type, X)`` says whether ``X`` has the type; ``must_be(Type, X)`` succeeds
when it has and raises SWI-Prolog's error when it has not: an instantiation error when
``X`` is unbound (or, for a list type, holds an unbound tail or element),
``type_error(Type, X)`` otherwise (the element's own error for ``list(Of)``, ``chars``
and ``codes``), ``uninstantiation_error(X)`` for ``var``, and
``existence_error(type, Type)`` for a type it does not know (``is_of_type/2`` fails
for one). The types are SWI-Prolog's, but for ``encoding``, ``dict`` and ``type``.
"""

from __future__ import annotations

from collections.abc import Callable

from artprof_server.query import iso
from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import need_int, need_list
from artprof_server.query.library.registry import deterministic
from artprof_server.query.terms import (
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    deref,
    is_acyclic,
    is_ground,
    list_to_python,
    spine,
)

_MAX_CODE = 0x10FFFF


def _is_char(x: Term) -> bool:
    return type(x) is Atom and len(x.name) == 1


def _is_code(x: Term) -> bool:
    return type(x) is int and 0 <= x <= _MAX_CODE


def _all(items: list[Term] | None, test: Callable[[Term], bool]) -> bool:
    return items is not None and all(test(deref(item)) for item in items)


def _is_text(x: Term) -> bool:
    if type(x) is Atom or type(x) is str:
        return True
    items = list_to_python(x)
    return _all(items, _is_char) or _all(items, _is_code)


def _is_partial_list(x: Term) -> bool:
    end = spine(x)[1]
    return end is NIL or type(end) is Var


# the types named by an atom: Type -> whether X has it
_SIMPLE: dict[str, Callable[[Term], bool]] = {
    "any": lambda x: True,
    "atom": lambda x: type(x) is Atom,
    "symbol": lambda x: type(x) is Atom,
    "atomic": lambda x: type(x) in (Atom, int, float, str),
    "constant": lambda x: type(x) in (Atom, int, float, str),
    "callable": lambda x: type(x) is Atom or type(x) is Struct,
    "compound": lambda x: type(x) is Struct,
    "var": lambda x: type(x) is Var,
    "nonvar": lambda x: type(x) is not Var,
    "boolean": lambda x: type(x) is Atom and x.name in ("true", "false"),
    "integer": lambda x: type(x) is int,
    "rational": lambda x: type(x) is int,  # no rationals here: the integers
    "float": lambda x: type(x) is float,
    "number": lambda x: type(x) is int or type(x) is float,
    "positive_integer": lambda x: type(x) is int and x >= 1,
    "nonneg": lambda x: type(x) is int and x >= 0,
    "negative_integer": lambda x: type(x) is int and x <= -1,
    "string": lambda x: type(x) is str,
    "char": _is_char,
    "code": _is_code,
    "text": _is_text,
    "chars": lambda x: _all(list_to_python(x), _is_char),
    "codes": lambda x: _all(list_to_python(x), _is_code),
    "list": lambda x: list_to_python(x) is not None,
    "proper_list": lambda x: list_to_python(x) is not None,
    "list_or_partial_list": _is_partial_list,
    "acyclic": is_acyclic,
    "cyclic": lambda x: not is_acyclic(x),
}

# list types whose elements are checked one by one: Type -> the elements' type
_LISTS_OF = {"chars": Atom("char"), "codes": Atom("code")}


def _check_type(kind: Term) -> None:
    """Raise for an unbound type or one this does not know (the innermost, for a
    ``list(Of)``)."""
    if type(kind) is Var:
        raise iso.instantiation_error()
    if type(kind) is Struct and kind.name == "list" and len(kind.args) == 1:
        _check_type(deref(kind.args[0]))
    elif not _known(kind):
        raise iso.existence_error("type", kind)


def _known(kind: Term) -> bool:
    if type(kind) is Atom:
        return kind.name in _SIMPLE
    if type(kind) is Struct and kind.name == "list" and len(kind.args) == 1:
        return _known(deref(kind.args[0]))
    return type(kind) is Struct and (kind.name, len(kind.args)) in (("oneof", 1), ("between", 2))


def _has_type(kind: Term, x: Term, unifiable: Callable[[Term, Term], bool]) -> bool:
    """Whether ``x`` has the known type ``kind``."""
    if type(kind) is Atom:
        return _SIMPLE[kind.name](x)
    assert type(kind) is Struct
    if kind.name == "list":
        of = deref(kind.args[0])
        return _all(list_to_python(x), lambda item: _has_type(of, item, unifiable))
    if kind.name == "oneof":
        values = need_list(deref(kind.args[0]))
        return is_ground(x) and any(unifiable(x, value) for value in values)
    return _between(deref(kind.args[0]), deref(kind.args[1]), x)


def _between(low: Term, high: Term, x: Term) -> bool:
    """``between(Low, High)``: integers as between/3 takes them when ``Low`` is one (so
    ``High`` must be an integer or ``inf``), else numbers compared arithmetically."""
    if type(low) is int:
        if type(x) is not int:
            return False
        if type(high) is Atom and high.name in ("inf", "infinite"):
            return x >= low
        return low <= x <= need_int(high)
    if type(x) is not int and type(x) is not float:
        return False
    return evaluate(low) <= x <= evaluate(high)


@deterministic("is_of_type", 2)
def is_of_type(ctx: CallContext, kind: Term, x: Term) -> bool:
    """Whether ``x`` has type ``kind`` (an unknown type: false)."""
    if type(kind) is Var:
        raise iso.instantiation_error()
    return _known(kind) and _has_type(kind, x, ctx.can_unify)


@deterministic("must_be", 2)
def must_be(ctx: CallContext, kind: Term, x: Term) -> bool:
    """``x`` has type ``kind``, or the error that says why not (module docstring)."""
    _check_type(kind)
    if _has_type(kind, x, ctx.can_unify):
        return True
    raise _why_not(kind, x, ctx.can_unify)


def _why_not(kind: Term, x: Term, unifiable: Callable[[Term, Term], bool]) -> Exception:
    name = kind.name if type(kind) is Atom else None
    if name == "var":
        return iso.with_ball(iso.type_error("var", x), Struct("uninstantiation_error", (x,)))
    if name in ("cyclic", "acyclic"):
        return iso.domain_error(f"{name}_term", x)
    if type(x) is Var:
        return iso.instantiation_error()
    element: Term | None = _LISTS_OF.get(name) if name is not None else None
    if type(kind) is Struct and kind.name == "list":
        element = deref(kind.args[0])
    if element is not None:
        listed = Struct("list", (element,))  # chars and codes are list(char), list(code)
        if type(spine(x)[1]) is Var:
            return iso.instantiation_error()
        items = list_to_python(x)
        if items is None:
            return _type_error(listed, x)
        for item in items:
            item = deref(item)
            if not _has_type(element, item, unifiable):
                return _why_not(element, item, unifiable)
    if name in ("list", "text") and type(spine(x)[1]) is Var:
        return iso.instantiation_error()  # a partial list may still become one
    if name == "list_or_partial_list":
        return iso.type_error("list", x)
    return _type_error(kind, x)


def _type_error(kind: Term, x: Term) -> Exception:
    if type(kind) is Atom:
        return iso.type_error(kind.name, x)
    # a compound type (between(1, 5), oneof([a, b]), list(integer)) is the error's first
    # argument as it is
    name = kind.name if type(kind) is Struct else "type"
    return iso.with_ball(iso.type_error(name, x), Struct("type_error", (kind, x)))
