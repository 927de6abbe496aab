"""The one table of standard built-ins.

Each family module defines its built-ins as module-level functions and registers them
here with a decorator when it is imported::

    @deterministic("atom_length", 2)
    def atom_length(ctx: CallContext, atom: Term, length: Term) -> bool: ...

:func:`install` copies the table into an engine's :class:`Builtins` (every engine gets
the same standard library; other packages register their own predicates straight into
``engine.builtins``). A name/arity defined twice is a programming error and raises at
import time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from artprof_server.query.builtins import Builtins, EnumeratorFn

__all__ = [
    "STANDARD",
    "Definition",
    "define",
    "deterministic",
    "enumerator",
    "install",
    "nondeterministic",
]

Fn = TypeVar("Fn", bound=Callable[..., Any])


@dataclass(frozen=True)
class Definition:
    """One standard built-in: ``name/arity`` implemented by ``fn``."""

    name: str
    arity: int
    fn: Callable[..., Any]
    nondeterministic: bool


STANDARD: dict[tuple[str, int], Definition] = {}
ENUMERATORS: dict[tuple[str, int], EnumeratorFn] = {}


def define(
    name: str, arity: int, fn: Callable[..., Any], *, nondeterministic: bool = False
) -> None:
    """Add ``fn`` as ``name/arity`` to the table (the decorators call this)."""
    key = (name, arity)
    if key in STANDARD:
        raise ValueError(f"standard built-in {name}/{arity} is defined twice")
    STANDARD[key] = Definition(name, arity, fn, nondeterministic)


def deterministic(name: str, arity: int) -> Callable[[Fn], Fn]:
    """Decorator: ``fn(ctx, *args) -> bool``."""

    def decorate(fn: Fn) -> Fn:
        define(name, arity, fn)
        return fn

    return decorate


def nondeterministic(name: str, arity: int) -> Callable[[Fn], Fn]:
    """Decorator: a generator function ``fn(ctx, *args)`` yielding once per solution."""

    def decorate(fn: Fn) -> Fn:
        define(name, arity, fn, nondeterministic=True)
        return fn

    return decorate


def enumerator(name: str, arity: int) -> Callable[[EnumeratorFn], EnumeratorFn]:
    """Decorator: the bulk fast path of an already defined built-in (see
    :meth:`Builtins.enumerator`)."""

    def decorate(fn: EnumeratorFn) -> EnumeratorFn:
        if (name, arity) not in STANDARD:
            raise ValueError(f"define {name}/{arity} before its enumerator")
        ENUMERATORS[(name, arity)] = fn
        return fn

    return decorate


def install(builtins: Builtins) -> None:
    """Register every standard built-in (and its enumerator) into ``builtins``."""
    for definition in STANDARD.values():
        builtins.register(
            definition.name,
            definition.arity,
            definition.fn,
            nondeterministic=definition.nondeterministic,
        )
    for (name, arity), fn in ENUMERATORS.items():
        builtins.enumerator(name, arity)(fn)
