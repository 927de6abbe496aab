"""Arithmetic: is/2, comparison, succ/2, plus/3, between/3."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import (
    Gen,
    domain_error,
    inst_error,
    need_bound,
    need_int,
    type_error,
)
from artprof_server.query.library.registry import (
    define,
    deterministic,
    nondeterministic,
)
from artprof_server.query.terms import (
    Atom,
    Term,
    Var,
)


def _arith_compare(test: Callable[[Any, Any], bool]) -> Callable[[CallContext, Term, Term], bool]:
    def fn(ctx: CallContext, a: Term, c: Term) -> bool:
        return test(evaluate(a), evaluate(c))

    return fn


@deterministic("is", 2)
def _is(ctx: CallContext, result: Term, expr: Term) -> bool:
    value = evaluate(expr)
    if type(result) is Var:
        return ctx.unify_unguarded(result, value)
    return type(result) is type(value) and result == value


for name, test in (
    ("=:=", lambda x, y: x == y),
    ("=\\=", lambda x, y: x != y),
    ("<", lambda x, y: x < y),
    (">", lambda x, y: x > y),
    ("=<", lambda x, y: x <= y),
    (">=", lambda x, y: x >= y),
):
    define(name, 2, _arith_compare(test))


@deterministic("succ", 2)
def _succ(ctx: CallContext, x: Term, y: Term) -> bool:
    if type(x) is int:
        if x < 0:
            raise domain_error("not_less_than_zero", x)
        return ctx.unify(y, x + 1)
    if type(x) is not Var:
        raise type_error("integer", x)
    n = need_int(y)
    if n < 0:
        raise domain_error("not_less_than_zero", y)
    return n > 0 and ctx.unify(x, n - 1)


@deterministic("plus", 3)
def _plus(ctx: CallContext, x: Term, y: Term, z: Term) -> bool:
    # SWI-Prolog: integers only (type_error(integer, a), also for 1.5), no evaluation
    for given in (x, y, z):
        if type(given) is not Var and type(given) is not int:
            raise type_error("integer", given)
    # each is now a variable or an integer
    if type(x) is int and type(y) is int:
        return ctx.unify(z, x + y)
    if type(x) is int and type(z) is int:
        return ctx.unify(y, z - x)
    if type(y) is int and type(z) is int:
        return ctx.unify(x, z - y)
    raise inst_error()


@nondeterministic("between", 3)
def _between(ctx: CallContext, low: Term, high: Term, x: Term) -> Gen:
    lo = need_int(low)
    need_bound(high)
    if type(high) is Atom and high.name in ("inf", "infinite"):
        hi: float | int = math.inf
    else:
        hi = need_int(high)
    if type(x) is int:
        if lo <= x <= hi:
            yield
        return
    if type(x) is not Var:
        raise type_error("integer", x)
    i = lo
    unify = ctx.unify_unguarded
    while i <= hi:
        if unify(x, i):
            yield
        i += 1


# ------------------------------------------------------------------- lists
