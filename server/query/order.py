"""The standard order of terms (``compare/3``, ``@<``, ``sort/2``, ``msort/2``).

Var < Number < String < Atom < Compound (as SWI-Prolog 9 orders them). Numbers compare
by value; an int and a float of equal value order the float first (SWI). Atoms and
strings compare by code points.
Compounds compare by arity, then name, then arguments left to right. Variables order
by age (creation), approximated by object identity. Cyclic terms compare as rational
trees (``X = f(X), Y = f(Y), X == Y`` holds), as in SWI-Prolog.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import cmp_to_key

from artprof_server.query import memory
from artprof_server.query.memory import WALK_MASK
from artprof_server.query.terms import Atom, Struct, Term, Var, deref, term_variables

__all__ = ["compare", "is_variant", "sort_key", "sort_unique", "subsumes", "term_equal"]


# The rank of each kind of term in the standard order; anything else (a compound) is 5.
_RANK: dict[type, int] = {Var: 0, int: 1, float: 1, str: 3, Atom: 4}
_COMPOUND_RANK = 5


def variable_ages(terms: Iterable[Term]) -> dict[Var, int]:
    """The variables of ``terms`` numbered by first occurrence: :func:`compare`'s
    ``var_rank`` for copies whose fresh variables should sort by age, as SWI-Prolog's
    sorts see a collected list's (bagof/3, order_by/2)."""
    ages: dict[Var, int] = {}
    for term in terms:
        for var in term_variables(term):
            ages.setdefault(var, len(ages))
    return ages


def compare(a: Term, b: Term, var_rank: dict[Var, int] | None = None) -> int:
    """-1, 0 or 1 by the standard order. Iterative over the last argument, so long lists
    need no Python stack. ``var_rank`` orders the variables it holds by their number
    (their age, where the caller knows it) instead of their identity."""
    rank = _RANK.get
    stack = [(a, b)]
    steps = 0
    # Pairs of compounds under comparison, once a walk is long enough to be worth it
    # (then from the start again): meeting a pair again means a cycle closed, and the
    # pair is taken as equal there (the order of rational trees SWI-Prolog's compare/3
    # gives; a walk of the first WALK_CHECK_EVERY steps pays nothing for it).
    seen: set[tuple[int, int]] | None = None
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
            if seen is None:
                # long enough to be a cycle: start again, remembering each pair
                seen, stack = set(), [(a, b)]
                continue
        x, y = stack.pop()
        # a cycle runs through a binding: only a pair reached through one is remembered
        bound = type(x) is Var or type(y) is Var
        x = deref(x)
        y = deref(y)
        if x is y:
            continue
        tx = type(x)
        ty = type(y)
        rx = rank(tx, _COMPOUND_RANK)
        ry = rank(ty, _COMPOUND_RANK)
        if rx != ry:
            return -1 if rx < ry else 1
        # Equal ranks: the type tests below only tell the checker what the rank said.
        if type(x) is Atom and type(y) is Atom:
            if x.name != y.name:
                return -1 if x.name < y.name else 1
            continue
        if (type(x) is int or type(x) is float) and (type(y) is int or type(y) is float):
            if x != y:
                return -1 if x < y else 1
            if tx is not ty:
                return -1 if tx is float else 1
            continue
        if type(x) is str and type(y) is str:
            if x != y:
                return -1 if x < y else 1
            continue
        if type(x) is Var and type(y) is Var:
            if var_rank is not None and x in var_rank and y in var_rank:
                return -1 if var_rank[x] < var_rank[y] else 1
            return -1 if id(x) < id(y) else 1
        if type(x) is not Struct or type(y) is not Struct:
            raise TypeError(f"not a term: {x!r}, {y!r}")
        if len(x.args) != len(y.args):
            return -1 if len(x.args) < len(y.args) else 1
        if x.name != y.name:
            return -1 if x.name < y.name else 1
        if seen is not None and bound:
            pair = (id(x), id(y))
            if pair in seen:
                continue
            seen.add(pair)
        stack.extend(zip(reversed(x.args), reversed(y.args), strict=True))
    return 0


def term_equal(a: Term, b: Term) -> bool:
    """``==/2``: identical terms (variables are equal only to themselves)."""
    return compare(a, b) == 0


sort_key = cmp_to_key(compare)


def sort_unique(items: list[Term]) -> list[Term]:
    """Standard order, duplicates (``==``) removed (``sort/2``)."""
    ordered = sorted(items, key=cmp_to_key(compare))
    out: list[Term] = []
    for item in ordered:
        if not out or compare(out[-1], item) != 0:
            out.append(item)
    return out


def is_variant(a: Term, b: Term) -> bool:
    """Whether ``a`` and ``b`` are equal up to a one-to-one renaming of variables
    (``=@=/2``); cyclic terms as rational trees, as :func:`compare` takes them."""
    forward: dict[Var, Var] = {}
    backward: dict[Var, Var] = {}
    stack = [(a, b)]
    steps = 0
    seen: set[tuple[int, int]] | None = None  # as in compare: a cycle closes there
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
            if seen is None:
                seen, stack, forward, backward = set(), [(a, b)], {}, {}
                continue
        x, y = stack.pop()
        x, y = deref(x), deref(y)
        if type(x) is Var or type(y) is Var:
            if type(x) is not Var or type(y) is not Var:
                return False
            if forward.setdefault(x, y) is not y or backward.setdefault(y, x) is not x:
                return False
            continue
        if type(x) is Struct:
            if type(y) is not Struct or x.name != y.name or len(x.args) != len(y.args):
                return False
            if seen is not None:
                pair = (id(x), id(y))
                if pair in seen:
                    continue
                seen.add(pair)
            stack.extend(zip(x.args, y.args, strict=True))
        elif type(x) is not type(y) or x != y:
            return False
    return True


def subsumes(general: Term, specific: Term) -> bool:
    """``subsumes_term/2`` (ISO): whether ``specific`` is an instance of ``general``,
    that is ``general = specific`` would bind no variable of ``specific``. A one-way
    match: a variable of ``general`` stands for one sub-term of ``specific`` (the same
    one, by ``==``, wherever it occurs), and may not be a variable of ``specific``
    standing for anything but itself. Nothing is bound."""
    own = set(term_variables(specific))
    matched: dict[Var, Term] = {}
    stack = [(general, specific)]
    steps = 0
    seen: set[tuple[int, int]] | None = None  # as in compare: a cycle closes there
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
            if seen is None:
                seen, stack, matched = set(), [(general, specific)], {}
                continue
        g, s = stack.pop()
        g, s = deref(g), deref(s)
        if type(g) is Var:
            if g in own and s is not g:
                return False  # it would bind a variable of the specific term
            earlier = matched.setdefault(g, s)
            if earlier is not s and compare(earlier, s) != 0:
                return False
            continue
        if type(s) is Var:
            return False
        if type(g) is Struct:
            if type(s) is not Struct or g.name != s.name or len(g.args) != len(s.args):
                return False
            if seen is not None:
                pair = (id(g), id(s))
                if pair in seen:
                    continue
                seen.add(pair)
            stack.extend(zip(g.args, s.args, strict=True))
        elif compare(g, s) != 0:
            return False
    return True
