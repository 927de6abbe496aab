"""How much memory each query holds, and all open queries together (issue 10, item 5).

Memory is counted in *cells*: one binding on the query's trail, or one list cell a
built-in made (``make_list``: numlist/3, findall/3, atom_codes/2, length/2, msort/2 ...,
where a single call can build millions of them). One cell costs about 140 bytes of
CPython memory with its element (measured: ``numlist(1, 2000000, L)`` held 285 MB), so the
bounds are settings in cells (``ARTPROF_MAX_QUERY_CELLS``, ``ARTPROF_MAX_TOTAL_QUERY_CELLS``).

A built-in's list is charged *before* it is built, so a call that would pass a bound
raises ``resource_error`` without allocating it. What backtracking undoes is given back:
a charge made when the trail was ``t`` long is released once the query backtracks below
``t`` (the binding that held the list is undone then), so a failure-driven loop building
small lists runs as long as it likes. The total over every open query (an incremental
query keeps its machine, and so its lists, between steps) is summed from the live
accounts; a query whose growth would pass it is the one stopped.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Any

from artprof_server.errors import ResourceLimitExceeded

# A charge this large checks the total at once; smaller ones wait for the next check of
# the machine's limits (every few hundred inferences), which keeps make_list cheap.
_CHECK_TOTAL_FROM = 10_000

_current = threading.local()


class _Marker:
    """A trail entry that binds nothing (see :meth:`MemoryAccount.charge`)."""

    __slots__ = ("ref",)

    def __init__(self) -> None:
        self.ref = None


class MemoryPool:
    """The bounds, and every open query's account (weakly: a dropped query drops out)."""

    def __init__(self, max_query_cells: int, max_total_cells: int) -> None:
        self.max_query_cells = max_query_cells
        self.max_total_cells = max_total_cells
        self._accounts: weakref.WeakSet[MemoryAccount] = weakref.WeakSet()
        self._lock = threading.Lock()

    def open(self, trail: list[Any]) -> MemoryAccount:
        account = MemoryAccount(self, trail)
        with self._lock:
            self._accounts.add(account)
        return account

    def close(self, account: MemoryAccount) -> None:
        with self._lock:
            self._accounts.discard(account)

    def total(self) -> int:
        """Cells every open query holds now."""
        with self._lock:
            accounts = list(self._accounts)
        return sum(account.held for account in accounts)


