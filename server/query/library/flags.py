"""Prolog flags: set_prolog_flag/2 and current_prolog_flag/2 (see
:mod:`artprof_server.query.flags` for the flags and their checks)."""

from __future__ import annotations

from collections.abc import Iterator

from artprof_server.query import iso
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.registry import deterministic, nondeterministic
from artprof_server.query.terms import Atom, Term, Var

__all__: list[str] = []


@deterministic("set_prolog_flag", 2)
def set_prolog_flag(ctx: CallContext, flag: Term, value: Term) -> bool:
    """Set a Prolog flag (double_quotes, unknown, occurs_check)."""
    ctx.flags.set(flag, value)
    return True


@nondeterministic("current_prolog_flag", 2)
def current_prolog_flag(ctx: CallContext, flag: Term, value: Term) -> Iterator[None]:
    """Enumerate or read the Prolog flags; an unknown flag name fails, as in SWI."""
    flags = ctx.flags
    if type(flag) is Atom:
        if flag.name in flags.names() and ctx.unify(value, flags.value(flag.name)):
            yield
        return
    if type(flag) is not Var:
        raise iso.type_error("atom", flag)
    for name in flags.names():
        if ctx.unify(flag, Atom(name)) and ctx.unify(value, flags.value(name)):
            yield
        ctx.undo()
