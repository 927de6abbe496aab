"""System predicates: time and statistics."""

from __future__ import annotations

import time

from artprof_server.query import iso
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import (
    need_bound,
)
from artprof_server.query.library.registry import (
    deterministic,
)
from artprof_server.query.terms import (
    Atom,
    Term,
    Var,
    make_list,
    resolve,
)


@deterministic("get_time", 1)
def _get_time(ctx: CallContext, t: Term) -> bool:
    return ctx.unify(t, time.time())


@deterministic("statistics", 2)
def _statistics(ctx: CallContext, key: Term, value: Term) -> bool:
    need_bound(key)
    name = key.name if type(key) is Atom else ""
    if name in ("cputime", "process_cputime"):
        return ctx.unify(value, time.process_time())
    if name in ("runtime", "walltime", "real_time"):
        ms = int((time.process_time() if name == "runtime" else time.time()) * 1000)
        return ctx.unify(value, make_list([ms, 0]))
    raise iso.domain_error("statistics_key", key)


def _global_key(key: Term) -> str:
    if type(key) is Var:
        raise iso.instantiation_error()
    if type(key) is not Atom:
        raise iso.type_error("atom", key)
    return key.name


@deterministic("nb_setval", 2)
def _nb_setval(ctx: CallContext, key: Term, value: Term) -> bool:
    """A global variable of the running query (SWI's are the thread's: here one query's
    never reaches another client's)."""
    ctx.global_variables[_global_key(key)] = resolve(value)
    return True


@deterministic("nb_getval", 2)
def _nb_getval(ctx: CallContext, key: Term, value: Term) -> bool:
    name = _global_key(key)
    found = ctx.global_variables.get(name)
    if found is None:
        raise iso.existence_error("variable", key)
    return ctx.unify(value, found)