class MemoryAccount:
    """One query's cells: its trail's length plus the lists built-ins made for it."""

    __slots__ = ("__weakref__", "built", "fixed", "kept", "marks", "pool", "trail")

    def __init__(self, pool: MemoryPool, trail: list[Any]) -> None:
        # the machine's trail of variables, where markers stand in for variables (both
        # have the ``ref`` that undoing resets): typed as loosely as it is used
        self.pool = pool
        self.trail = trail
        self.built = 0  # cells of the lists in ``marks``
        self.fixed = 0  # cells of lists no backtracking can undo any more (after a cut)
        self.kept = 0  # cells of solutions computed and kept (never given back)
        # (trail length just after the charge's marker, cells): released when the trail
        # is undone below it
        self.marks: list[tuple[int, int]] = []

    @property
    def held(self) -> int:
        return self.built + self.fixed + self.kept + len(self.trail)

    def keep(self, solution: object) -> None:
        """Count a solution the server keeps (an all-solutions query's buffer, a one-shot
        query's answer being collected) at its encoded size, then check the bounds."""
        self.kept += encoded_cells(solution)
        self.check()

    def charge(self, cells: int) -> None:
        """Count ``cells`` about to be built; refuse them if a bound would be passed."""
        self._release()
        held = self.held + cells
        if held > self.pool.max_query_cells:
            raise _too_much(
                f"the query would hold more than {self.pool.max_query_cells} cells "
                "(bindings and list cells; ARTPROF_MAX_QUERY_CELLS)",
                "max_query_cells",
                self.pool.max_query_cells,
            )
        if cells >= _CHECK_TOTAL_FROM:
            self._check_total(cells)
        self.built += cells
        # A marker on the trail: backtracking to any choicepoint older than this charge
        # undoes the trail below it (and so the binding that will hold the list), one
        # made later does not. (Undoing sets its ``ref`` to None, as for a variable.)
        self.trail.append(_Marker())
        self.marks.append((len(self.trail), cells))

    def commit(self) -> None:
        """A cut removed every choicepoint and the machine cleared its trail: nothing
        can undo the bindings any more, so what they hold stays counted."""
        self.fixed += self.built
        self.built = 0
        self.marks.clear()

    def check(self) -> None:
        """The machine's periodic check: give back what backtracking undid, then hold the
        query to both bounds."""
        self._release()
        if self.held > self.pool.max_query_cells:
            raise _too_much(
                f"the query holds more than {self.pool.max_query_cells} cells "
                "(bindings and list cells; ARTPROF_MAX_QUERY_CELLS)",
                "max_query_cells",
                self.pool.max_query_cells,
            )
        self._check_total(0)

    def close(self) -> None:
        self.built = self.fixed = self.kept = 0
        self.marks.clear()
        self.pool.close(self)

    def _release(self) -> None:
        marks = self.marks
        if marks:
            depth = len(self.trail)
            while marks and marks[-1][0] > depth:  # the marker itself was undone
                self.built -= marks.pop()[1]

    def _check_total(self, extra: int) -> None:
        limit = self.pool.max_total_cells
        if self.pool.total() + extra > limit:
            raise _too_much(
                f"the open queries together would hold more than {limit} cells "
                "(ARTPROF_MAX_TOTAL_QUERY_CELLS): finish some, or wait",
                "max_total_query_cells",
                limit,
            )


def encoded_cells(value: object) -> int:
    """Cells of a JSON-encoded solution: one per value, list element or dict entry."""
    count, stack = 0, [value]
    while stack:
        item = stack.pop()
        count += 1
        if isinstance(item, list):
            stack.extend(item)
        elif isinstance(item, dict):
            stack.extend(item.values())
    return count


def _too_much(message: str, bound: str, limit: int) -> ResourceLimitExceeded:
    # error(resource_error(memory), _) is the term catch/3 sees and details.error reports
    # (artprof_server.query.iso maps every ResourceLimitExceeded without a ball to it)
    return ResourceLimitExceeded(message, limit=limit, bound=bound)


def charge(cells: int) -> None:
    """Charge the running query (if this thread runs one) for ``cells`` new cells."""
    account = getattr(_current, "account", None)
    if account is not None:
        account.charge(cells)


Running = tuple[MemoryAccount | None, Callable[[], None] | None]


def enter(account: MemoryAccount | None, check: Callable[[], None] | None = None) -> Running:
    """Make ``account`` the one this thread's built-ins charge, and ``check`` (the
    running machine's limit check) the one :func:`check_limits` calls; returns the
    previous pair, for :func:`leave`."""
    previous = (getattr(_current, "account", None), getattr(_current, "check", None))
    _current.account = account
    _current.check = check
    return previous


def leave(previous: Running) -> None:
    _current.account, _current.check = previous


# How many steps a term walk takes between two limit checks: a cyclic term (X = f(X))
# makes a walk of ==/2, compare/3, ground/1, length/2 ... endless, and one call of a
# built-in never returns to the machine, which checks between calls.
WALK_CHECK_EVERY = 1024
WALK_MASK = WALK_CHECK_EVERY - 1  # ``not steps & WALK_MASK``: every WALK_CHECK_EVERY steps


def check_limits() -> None:
    """Hold the running step (if this thread runs one) to its limits now: its time
    limit, its cancellation (QueryManager.finish) and its memory bounds. Called every
    :data:`WALK_CHECK_EVERY` steps by the built-ins' term walks."""
    check = getattr(_current, "check", None)
    if check is not None:
        check()
