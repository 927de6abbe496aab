"""The role a query goal needs, found before the goal runs (see :mod:`artprof_server.access`)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from artprof_server.access import Role
from artprof_server.query import Term
from artprof_server.query.cost import possible_calls

# ------------------------------------------------------ side effects of goals

# Built-ins with side effects and the role each needs. Every other built-in only reads.
# A built-in that writes the knowledge base, the clause database or the prefix table
# must be listed here (tests/server/test_access.py checks every registered built-in is
# classified, so a new one cannot be missed).
BUILTIN_ROLES: dict[tuple[str, int], Role] = {
    ("assert", 1): Role.WRITE,
    ("asserta", 1): Role.WRITE,
    ("assertz", 1): Role.WRITE,
    ("retract", 1): Role.WRITE,
    ("retractall", 1): Role.WRITE,
    ("abolish", 1): Role.WRITE,
    ("dynamic", 1): Role.WRITE,
    ("rdf_assert", 3): Role.WRITE,
    ("rdf_assert", 4): Role.WRITE,
    ("rdf_retract", 3): Role.WRITE,
    ("rdf_retract", 4): Role.WRITE,
    ("rdf_retractall", 3): Role.WRITE,
    ("rdf_retractall", 4): Role.WRITE,
    # asks a perception service and records what it saw
    ("comp_object_detect", 2): Role.WRITE,
    # Prolog flags are the engine's, shared by every client (double_quotes, unknown, ...)
    ("set_prolog_flag", 2): Role.ADMIN,
    ("rdf_register_prefix", 2): Role.ADMIN,
    ("rdf_register_prefix", 3): Role.ADMIN,
}


@dataclass(frozen=True)
class Effect:
    """The strongest role a goal needs and the built-in that needs it."""

    role: Role
    predicate: str | None = None


READ_ONLY = Effect(Role.READ)


class GoalAccess:
    """Finds the role a goal needs before it runs.

    Every compound and atom anywhere in the goal counts as a possible call (so
    ``G = assertz(x), call(G)`` is found, at the price of also counting a side-effect
    term used as plain data), and so does everything in the clauses of each user
    predicate reached that way. ``clauses_of(key)`` gives a user predicate's clauses
    as terms (empty for an unknown key).
    """

    def __init__(
        self,
        clauses_of: Callable[[tuple[str, int]], Iterable[Term]],
        roles: Mapping[tuple[str, int], Role] = BUILTIN_ROLES,
    ) -> None:
        self._clauses_of = clauses_of
        self._roles = roles

    def required_role(self, goal: Term) -> Effect:
        strongest_found = READ_ONLY
        for key, _term in possible_calls(goal, self._clauses_of):
            role = self._roles.get(key)
            if role is not None and role.rank > strongest_found.role.rank:
                strongest_found = Effect(role, f"{key[0]}/{key[1]}")
                if role is Role.ADMIN:
                    return strongest_found
        return strongest_found
