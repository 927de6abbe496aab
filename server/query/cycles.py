"""Cyclic terms (rational trees): telling them apart, and writing them down.

Unification without occurs check makes them (``X = f(X)``), as in SWI-Prolog. Every cycle
passes through a variable binding (a :class:`~.terms.Struct` is immutable and can only
reach itself through a bound :class:`~.terms.Var`), and a walk that follows bindings
without remembering where it has been never ends. This module remembers: by the
identity of each compound, which the walk keeps alive, so ``id`` is a sound key.

* :func:`written_form` -- the finite form the writer prints, SWI-Prolog's
  ``@(Skeleton, [V=Value, ...])`` (``X = f(X)`` is written ``@(_1,[_1=f(_1)])``);
* :func:`unify_rational` -- unification that ends on rational trees;
* :func:`occurs_in` -- the occurs check of ``unify_with_occurs_check/2``.

The walks that terms.py needs itself (:func:`~.terms.is_acyclic`, what ``assertz/1``
checks; :func:`~.terms.factorize`, which copying and the writer use) live there.

All are iterative (a long list needs no Python stack) and held to the running step's
limits like every term walk (:func:`~.memory.check_limits`).
"""

from __future__ import annotations

from artprof_server.query import memory
from artprof_server.query.memory import WALK_MASK
from artprof_server.query.terms import (
    LIST_FUNCTOR,
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    deref,
    factorize,
)

__all__ = ["occurs_in", "unify_rational", "written_form"]


def unify_rational(
    a: Term, b: Term, pending: list[tuple[Term, Term]], trail: list[Var] | None
) -> bool:
    """Go on with a unification that has run long (``Machine.unify`` hands it over):
    ``a`` and ``b`` next, then the ``pending`` pairs, binding as the machine does
    (trailed when ``trail`` is given). A pair of compounds met again is not unified
    again: that is where a cycle closes, and it makes two rational trees unify
    (``X = f(X), Y = f(Y), X = Y``) as in SWI-Prolog instead of running forever."""
    seen: set[tuple[int, int]] = set()
    pending.append((a, b))
    steps = 0
    while pending:
        steps += 1
        if not steps & WALK_MASK:
            memory.check_limits()
        x, y = pending.pop()
        x = deref(x)
        y = deref(y)
        if x is y:
            continue
        if type(x) is Var:
            x.ref = y
            if trail is not None:
                trail.append(x)
        elif type(y) is Var:
            y.ref = x
            if trail is not None:
                trail.append(y)
        elif type(x) is Struct:
            if type(y) is not Struct or x.name != y.name or len(x.args) != len(y.args):
                return False
            pair = (id(x), id(y))
            if pair not in seen:
                seen.add(pair)
                pending.extend(zip(reversed(x.args), reversed(y.args), strict=True))
        elif type(x) is not type(y) or type(x) is Atom or x != y:
            return False
    return True


def occurs_in(var: Var, term: Term) -> bool:
    """Whether following ``term``'s bindings reaches ``var`` (bound or not): what
    ``unify_with_occurs_check/2`` asks of each variable its unification bound. A
    compound is walked once, so a cyclic ``term`` ends too."""
    stack = [term]
    walked: set[int] = set()
    steps = 0
    while stack:
        steps += 1
        if not steps & WALK_MASK:
            memory.check_limits()
        x = stack.pop()
        while type(x) is Var:
            if x is var:
                return True
            if x.ref is None:
                break
            x = x.ref
        if type(x) is Struct and id(x) not in walked:
            walked.add(id(x))
            stack.extend(x.args)
    return False


def written_form(term: Term, *, named: bool = False, as_atoms: bool = False) -> Term:
    """What the writer prints for ``term``: the term itself when it is finite, else
    SWI-Prolog's ``@(Skeleton, [V=Value, ...])`` (:func:`factorize`). Each ``V`` is a
    fresh variable; ``named``: ``'$VAR'(-1)``, ``'$VAR'(-2)`` ..., which a writer with
    numbervars prints ``S_1``, ``S_2`` ... as SWI-Prolog's ``write/1`` does;
    ``as_atoms``: the atoms ``'_S1'``, ``'_S2'`` ... (an error body must read the same
    on every run, and names its other variables ``_``)."""
    skeleton, bindings = factorize(term)
    if not bindings:
        return term
    for number, (var, _) in enumerate(bindings, 1):
        # variables of this copy only: bound without a trail
        if as_atoms:
            var.ref = Atom(f"_S{number}")
        elif named:
            var.ref = Struct("$VAR", (-number,))
    listed: Term = NIL
    for var, value in reversed(bindings):
        listed = Struct(LIST_FUNCTOR, (Struct("=", (var, value)), listed))
    return Struct("@", (skeleton, listed))
