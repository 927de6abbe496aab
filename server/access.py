"""Who may do what: bearer tokens, their roles, and the role a query goal needs.

Three roles, each allowing everything the one before it does:

* ``read``: every GET, ``POST /query`` and ``/queries`` whose goal has no side effects,
  SPARQL queries;
* ``write``: also triples, detections, plans, goals that change the knowledge base or the
  clause database (``rdf_assert``, ``assertz``, ``retract``, ...);
* ``admin``: also ontologies, rules, graphs, perception services, prefixes, finishing
  every open query.

Tokens are held as SHA-256 digests: a token is looked up by its digest, so neither a log
line nor the time a lookup takes says anything about the tokens configured.

A query's goal is checked before it runs (:mod:`artprof_server.goal_effects`): the goal
and every clause of every user predicate it can reach are searched for built-ins with
side effects. A goal built at run time (``atom_to_term(A, G, _), call(G)``) escapes that
search, so the write paths themselves also check the role of the query running in this
thread (:func:`acting_as`, :func:`demand`).
"""

from __future__ import annotations

import contextlib
import enum
import hashlib
from collections.abc import Iterable, Iterator, Mapping
from contextvars import ContextVar
from dataclasses import dataclass

from artprof_server.errors import Forbidden, Unauthenticated


class Role(enum.Enum):
    """A token's role; ``a.allows(b)`` when ``a`` may do everything ``b`` may."""

    READ = "read"
    WRITE = "write"
    ADMIN = "admin"

    @property
    def rank(self) -> int:
        return _RANKS[self]

    def allows(self, needed: Role) -> bool:
        return _RANKS[self] >= _RANKS[needed]


_RANKS = {Role.READ: 1, Role.WRITE: 2, Role.ADMIN: 3}


def strongest(roles: Iterable[Role]) -> Role:
    return max(roles, key=lambda r: r.rank, default=Role.READ)


@dataclass(frozen=True)
class Principal:
    """The caller of a request: its role and a stable, non-secret owner name (the same
    for every request with the same token; queries it opens belong to it)."""

    role: Role
    owner: str


# Every caller when no token is configured (a loopback-only or explicitly open server).
ANONYMOUS = Principal(Role.ADMIN, "anonymous")


def _digest(token: str) -> bytes:
    return hashlib.sha256(token.encode("utf-8")).digest()


class TokenTable:
    """The configured tokens. ``authenticate`` turns a bearer token into a Principal."""

    def __init__(self, roles: Mapping[str, Role]) -> None:
        self._by_digest: dict[bytes, Principal] = {}
        for token, role in roles.items():
            digest = _digest(token)
            self._by_digest[digest] = Principal(Role(role), f"token-{digest.hex()[:16]}")

    def __bool__(self) -> bool:
        return bool(self._by_digest)

    def __repr__(self) -> str:  # never the tokens themselves
        return f"TokenTable({len(self._by_digest)} tokens)"

    def authenticate(self, token: str | None) -> Principal:
        """The caller holding ``token``; ANONYMOUS when no token is configured.
        Raises Unauthenticated for a missing or unknown token (the message never
        repeats what was sent)."""
        if not self._by_digest:
            return ANONYMOUS
        if not token:
            raise Unauthenticated("a bearer token is needed: Authorization: Bearer <token>")
        principal = self._by_digest.get(_digest(token))
        if principal is None:
            raise Unauthenticated("the bearer token is not one this server knows")
        return principal


def require(principal: Principal, needed: Role, what: str) -> None:
    """Raise Forbidden (naming the role needed) unless ``principal`` has ``needed``."""
    if not principal.role.allows(needed):
        raise Forbidden(
            f"{what} needs the {needed.value} role; this token has the {principal.role.value} role",
            required_role=needed.value,
            role=principal.role.value,
        )


# ------------------------------------------------------------ run-time guard

_acting: ContextVar[Role | None] = ContextVar("artprof_acting_role", default=None)


@contextlib.contextmanager
def acting_as(role: Role) -> Iterator[None]:
    """Run the block (a query step, in this thread) with the rights of ``role``."""
    token = _acting.set(role)
    try:
        yield
    finally:
        _acting.reset(token)


def acting_allows(needed: Role) -> bool:
    """Whether the role this thread acts with (if any, see :func:`acting_as`) has
    ``needed``; True outside such a block."""
    acting = _acting.get()
    return acting is None or acting.allows(needed)


def demand(needed: Role, what: str) -> None:
    """Called by every write path of the core: raise Forbidden when a query running
    with a lower role (see :func:`acting_as`) reached it. Outside a query (an HTTP
    route that checked its role already, the planner, start-up) nothing is checked."""
    acting = _acting.get()
    if acting is not None and not acting.allows(needed):
        raise Forbidden(
            f"{what} needs the {needed.value} role; the query runs with the {acting.value} role",
            required_role=needed.value,
            role=acting.value,
        )
