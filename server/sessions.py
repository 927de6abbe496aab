"""Open queries by id: json_prolog's query / next_solution / finish, without HTTP.

A :class:`QuerySession` wraps one engine query. In ``incremental`` mode solutions are
computed on demand, ``n`` at a time; in ``all`` mode (json_prolog's ALL_SOLUTIONS) every
solution is computed when the query is opened and then handed out in order. A session
is used by one caller at a time (its lock); a session unused for ``idle_timeout`` seconds
is closed and forgotten, as is every session when the manager closes.

Each session belongs to the caller (token) that opened it: ids are looked up among that
caller's sessions only, so another token can neither step, finish nor probe it, and two
tokens may use the same client-chosen id. Ids the server makes are random. Before a
goal runs, the role it needs (:mod:`artprof_server.goal_effects`) is compared with the
caller's; every step then runs with the caller's role (:func:`artprof_server.access.acting_as`).
"""

from __future__ import annotations

import secrets
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

from artprof_server.access import ANONYMOUS, Principal, acting_as, require
from artprof_server.errors import (
    PayloadTooLarge,
    QueryIdInUse,
    QueryTimeout,
    ResourceLimitExceeded,
    WrongQueryId,
)
from artprof_server.goal_effects import GoalAccess
from artprof_server.query import Engine, Query, encode_solution, hints

QueryMode = Literal["incremental", "all"]
EncodedSolution = dict[str, Any]


SessionKey = tuple[str, str]  # (owner, query id)

# A goal longer than this is parsed in a worker, not where QueryManager.run_bounded runs:
# parsing time grows with the text.
BOUNDED_TEXT = 2048


class Answer(NamedTuple):
    """A one-shot query's answer: solutions up to the limit, whether there are more, and
    warnings about the goal (IRIs the knowledge base never mentions)."""

    solutions: list[EncodedSolution]
    more: bool
    warnings: list[str]


def new_query_id() -> str:
    """An id nobody can guess (128 random bits), so ids never reveal other queries."""
    return f"q{secrets.token_urlsafe(16)}"


@dataclass
class QuerySession:
    id: str
    text: str
    mode: QueryMode
    query: Query
    caller: Principal = ANONYMOUS
    created: float = field(default_factory=time.monotonic)
    last_used: float = field(default_factory=time.monotonic)
    buffered: list[EncodedSolution] = field(default_factory=list)
    exhausted: bool = False
    # about the goal, as the knowledge base was when the query was opened
    warnings: list[str] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def key(self) -> SessionKey:
        return (self.caller.owner, self.id)

    def take(self, n: int) -> list[EncodedSolution]:
        """Up to ``n`` next solutions (fewer only when the query has no more), computed
        with the rights of the caller that opened the query."""
        with acting_as(self.caller.role):
            return self._take(n)

    def _take(self, n: int) -> list[EncodedSolution]:
        out: list[EncodedSolution] = []
        while len(out) < n and self.buffered:
            out.append(self.buffered.pop(0))
        while len(out) < n and not self.exhausted:
            solution = self.query.next_solution()
            if solution is None:
                self.exhausted = True
                self.query.close()
                break
            encoded = encode_solution(solution)
            if self.mode == "all":  # kept in the session's buffer (incremental: sent out)
                self.query.keep(encoded)
            out.append(encoded)
        return out


