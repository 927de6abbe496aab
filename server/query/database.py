"""The clause database: predicates as copy-on-write tuples of compiled clauses."""

from __future__ import annotations

from typing import Any

from artprof_server.query.compile import Clause
from artprof_server.query.terms import Struct, Term, Var


def indicator(key: tuple[str, int]) -> str:
    return f"{key[0]}/{key[1]}"


class Pred:
    """A user predicate: an immutable tuple of clauses plus flags. Replaced, never
    mutated (copy-on-write), so a running call keeps the clauses it started with."""

    __slots__ = ("_index", "_var_clauses", "clauses", "dynamic", "key", "library", "sources")

    def __init__(
        self,
        key: tuple[str, int],
        clauses: tuple[Clause, ...],
        dynamic: bool = False,
        library: bool = False,
        sources: frozenset[str] = frozenset(),
    ) -> None:
        self.key = key
        self.clauses = clauses
        self.dynamic = dynamic
        self.library = library
        self.sources = sources | frozenset(c.source for c in clauses)
        self._index: dict[Any, tuple[Clause, ...]] | None = None
        self._var_clauses: tuple[Clause, ...] = ()

    def with_clauses(self, clauses: tuple[Clause, ...], dynamic: bool | None = None) -> Pred:
        return Pred(
            self.key,
            clauses,
            self.dynamic if dynamic is None else dynamic,
            self.library,
            frozenset(c.source for c in clauses) | (self.sources if self.dynamic else frozenset()),
        )

    def select(self, args: tuple[Term, ...]) -> tuple[Clause, ...]:
        """Candidate clauses for a call (first-argument indexing)."""
        clauses = self.clauses
        if len(clauses) < 2:
            return clauses
        first = args[0]
        while type(first) is Var:
            ref = first.ref
            if ref is None:
                return clauses
            first = ref
        index = self._index
        if index is None:
            index = self._build_index()
        t = type(first)
        found = index.get((first.name, len(first.args)) if t is Struct else first)
        return found if found is not None else self._var_clauses

    def _build_index(self) -> dict[Any, tuple[Clause, ...]]:
        keys = {c.key for c in self.clauses if c.key is not None}
        index = {
            # 1 and 1.0 share a bucket (equal dict keys): a superset, unification decides
            k: tuple(c for c in self.clauses if c.key is None or c.key == k)
            for k in keys
        }
        self._var_clauses = tuple(c for c in self.clauses if c.key is None)
        self._index = index
        return index


class _DB:
    """Holder of the current predicate table; swapping ``preds`` publishes a consult."""

    __slots__ = ("preds",)

    def __init__(self, preds: dict[tuple[str, int], Pred]) -> None:
        self.preds = preds


# ------------------------------------------------------------ machine goals
