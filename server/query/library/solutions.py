"""SWI-Prolog's library(solution_sequences): ``limit/2``, ``offset/2``, ``call_nth/2``,
``distinct/1,2`` and ``order_by/2``.

Each runs its goal as ``call/1`` does (a cut inside is local) and changes which of its
solutions come out and in what order. All but ``order_by/2`` are lazy: a solution is
handed on as soon as the goal has it, so ``limit(1, G)`` stops ``G`` after its first
one. Counts are arithmetic, as SWI-Prolog evaluates them (``limit(2 + 1, G)``); the
errors are SWI-Prolog's.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterator
from functools import cmp_to_key

from artprof_server.query import iso, memory
from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import need_callable
from artprof_server.query.library.registry import nondeterministic
from artprof_server.query.memory import WALK_MASK
from artprof_server.query.order import compare, is_variant, variable_ages
from artprof_server.query.terms import (
    Atom,
    Struct,
    Term,
    Var,
    deref,
    is_acyclic,
    list_to_python,
    resolve,
    spine,
)

Gen = Iterator[None]


@nondeterministic("limit", 2)
def limit(ctx: CallContext, count: Term, goal: Term) -> Gen:
    """The first ``count`` solutions of ``goal`` (``infinite``: all of them); none when
    ``count`` is not above zero."""
    if type(count) is Atom and count.name == "infinite":
        need_callable(goal)
        yield from ctx.solutions(goal)
        return
    most = evaluate(count)
    if not most > 0:
        return
    need_callable(goal)
    for found, _ in enumerate(ctx.solutions(goal), 1):
        yield
        if found == most:
            return


@nondeterministic("offset", 2)
def offset(ctx: CallContext, count: Term, goal: Term) -> Gen:
    """The solutions of ``goal`` after its first ``count``."""
    skip = evaluate(count)
    if skip < 0:
        raise iso.domain_error("not_less_than_zero", count)
    need_callable(goal)
    seen = 0
    for _ in ctx.solutions(goal):
        if seen >= skip:
            yield
        else:
            seen += 1


@nondeterministic("call_nth", 2)
def call_nth(ctx: CallContext, goal: Term, nth: Term) -> Gen:
    """``goal``'s ``nth`` solution (an integer: that one only, then no more); with
    ``nth`` unbound, each solution with its number, from 1."""
    if type(nth) is int:
        if nth < 1:
            raise iso.domain_error("not_less_than_one", nth)
    elif type(nth) is not Var:
        raise iso.type_error("integer", nth)
    need_callable(goal)
    for found, _ in enumerate(ctx.solutions(goal), 1):
        if type(nth) is int:
            if found == nth:
                yield
                return
        elif ctx.unify(nth, found):
            yield


@nondeterministic("distinct", 1)
def distinct1(ctx: CallContext, goal: Term) -> Gen:
    """The solutions of ``goal`` that are no variant of an earlier one."""
    yield from _distinct(ctx, goal, goal)


@nondeterministic("distinct", 2)
def distinct2(ctx: CallContext, witness: Term, goal: Term) -> Gen:
    """The solutions of ``goal`` whose ``witness`` is no variant of an earlier one's."""
    yield from _distinct(ctx, witness, goal)


def _distinct(ctx: CallContext, witness: Term, goal: Term) -> Gen:
    need_callable(goal)
    keys: set[Hashable] = set()
    cyclic: list[Term] = []  # witnesses without a key: compared one by one
    for _ in ctx.solutions(goal):
        if is_acyclic(witness):
            key = variant_key(witness)
            if key in keys:
                continue
            keys.add(key)
        else:
            if any(is_variant(witness, earlier) for earlier in cyclic):
                continue
            cyclic.append(resolve(witness))
        yield


def variant_key(term: Term) -> Hashable:
    """A key equal for two acyclic terms exactly when they are variants (``=@=``): the
    term in prefix order, each variable by the order it first occurs in."""
    numbers: dict[Var, int] = {}
    key: list[Hashable] = []
    stack = [term]
    steps = 0
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
        t = deref(stack.pop())
        if type(t) is Var:
            key.append(("v", numbers.setdefault(t, len(numbers))))
        elif type(t) is Struct:
            key.append(("c", t.name, len(t.args)))
            stack.extend(reversed(t.args))
        elif type(t) is Atom:
            key.append(("a", t.name))
        elif type(t) is float:
            key.append(("f", t.hex()))  # -0.0 and 0.0 differ, and a NaN equals itself
        else:
            key.append((type(t).__name__, t))  # int or string
    return tuple(key)


@nondeterministic("order_by", 2)
def order_by(ctx: CallContext, specs: Term, goal: Term) -> Gen:
    """The solutions of ``goal`` sorted by the keys of ``specs``, a list of ``asc(K)``
    and ``desc(K)``: by the first key in the standard order of terms, ties by the next,
    and in the order ``goal`` gave them when every key is equal (duplicates stay)."""
    keys = _order_specs(specs)
    need_callable(goal)
    template = Struct("v", (goal, *(key for key, _ in keys)))
    found = [resolve(template) for _ in ctx.solve(goal)]
    if not found:
        return
    ages = variable_ages(found)  # fresh variables by age, as SWI-Prolog's sort sees them

    def ordered(a: Struct, b: Struct) -> int:
        for index, (_, ascending) in enumerate(keys, 1):
            order = compare(a.args[index], b.args[index], ages)
            if order:
                return order if ascending else -order
        return 0

    found.sort(key=cmp_to_key(ordered))
    for answer in found:
        if ctx.unify(goal, answer.args[0]):
            yield
        ctx.undo()


def _order_specs(specs: Term) -> list[tuple[Term, bool]]:
    """``order_by/2``'s specifications as (key, ascending) pairs."""
    if type(spine(specs)[1]) is Var:
        raise iso.instantiation_error()
    items = list_to_python(specs)  # None for an improper or a cyclic list
    if items is None:
        raise iso.type_error("list", specs)
    if not items:
        raise iso.domain_error("non_empty_list", specs)
    keys: list[tuple[Term, bool]] = []
    for item in items:
        item = deref(item)
        if type(item) is Var:
            raise iso.instantiation_error()
        if type(item) is Struct and len(item.args) == 1 and item.name in ("asc", "desc"):
            keys.append((item.args[0], item.name == "asc"))
        else:
            raise iso.domain_error("order_specifier", item)
    return keys