class QueryManager:
    """The open queries of one server."""

    def __init__(
        self,
        engine: Engine,
        *,
        idle_timeout: float = 300.0,
        max_open: int = 1000,
        max_open_per_caller: int | None = None,
        max_solutions: int = 10000,
        max_text: int = 65536,
    ) -> None:
        self.engine = engine
        self.max_text = max_text
        self.idle_timeout = idle_timeout
        self.max_open = max_open
        self.max_open_per_caller = max_open_per_caller or max_open
        self.max_solutions = max_solutions
        self.access = GoalAccess(engine.clause_terms)
        self._sessions: dict[SessionKey, QuerySession] = {}
        self._open_by_owner: dict[str, int] = {}
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._sessions)

    def check(self, query: Query, caller: Principal) -> None:
        """Raise Forbidden unless ``caller`` may run the goal of ``query`` (found before
        the goal runs: a read token's goal may not call assertz/1, rdf_assert/3, ...)."""
        if caller.role is ANONYMOUS.role:
            return  # the strongest role: nothing to find out
        effect = self.access.required_role(query.goal)
        require(caller, effect.role, f"a goal calling {effect.predicate}")

    def _prepare(self, text: str, caller: Principal) -> Query:
        if len(text) > self.max_text:
            # checked before parsing: the parser's time and memory grow with the text
            raise PayloadTooLarge(
                f"the query text has {len(text)} characters; the limit is {self.max_text} "
                "(ARTPROF_MAX_QUERY_TEXT)",
                limit=self.max_text,
            )
        query = self.engine.query(text)
        try:
            self.check(query, caller)
        except BaseException:
            query.close()
            raise
        return query

    def open(
        self,
        text: str,
        query_id: str | None = None,
        mode: QueryMode = "incremental",
        caller: Principal = ANONYMOUS,
    ) -> QuerySession:
        """Parse, check and open a query; raises QueryIdInUse for an id the caller has
        open, syntax, unknown-predicate and Forbidden errors at once. In ``all`` mode every
        solution is computed now (up to ``max_solutions``)."""
        self.expire_idle()
        owner = caller.owner
        with self._lock:
            if query_id is not None and (owner, query_id) in self._sessions:
                raise QueryIdInUse(f"a query with id {query_id!r} is open", id=query_id)
            self._check_room(owner)
        query = self._prepare(text, caller)
        sid = query_id if query_id is not None else new_query_id()
        session = QuerySession(
            id=sid, text=text, mode=mode, query=query, caller=caller, warnings=self.warnings(query)
        )
        if mode == "all":
            try:
                session.buffered = session.take(self.max_solutions)
            except BaseException:
                query.close()
                raise
            # the buffer stays on the memory books until the session is finished
            query.close(keep_solutions=True)
            session.exhausted = True
        with self._lock:
            if session.key in self._sessions:  # another request took the id meanwhile
                query.close()
                raise QueryIdInUse(f"a query with id {sid!r} is open", id=sid)
            try:
                self._check_room(owner)
            except ResourceLimitExceeded:
                query.close()
                raise
            self._sessions[session.key] = session
            self._open_by_owner[owner] = self._open_by_owner.get(owner, 0) + 1
        return session

    def _check_room(self, owner: str) -> None:
        """Raise ResourceLimitExceeded when the server or this caller has its maximum of
        open queries (call with the lock held)."""
        if len(self._sessions) >= self.max_open:
            raise ResourceLimitExceeded(
                f"{self.max_open} queries are open; finish some first", limit=self.max_open
            )
        if self._open_by_owner.get(owner, 0) >= self.max_open_per_caller:
            raise ResourceLimitExceeded(
                f"this token has {self.max_open_per_caller} queries open; finish some first",
                limit=self.max_open_per_caller,
            )

    def _forget(self, key: SessionKey) -> QuerySession | None:
        """Remove a session from the tables (call with the lock held)."""
        session = self._sessions.pop(key, None)
        if session is not None:
            left = self._open_by_owner.get(key[0], 0) - 1
            if left > 0:
                self._open_by_owner[key[0]] = left
            else:
                self._open_by_owner.pop(key[0], None)
        return session

    def get(self, query_id: str, caller: Principal = ANONYMOUS) -> QuerySession:
        """The caller's open query ``query_id``; another caller's query is not found."""
        session = self._sessions.get((caller.owner, query_id))
        if session is None:
            raise WrongQueryId(_no_open_query(query_id), id=query_id)
        return session

    def next(
        self, query_id: str, n: int = 1, caller: Principal = ANONYMOUS
    ) -> list[EncodedSolution]:
        """The next ``n`` solutions; an empty list means NO_SOLUTION. An error while
        solving finishes the query and propagates."""
        session = self.get(query_id, caller)
        with session.lock:
            try:
                if self._sessions.get(session.key) is not session:
                    raise WrongQueryId(_no_open_query(query_id), id=query_id)
                session.last_used = time.monotonic()
                try:
                    return session.take(min(n, self.max_solutions))
                except Exception:
                    if session.query.cancelled:
                        # finished by another request while this step ran: the step's
                        # error is the cancellation, not something the goal did
                        raise WrongQueryId(
                            f"query {query_id!r} was finished while this step ran",
                            id=query_id,
                        ) from None
                    with self._lock:
                        if self._sessions.get(session.key) is session:
                            self._forget(session.key)
                    session.query.close()
                    raise
            finally:
                session.last_used = time.monotonic()
                if session.query.cancelled:
                    session.query.close()  # finished meanwhile: closed by the lock's holder

    def step(
        self, query_id: str, n: int = 1, caller: Principal = ANONYMOUS
    ) -> tuple[list[EncodedSolution], list[str]]:
        """:meth:`next` and the query's warnings (those it was opened with)."""
        warnings = self.get(query_id, caller).warnings
        return self.next(query_id, n, caller), warnings

    def finish(self, query_id: str, caller: Principal = ANONYMOUS) -> None:
        """Close and forget one of the caller's queries; an unknown id (or another
        caller's) raises WrongQueryId."""
        with self._lock:
            session = self._forget((caller.owner, query_id))
        if session is None:
            raise WrongQueryId(_no_open_query(query_id), id=query_id)
        _close(session)

    def finish_all(self) -> int:
        """Close every open query of every caller (json_prolog's finish with id ``*``)."""
        with self._lock:
            sessions = list(self._sessions.values())
            self._sessions.clear()
            self._open_by_owner.clear()
        for session in sessions:
            _close(session)
        return len(sessions)

    def expire_idle(self) -> int:
        """Close queries unused for longer than ``idle_timeout``; returns how many."""
        cutoff = time.monotonic() - self.idle_timeout
        with self._lock:
            stale = [
                s for s in self._sessions.values() if s.last_used < cutoff and not s.lock.locked()
            ]
            for s in stale:
                self._forget(s.key)
        for s in stale:
            _close(s)
        return len(stale)

    def warnings(self, query: Query) -> list[str]:
        """Warnings about a query's goal before it runs: each IRI it names that no
        triple mentions, with the nearest ones that are (:mod:`artprof_server.query.hints`)."""
        kb = self.engine.kb
        return hints.iri_warnings(query.goal, kb, kb.prefixes)

    def run(self, text: str, limit: int | None = None, caller: Principal = ANONYMOUS) -> Answer:
        """Solutions of a one-shot query (json_prolog's once / all_solutions), up to
        ``limit``, whether there are more, and the goal's warnings."""
        cap = self.max_solutions if limit is None else min(limit, self.max_solutions)
        query = self._prepare(text, caller)
        try:
            warnings = self.warnings(query)
            with acting_as(caller.role):
                return Answer(*self._collect(query, cap), warnings)
        finally:
            query.close()

    def run_bounded(
        self, text: str, limit: int | None, caller: Principal, budget: float
    ) -> Answer | None:
        """:meth:`run` here and now, in the calling thread, when the goal's cost is bounded
        (:meth:`Engine.is_bounded <artprof_server.query.Engine.is_bounded>`: it only
        reads, and each step is short) and it finishes within ``budget`` seconds; else
        None, having changed nothing, and the caller runs it with :meth:`run` where a
        longer wait holds up no one (the HTTP fast path: a worker thread instead of the
        event loop). Errors of the query itself are raised as :meth:`run` raises them.
        It never waits for a write: while one is being applied, the answer is None."""
        if len(text) > BOUNDED_TEXT or budget >= self.engine.time_limit:
            return None
        lock = self.engine.kb.lock
        if not lock.acquire(blocking=False):
            return None
        try:
            query = self._prepare(text, caller)
            try:
                if not self.engine.is_bounded(query.goal):
                    return None
                cap = self.max_solutions if limit is None else min(limit, self.max_solutions)
                deadline = time.monotonic() + budget
                warnings = self.warnings(query)
                with acting_as(caller.role):
                    found = self._collect_within(query, cap, deadline)
                return None if found is None else Answer(*found, warnings)
            finally:
                query.close()
        finally:
            lock.release()

    @staticmethod
    def _collect_within(
        query: Query, cap: int, deadline: float
    ) -> tuple[list[EncodedSolution], bool] | None:
        solutions: list[EncodedSolution] = []
        try:
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                solution = query.next_solution(time_limit=remaining)
                if solution is None:
                    return solutions, False
                if len(solutions) == cap:
                    return solutions, True
                solutions.append(encode_solution(solution))
        except QueryTimeout:  # the budget, not the query's own limit (see run_bounded)
            return None

    @staticmethod
    def _collect(query: Query, cap: int) -> tuple[list[EncodedSolution], bool]:
        bulk = query.bulk_solutions(cap)
        if bulk is not None:
            return bulk
        solutions: list[EncodedSolution] = []
        while len(solutions) < cap:
            solution = query.next_solution()
            if solution is None:
                return solutions, False
            encoded = encode_solution(solution)
            query.keep(encoded)
            solutions.append(encoded)
        return solutions, query.next_solution() is not None


def _close(session: QuerySession) -> None:
    """Close the query of a session already taken out of the tables, without waiting.
    A step that another request is running is cancelled instead, and its thread closes
    the query as it ends (:meth:`QueryManager.next`): the machine belongs to that thread,
    and closing it underneath made the step report "no more solutions" for a goal that
    had them. The step stops at its next limit check (a nested machine's, findall/3's,
    at the latest at the time limit) and its request gets WrongQueryId."""
    session.query.cancel()
    if session.lock.acquire(blocking=False):
        try:
            session.query.close()
        finally:
            session.lock.release()


def _no_open_query(query_id: str) -> str:
    return (
        f"no open query with id {query_id!r} on this server (an incremental query lives on "
        "the server that opened it: with several replicas, send its requests there)"
    )
