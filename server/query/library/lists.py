"""List built-ins written in Python (the rest are Prolog, in the prelude)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from artprof_server.query import iso, memory
from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import (
    Gen,
    need_bound,
    need_int,
    need_list,
    type_error,
)
from artprof_server.query.library.registry import (
    define,
    deterministic,
    nondeterministic,
)
from artprof_server.query.memory import WALK_MASK
from artprof_server.query.order import compare, sort_key, sort_unique
from artprof_server.query.terms import (
    LIST_FUNCTOR,
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
    make_list,
    spine,
)


@nondeterministic("length", 2)
def _length(ctx: CallContext, lst: Term, n: Term) -> Gen:
    count = 0
    t = lst
    steps = 0
    tortoise: Term | None = None  # Brent's cycle detection, as in terms.list_to_python
    power = lap = 1
    while True:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
        t = deref(t)
        if type(t) is Struct and t.name == LIST_FUNCTOR and len(t.args) == 2:
            if t is tortoise:
                raise type_error("list", lst)  # a cyclic list (SWI-Prolog's error too)
            if lap == power:
                tortoise, power, lap = t, power * 2, 0
            lap += 1
            count += 1
            t = t.args[1]
            continue
        break
    if type(n) is not Var and type(n) is not int:
        raise type_error("integer", n)
    if type(n) is int and n < 0:
        raise iso.domain_error("not_less_than_zero", n)
    if t is NIL:
        if ctx.unify(n, count):
            yield
        return
    if type(t) is not Var:
        raise type_error("list", lst)
    if type(n) is int:
        if n >= count:
            ctx.unify_unguarded(t, make_list([Var() for _ in range(n - count)]))
            yield
        return
    if type(n) is not Var:
        raise type_error("integer", n)
    if n is t:
        return  # length(L, L): no list is its own length (SWI fails too)
    k = count
    while True:
        if ctx.unify(t, make_list([Var() for _ in range(k - count)])) and ctx.unify(n, k):
            yield
        ctx.undo()
        ctx.check_time()
        k += 1


@deterministic("memberchk", 2)
def _memberchk(ctx: CallContext, x: Term, lst: Term) -> bool:
    t = lst
    steps = 0
    tortoise: Term | None = None
    power = lap = 1
    while True:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
        t = deref(t)
        if type(t) is Struct and t.name == LIST_FUNCTOR and len(t.args) == 2:
            if t is tortoise:
                raise type_error("list", lst)  # cyclic, and x is not in it (as SWI-Prolog)
            if lap == power:
                tortoise, power, lap = t, power * 2, 0
            lap += 1
            if ctx.unify(x, t.args[0]):
                return True
            t = t.args[1]
            continue
        if type(t) is Var:
            return ctx.unify(t, Struct(LIST_FUNCTOR, (x, Var())))
        return False


def _nth(base: int) -> Callable[[CallContext, Term, Term, Term], Gen]:
    def fn(ctx: CallContext, index: Term, lst: Term, elem: Term) -> Gen:
        if type(index) is int:
            i = index - base
            if i < 0:
                return
            t = deref(lst)
            while i > 0 and type(t) is Struct and t.name == LIST_FUNCTOR:
                t = deref(t.args[1])
                i -= 1
            if type(t) is Var:
                # a partial list grows to hold the index (SWI: nth0(0, L, x) gives [x|_])
                cells: Term = Struct(LIST_FUNCTOR, (elem, Var()))
                for _ in range(i):
                    cells = Struct(LIST_FUNCTOR, (Var(), cells))
                if ctx.unify(t, cells):
                    yield
                return
            if (
                i == 0
                and type(t) is Struct
                and t.name == LIST_FUNCTOR
                and ctx.unify(elem, t.args[0])
            ):
                yield
            return
        if type(index) is not Var:
            raise type_error("integer", index)
        t = deref(lst)
        i = base
        while type(t) is Struct and t.name == LIST_FUNCTOR:
            if not i & WALK_MASK:  # a cyclic list never ends (nor in SWI-Prolog): limits
                memory.check_limits()
            if ctx.unify(elem, t.args[0]) and ctx.unify(index, i):
                yield
            t = deref(t.args[1])
            i += 1

    return fn


define("nth0", 3, _nth(0), nondeterministic=True)
define("nth1", 3, _nth(1), nondeterministic=True)


@deterministic("$reverse", 2)
def _reverse(ctx: CallContext, lst: Term, rev: Term) -> bool:
    """reverse/2 of a proper list (the prelude's reverse/2 takes the others)."""
    return ctx.unify(rev, make_list(list(reversed(need_list(lst)))))


@deterministic("$skip_list", 3)
def _skip_list(ctx: CallContext, length: Term, lst: Term, tail: Term) -> bool:
    """``'$skip_list'(Length, List, Tail)``: how many list cells lead from ``List`` and
    the term they end in (``[]``, a variable, anything else; a cyclic list ends at one
    of its own cells), as SWI-Prolog's."""
    count, end = spine(lst)
    if end is None:
        end = deref(lst)
    return ctx.unify(length, count) and ctx.unify(tail, end)


@deterministic("$must_be_list", 1)
def _must_be_list(ctx: CallContext, lst: Term) -> bool:
    """True for a proper list; else SWI-Prolog's ``must_be(list, L)`` errors: an
    instantiation error for a partial list, a type error for any other term."""
    need_list(lst)
    return True


@deterministic("msort", 2)
def _msort(ctx: CallContext, lst: Term, out: Term) -> bool:
    return ctx.unify(out, make_list(sorted(need_list(lst), key=sort_key)))


@deterministic("sort", 2)
def _sort(ctx: CallContext, lst: Term, out: Term) -> bool:
    return ctx.unify(out, make_list(sort_unique(need_list(lst))))


@deterministic("sort", 4)
def _sort4(ctx: CallContext, key: Term, order: Term, lst: Term, out: Term) -> bool:
    k = need_int(key)
    need_bound(order)
    if type(order) is not Atom or order.name not in ("@<", "@>", "@=<", "@>="):
        raise iso.domain_error("order", order)
    items = need_list(lst)

    def key_of(item: Term) -> Term:
        if k == 0:
            return item
        item = deref(item)
        if type(item) is not Struct or k > len(item.args):
            raise type_error("compound", item)
        return item.args[k - 1]

    keyed = [(key_of(item), item) for item in items]
    descending = order.name in ("@>", "@>=")
    keyed.sort(key=lambda p: sort_key(p[0]), reverse=descending)
    if order.name in ("@<", "@>"):
        deduped: list[tuple[Term, Term]] = []
        for pair in keyed:
            if not deduped or compare(deduped[-1][0], pair[0]) != 0:
                deduped.append(pair)
        keyed = deduped
    return ctx.unify(out, make_list([item for _, item in keyed]))


@deterministic("keysort", 2)
def _keysort(ctx: CallContext, lst: Term, out: Term) -> bool:
    items = need_list(lst)
    pairs = []
    for item in items:
        if type(item) is not Struct or item.name != "-" or len(item.args) != 2:
            need_bound(item)
            raise type_error("pair", item)
        pairs.append(item)
    pairs.sort(key=lambda p: sort_key(p.args[0]))
    return ctx.unify(out, make_list(pairs))


@deterministic("list_to_set", 2)
def _list_to_set(ctx: CallContext, lst: Term, out: Term) -> bool:
    result: list[Term] = []
    seen: set[Any] = set()
    for item in need_list(lst):
        t = type(item)
        if t in (Atom, int, str, float):
            key = (t, item if t is not Atom else id(item))
            if key in seen:
                continue
            seen.add(key)
            result.append(item)
        elif not any(compare(item, r) == 0 for r in result):
            result.append(item)
    return ctx.unify(out, make_list(result))


def _numbers(lst: Term) -> list[int | float]:
    return [evaluate(x) for x in need_list(lst)]


@deterministic("sum_list", 2)
def _sum_list(ctx: CallContext, lst: Term, s: Term) -> bool:
    total: int | float = 0
    for v in _numbers(lst):
        total += v
    return ctx.unify(s, total)


define("sumlist", 2, _sum_list)


@deterministic("max_list", 2)
def _max_list(ctx: CallContext, lst: Term, m: Term) -> bool:
    values = _numbers(lst)
    return bool(values) and ctx.unify(m, _extreme(values, True))


@deterministic("min_list", 2)
def _min_list(ctx: CallContext, lst: Term, m: Term) -> bool:
    values = _numbers(lst)
    return bool(values) and ctx.unify(m, _extreme(values, False))


@deterministic("max_member", 2)
def _max_member(ctx: CallContext, m: Term, lst: Term) -> bool:
    items = need_list(lst)
    if not items:
        return False
    best = items[0]
    for item in items[1:]:
        if compare(item, best) > 0:
            best = item
    return ctx.unify(m, best)


@deterministic("min_member", 2)
def _min_member(ctx: CallContext, m: Term, lst: Term) -> bool:
    items = need_list(lst)
    if not items:
        return False
    best = items[0]
    for item in items[1:]:
        if compare(item, best) < 0:
            best = item
    return ctx.unify(m, best)


@deterministic("numlist", 3)
def _numlist(ctx: CallContext, low: Term, high: Term, out: Term) -> bool:
    lo, hi = need_int(low), need_int(high)
    # a range, not a list: make_list charges the query's memory before anything is built
    return lo <= hi and ctx.unify(out, make_list(range(lo, hi + 1)))


@deterministic("flatten", 2)
def _flatten(ctx: CallContext, lst: Term, out: Term) -> bool:
    result: list[Term] = []
    stack = [lst]
    steps = 0
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # a cyclic term never ends: held to the step's limits
            memory.check_limits()
        t = deref(stack.pop())
        if t is NIL:
            continue
        if type(t) is Struct and t.name == LIST_FUNCTOR and len(t.args) == 2:
            stack.append(t.args[1])
            stack.append(t.args[0])
        else:
            result.append(t)
    return ctx.unify(out, make_list(result))


@deterministic("pairs_keys_values", 3)
def _pkv(ctx: CallContext, pairs: Term, keys: Term, values: Term) -> bool:
    items = list_to_python(pairs)
    if items is not None:
        ks, vs = [], []
        for p in items:
            if type(p) is Struct and p.name == "-" and len(p.args) == 2:
                ks.append(p.args[0])
                vs.append(p.args[1])
            else:
                k, v = Var(), Var()
                if not ctx.unify(p, Struct("-", (k, v))):
                    return False
                ks.append(k)
                vs.append(v)
        return ctx.unify(keys, make_list(ks)) and ctx.unify(values, make_list(vs))
    ks2 = need_list(keys)
    vs2 = need_list(values)
    if len(ks2) != len(vs2):
        return False
    built = [Struct("-", (k, v)) for k, v in zip(ks2, vs2, strict=True)]
    return ctx.unify(pairs, make_list(built))


def _extreme(values: list[int | float], largest: bool) -> int | float:
    # as SWI's max/min arithmetic: of an equal integer and float (1, 1.0) the float
    best = values[0]
    for v in values[1:]:
        if ((v > best) if largest else (v < best)) or (v == best and type(v) is float):
            best = v
    return best
