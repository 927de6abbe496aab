"""Prolog flags (``set_prolog_flag/2``, ``current_prolog_flag/2``), as SWI-Prolog has them.

One :class:`PrologFlags` per engine: like SWI's global flags, a change made by one query
is seen by the queries after it. Unknown flags raise ``domain_error(prolog_flag, F)``;
a bad value ``domain_error(F, V)`` (as SWI-Prolog); the read-only ones
``permission_error(modify, flag, F)``.
"""

from __future__ import annotations

from typing import Any

from artprof_server.query import iso
from artprof_server.query.terms import Atom, Term, Var

__all__ = ["PrologFlags"]

# SWI-Prolog's unbounded integers: the 64-bit limits it reports for these flags
MAX_INTEGER = 9223372036854775807
MIN_INTEGER = -9223372036854775808

# writable flag -> the values it accepts
_CHOICES: dict[str, tuple[str, ...]] = {
    "double_quotes": ("codes", "chars", "atom", "string"),
    "unknown": ("error", "fail", "warning"),
    "occurs_check": ("false", "true", "error"),
}
_READ_ONLY: dict[str, Term] = {
    "bounded": Atom("false"),
    "max_integer": MAX_INTEGER,
    "min_integer": MIN_INTEGER,
    "max_tagged_integer": (1 << 56) - 1,
    "min_tagged_integer": -(1 << 56),
}
# SWI-Prolog 7+ reads "text" as a string
_DEFAULTS = {"double_quotes": "string", "unknown": "error", "occurs_check": "false"}


class PrologFlags:
    """The flag values of one engine."""

    def __init__(self) -> None:
        self._values: dict[str, str] = dict(_DEFAULTS)

    @property
    def double_quotes(self) -> str:
        return self._values["double_quotes"]

    @property
    def unknown(self) -> str:
        return self._values["unknown"]

    @property
    def occurs_check(self) -> str:
        return self._values["occurs_check"]

    def names(self) -> list[str]:
        return [*self._values, *_READ_ONLY]

    def value(self, name: str) -> Term:
        if name in self._values:
            return Atom(self._values[name])
        if name in _READ_ONLY:
            return _READ_ONLY[name]
        raise iso.domain_error("prolog_flag", Atom(name))

    def set(self, flag: Term, value: Term) -> None:
        """``set_prolog_flag(flag, value)`` with SWI's checks."""
        if type(flag) is Var or type(value) is Var:
            raise iso.instantiation_error("set_prolog_flag/2")
        if type(flag) is not Atom:
            raise iso.type_error("atom", flag)
        name = flag.name
        if name in _READ_ONLY:
            raise iso.permission_error("modify", "flag", flag)
        choices = _CHOICES.get(name)
        if choices is None:
            raise iso.domain_error("prolog_flag", flag)
        if type(value) is not Atom:
            raise iso.type_error("atom", value)
        if value.name not in choices:
            raise iso.domain_error(name, value)
        self._values[name] = value.name

    def snapshot(self) -> dict[str, Any]:
        return dict(self._values)

    def restore(self, saved: dict[str, Any]) -> None:
        self._values = dict(saved)
