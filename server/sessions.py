"""Open queries by id: json_prolog's query / next_solution / finish, without HTTP.

A :class:`QuerySession` wraps one engine query. In ``incremental`` mode solutions are
computed on demand, ``n`` at a time; in ``all`` mode (json_prolog's ALL_SOLUTIONS) every
solution is computed when the query is opened and then handed out in order. A session
is used by one caller at a time (its lock); a session unused for ``idle_timeout`` seconds
is closed and forgotten, as is every session when the manager closes.
"""

from __future__ import annotations

import itertools
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Literal

from artprof_server.errors import (
    QueryIdInUse,
    ResourceLimitExceeded,
    WrongQueryId,
)
from artprof_server.query import Engine, Query, encode_solution

QueryMode = Literal["incremental", "all"]
EncodedSolution = dict[str, Any]


@dataclass
class QuerySession:
    id: str
    text: str
    mode: QueryMode
    query: Query
    created: float = field(default_factory=time.monotonic)
    last_used: float = field(default_factory=time.monotonic)
    buffered: list[EncodedSolution] = field(default_factory=list)
    exhausted: bool = False
    lock: threading.Lock = field(default_factory=threading.Lock)

    def take(self, n: int) -> list[EncodedSolution]:
        """Up to ``n`` next solutions (fewer only when the query has no more)."""
        out: list[EncodedSolution] = []
        while len(out) < n and self.buffered:
            out.append(self.buffered.pop(0))
        while len(out) < n and not self.exhausted:
            solution = self.query.next_solution()
            if solution is None:
                self.exhausted = True
                self.query.close()
                break
            out.append(encode_solution(solution))
        return out


class QueryManager:
    """The open queries of one server."""

    def __init__(
        self,
        engine: Engine,
        *,
        idle_timeout: float = 300.0,
        max_open: int = 1000,
        max_solutions: int = 10000,
    ) -> None:
        self.engine = engine
        self.idle_timeout = idle_timeout
        self.max_open = max_open
        self.max_solutions = max_solutions
        self._sessions: dict[str, QuerySession] = {}
        self._lock = threading.Lock()
        self._counter = itertools.count(1)

    def __len__(self) -> int:
        return len(self._sessions)

    def open(
        self, text: str, query_id: str | None = None, mode: QueryMode = "incremental"
    ) -> QuerySession:
        """Parse and open a query; raises QueryIdInUse for an id that is open, syntax and
        unknown-predicate errors at once. In ``all`` mode every solution is computed now
        (up to ``max_solutions``)."""
        self.expire_idle()
        with self._lock:
            if query_id is not None and query_id in self._sessions:
                raise QueryIdInUse(f"a query with id {query_id!r} is open", id=query_id)
            if len(self._sessions) >= self.max_open:
                raise ResourceLimitExceeded(
                    f"{self.max_open} queries are open; finish some first", limit=self.max_open
                )
        query = self.engine.query(text)
        sid = query_id if query_id is not None else f"q{next(self._counter)}"
        session = QuerySession(id=sid, text=text, mode=mode, query=query)
        if mode == "all":
            try:
                session.buffered = session.take(self.max_solutions)
            finally:
                query.close()
            session.exhausted = True
        with self._lock:
            if sid in self._sessions:  # another caller took the id meanwhile
                query.close()
                raise QueryIdInUse(f"a query with id {sid!r} is open", id=sid)
            self._sessions[sid] = session
        return session

    def get(self, query_id: str) -> QuerySession:
        session = self._sessions.get(query_id)
        if session is None:
            raise WrongQueryId(f"no open query with id {query_id!r}", id=query_id)
        return session

    def next(self, query_id: str, n: int = 1) -> list[EncodedSolution]:
        """The next ``n`` solutions; an empty list means NO_SOLUTION. An error while
        solving finishes the query and propagates."""
        session = self.get(query_id)
        with session.lock:
            if self._sessions.get(query_id) is not session:
                raise WrongQueryId(f"no open query with id {query_id!r}", id=query_id)
            session.last_used = time.monotonic()
            try:
                return session.take(min(n, self.max_solutions))
            except Exception:
                self.finish(query_id)
                raise
            finally:
                session.last_used = time.monotonic()

    def finish(self, query_id: str) -> None:
        """Close and forget a query; an unknown id raises WrongQueryId."""
        with self._lock:
            session = self._sessions.pop(query_id, None)
        if session is None:
            raise WrongQueryId(f"no open query with id {query_id!r}", id=query_id)
        session.query.close()

    def finish_all(self) -> int:
        with self._lock:
            sessions = list(self._sessions.values())
            self._sessions.clear()
        for session in sessions:
            session.query.close()
        return len(sessions)

    def expire_idle(self) -> int:
        """Close queries unused for longer than ``idle_timeout``; returns how many."""
        cutoff = time.monotonic() - self.idle_timeout
        with self._lock:
            stale = [
                s for s in self._sessions.values() if s.last_used < cutoff and not s.lock.locked()
            ]
            for s in stale:
                del self._sessions[s.id]
        for s in stale:
            s.query.close()
        return len(stale)

    def run(self, text: str, limit: int | None = None) -> tuple[list[EncodedSolution], bool]:
        """Solutions of a one-shot query (json_prolog's once / all_solutions), up to
        ``limit``, and whether there are more."""
        cap = self.max_solutions if limit is None else min(limit, self.max_solutions)
        query = self.engine.query(text)
        try:
            solutions: list[EncodedSolution] = []
            while len(solutions) < cap:
                solution = query.next_solution()
                if solution is None:
                    return solutions, False
                solutions.append(encode_solution(solution))
            return solutions, query.next_solution() is not None
        finally:
            query.close()
