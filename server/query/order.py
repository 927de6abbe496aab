"""The standard order of terms (``compare/3``, ``@<``, ``sort/2``, ``msort/2``).

Var < Number < String < Atom < Compound (as SWI-Prolog 9 orders them). Numbers compare
by value; an int and a float of equal value order the float first (SWI). Atoms and
strings compare by code points.
Compounds compare by arity, then name, then arguments left to right. Variables order
by age (creation), approximated by object identity.
"""

from __future__ import annotations

from functools import cmp_to_key

from artprof_server.query.terms import Atom, Struct, Term, Var, deref

__all__ = ["compare", "sort_key", "sort_unique", "term_equal"]


def _rank(t: type) -> int:
    if t is Var:
        return 0
    if t is int or t is float:
        return 1
    if t is str:
        return 3  # SWI-Prolog 9 puts strings before atoms (measured against swipl)
    if t is Atom:
        return 4
    return 5


def compare(a: Term, b: Term, var_rank: dict[Var, int] | None = None) -> int:
    """-1, 0 or 1 by the standard order. Iterative over the last argument, so long lists
    need no Python stack. ``var_rank`` orders the variables it holds by their number
    (their age, where the caller knows it) instead of their identity."""
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        x = deref(x)
        y = deref(y)
        if x is y:
            continue
        tx = type(x)
        ty = type(y)
        rx = _rank(tx)
        ry = _rank(ty)
        if rx != ry:
            return -1 if rx < ry else 1
        if rx == 1:
            if x != y:
                return -1 if x < y else 1
            if tx is not ty:
                return -1 if tx is float else 1
            continue
        if rx == 4:  # atoms
            if x.name != y.name:
                return -1 if x.name < y.name else 1
            continue
        if rx == 3:  # strings
            if x != y:
                return -1 if x < y else 1
            continue
        if rx == 0:
            if var_rank is not None and x in var_rank and y in var_rank:
                return -1 if var_rank[x] < var_rank[y] else 1
            return -1 if id(x) < id(y) else 1
        if len(x.args) != len(y.args):
            return -1 if len(x.args) < len(y.args) else 1
        if x.name != y.name:
            return -1 if x.name < y.name else 1
        stack.extend(zip(reversed(x.args), reversed(y.args), strict=True))
    return 0


def term_equal(a: Term, b: Term) -> bool:
    """``==/2``: identical terms (variables are equal only to themselves)."""
    return compare(a, b) == 0


sort_key = cmp_to_key(compare)


def is_struct(t: Term) -> bool:
    return type(t) is Struct


def sort_unique(items: list[Term]) -> list[Term]:
    """Standard order, duplicates (``==``) removed (``sort/2``)."""
    ordered = sorted(items, key=cmp_to_key(compare))
    out: list[Term] = []
    for item in ordered:
        if not out or compare(out[-1], item) != 0:
            out.append(item)
    return out
