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
    make_list,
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
