"""The clause database: predicates as copy-on-write tuples of compiled clauses.

As in SWI-Prolog, a predicate is *static* or *dynamic*. Clauses consulted from a rule
file or ``POST /rules`` are static: ``assert``/``retract`` on them raise
``permission_error(modify, static_procedure, Name/Arity)`` and the clauses stay. A
predicate created by ``assertz``/``asserta``/``retractall`` or declared ``:- dynamic`` is
dynamic. Built-ins and library predicates are static. Every write here also asks the
query's role (:func:`artprof_server.access.demand`): a read token's goal cannot change
the clause database even through a goal built at run time.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Container, Iterator
from contextlib import contextmanager
from threading import get_ident
from typing import Any

from artprof_server.access import Role, demand
from artprof_server.errors import PermissionDenied
from artprof_server.query import iso
from artprof_server.query.compile import Clause, clause_parts, compile_clause, head_key
from artprof_server.query.terms import Atom, Struct, Term, Var

__all__ = ["Database", "Pred", "indicator", "indicator_term"]


def indicator(key: tuple[str, int]) -> str:
    """``name/arity`` of a predicate key."""
    return f"{key[0]}/{key[1]}"


def indicator_term(key: tuple[str, int]) -> Term:
    """``Name/Arity`` as a term."""
    return Struct("/", (Atom(key[0]), key[1]))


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
        found = index.get((first.name, len(first.args)) if type(first) is Struct else first)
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


class Database:
    """The predicate table a query runs against, and the writes to it.

    ``preds`` is replaced, never mutated in place by a consult: swapping it publishes a
    consult at once. ``builtin_keys`` answers whether a name/arity is a built-in (they
    cannot be redefined); ``lock`` serialises writers across an engine's databases.
    """

    __slots__ = ("builtin_keys", "listeners", "lock", "preds", "recorders")

    def __init__(
        self,
        preds: dict[tuple[str, int], Pred],
        builtin_keys: Container[tuple[str, int]],
        lock: threading.RLock | None = None,
    ) -> None:
        self.preds = preds
        self.builtin_keys = builtin_keys
        self.lock = lock if lock is not None else threading.RLock()
        # Live subscriptions: who hears of a change to a predicate's clauses (called
        # under ``lock`` after the change, with the predicate's key), and per thread the
        # keys of the predicates a recording evaluation called (``recording_calls``).
        self.listeners: list[Callable[[tuple[str, int]], None]] = []
        self.recorders: dict[int, set[tuple[str, int]]] = {}

    @contextmanager
    def recording_calls(self) -> Iterator[set[tuple[str, int]]]:
        """Record the key of every user predicate the calling thread calls inside the
        block (the machine calls :meth:`record`): a goal's answer can change with the
        clauses of those predicates (``assertz``/``retract`` on a dynamic one)."""
        keys: set[tuple[str, int]] = set()
        thread = get_ident()
        self.recorders[thread] = keys
        try:
            yield keys
        finally:
            del self.recorders[thread]

    def record(self, key: tuple[str, int]) -> None:
        keys = self.recorders.get(get_ident())
        if keys is not None:
            keys.add(key)

    def _changed(self, key: tuple[str, int]) -> None:
        for listener in self.listeners:
            listener(key)

    def fork(self, preds: dict[tuple[str, int], Pred]) -> Database:
        """A private database over ``preds`` sharing this one's built-ins and lock (a
        consult runs its directives against one before publishing it)."""
        return Database(preds, self.builtin_keys, self.lock)

    def without_source(self, source: str) -> dict[tuple[str, int], Pred]:
        """The predicate table with everything ``source`` defined removed."""
        new: dict[tuple[str, int], Pred] = {}
        for key, pred in self.preds.items():
            if source in pred.sources and not pred.library:
                kept = tuple(c for c in pred.clauses if c.source != source)
                if kept or (pred.dynamic and pred.sources - {source}):
                    new[key] = Pred(key, kept, pred.dynamic, sources=pred.sources - {source})
                continue
            new[key] = pred
        return new

    def check_definable(
        self, key: tuple[str, int], source: str | None = None, line: int | None = None
    ) -> None:
        """Raise InvalidInput when ``key`` is a built-in or a library predicate."""
        existing = self.preds.get(key)
        if key in self.builtin_keys or (existing is not None and existing.library):
            where = f" in {source}" if source else ""
            at = f" at line {line}" if line is not None else ""
            exc = iso.permission_error("modify", "static_procedure", indicator_term(key))
            exc.message = (
                f"No permission to modify static procedure `{indicator(key)}' "
                f"(a built-in){where}{at}"
            )
            exc.args = (exc.message,)
            exc.details.update(
                {
                    k: v
                    for k, v in (("predicate", indicator(key)), ("source", source), ("line", line))
                    if v is not None
                }
            )
            raise exc

    def abolish(self, key: tuple[str, int]) -> None:
        """``abolish/1``: forget every clause of ``key`` (a built-in may not be)."""
        with self.lock:
            self.check_definable(key)
            if self.preds.pop(key, None) is not None:
                self._changed(key)

    def check_modifiable(self, key: tuple[str, int]) -> None:
        """Raise PermissionDenied unless ``key`` is dynamic or not defined at all (what
        assert, retract and retractall may change)."""
        pred = self.preds.get(key)
        static = key in self.builtin_keys or (
            pred is not None and (pred.library or not pred.dynamic)
        )
        if static:
            name = indicator(key)
            raise iso.with_ball(
                PermissionDenied(
                    f"No permission to modify static procedure `{name}'", predicate=name
                ),
                Struct(
                    "permission_error",
                    (Atom("modify"), Atom("static_procedure"), indicator_term(key)),
                ),
            )

    def assert_clause(self, term: Term, front: bool = False) -> None:
        """``assertz/1`` (``front=True``: ``asserta/1``)."""
        clause = compile_clause(term, "<assert>")
        key = head_key(clause_parts(term)[0])
        demand(Role.WRITE, "changing the clause database")
        with self.lock:
            preds = self.preds
            self.check_modifiable(key)
            pred = preds.get(key)
            if pred is None:
                preds[key] = Pred(key, (clause,), dynamic=True)
            else:
                clauses = (clause, *pred.clauses) if front else (*pred.clauses, clause)
                preds[key] = pred.with_clauses(clauses, dynamic=True)
            self._changed(key)

    def declare_dynamic(self, key: tuple[str, int], source: str = "<dynamic>") -> None:
        """``dynamic/1``: ``key`` exists (possibly without clauses) and may be changed.
        A static predicate with clauses may only be made dynamic by the file that
        defines it (its own ``:- dynamic`` directive)."""
        demand(Role.WRITE, "changing the clause database")
        with self.lock:
            preds = self.preds
            self.check_definable(key)
            pred = preds.get(key)
            if pred is None:
                preds[key] = Pred(key, (), dynamic=True, sources=frozenset({source}))
            elif not pred.dynamic:
                if pred.clauses and source not in pred.sources:
                    self.check_modifiable(key)  # raises: another source's static code
                preds[key] = Pred(key, pred.clauses, True, sources=pred.sources | {source})

    def remove_clause(self, key: tuple[str, int], clause: Clause) -> bool:
        """Remove one stored clause; False when it is already gone."""
        demand(Role.WRITE, "changing the clause database")
        with self.lock:
            preds = self.preds
            self.check_modifiable(key)
            pred = preds.get(key)
            if pred is None or clause not in pred.clauses:
                return False
            kept = tuple(c for c in pred.clauses if c is not clause)
            preds[key] = Pred(key, kept, True, sources=pred.sources)
            self._changed(key)
            return True
