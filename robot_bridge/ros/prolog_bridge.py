"""json_prolog's query / next_solution / finish semantics on top of the HTTP API.

What a ROS caller sees is json_prolog's (KnowRob's ``json_prolog_msgs``):

* ``query(mode, id, text)`` → ``(ok, message)``. ``ok`` false with the server's message
  for a syntax error, an unknown predicate, an id that is already open, an unknown mode
  or an unreachable server. ``ALL_SOLUTIONS`` (0) computes every solution now (on the
  server), ``INCREMENTAL`` (1) one per ``next_solution``.
* ``next_solution(id)`` → ``(status, solution)``: ``OK`` with a JSON object of bindings,
  ``NO_SOLUTION`` when there are no more (again on every later call), ``QUERY_FAILED``
  with the error message as ``solution`` when solving failed (the query stays known
  until finished, answering ``QUERY_FAILED`` again), ``WRONG_ID`` for an id that is not
  open (never opened, finished, or expired on the server).
* ``finish(id)`` forgets the query (and finishes it on the server); ``*`` finishes every
  query opened through this node — not other clients' queries on the same server.

ROS ids are the caller's; the server's ids are the server's (it picks them), so any
string is a valid ROS id, as in json_prolog.
"""

from __future__ import annotations

import json
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from artprof import Prolog, PrologException, TransportError, WrongQueryIdError

ALL_SOLUTIONS = 0
INCREMENTAL = 1

NO_SOLUTION = 0
WRONG_ID = 1
QUERY_FAILED = 2
OK = 3

FINISH_ALL = "*"

ALL_MODE_CHUNK = 1000
"""Solutions fetched per round trip for an ALL_SOLUTIONS query (already computed)."""


def describe(exc: PrologException) -> str:
    """The message a ROS caller gets: the server's, with line and column for a syntax
    error."""
    text = exc.message
    line, column = exc.details.get("line"), exc.details.get("column")
    if line is not None and column is not None and f"line {line}" not in text:
        text += f" (line {line}, column {column})"
    if isinstance(exc, TransportError):
        text = f"the ARTProF server is unreachable: {text}"
    return text


@dataclass
class _OpenQuery:
    server_id: str
    mode: int
    buffered: deque[dict[str, Any]] = field(default_factory=deque)
    exhausted: bool = False
    failure: str | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)


class JsonPrologBridge:
    """The queries opened by ROS callers, by their ROS id."""

    def __init__(self, prolog: Prolog) -> None:
        self._prolog = prolog
        self._open: dict[str, _OpenQuery] = {}
        self._lock = threading.Lock()

    def open_ids(self) -> list[str]:
        with self._lock:
            return list(self._open)

    def query(self, mode: int, query_id: str, text: str) -> tuple[bool, str]:
        if mode not in (ALL_SOLUTIONS, INCREMENTAL):
            return False, f"mode must be ALL_SOLUTIONS (0) or INCREMENTAL (1), not {mode}"
        if query_id == FINISH_ALL:
            return False, "'*' is not a query id: finish uses it for every query"
        with self._lock:
            if query_id in self._open:
                return False, f"another query is already being processed with id {query_id!r}"
            # Reserve the id before the (slow) HTTP call so that a concurrent caller
            # with the same id is refused rather than racing.
            self._open[query_id] = reserved = _OpenQuery(server_id="", mode=mode)
        body = {"query": text, "mode": "all" if mode == ALL_SOLUTIONS else "incremental"}
        try:
            reply = self._prolog.request("POST", "/queries", json=body)
        except PrologException as exc:
            with self._lock:
                self._open.pop(query_id, None)
            return False, describe(exc)
        reserved.server_id = str(reply["id"])
        return True, ""

    def next_solution(self, query_id: str) -> tuple[int, str]:
        with self._lock:
            state = self._open.get(query_id)
        if state is None or not state.server_id:
            return WRONG_ID, ""
        with state.lock:
            if state.failure is not None:
                return QUERY_FAILED, state.failure
            if not state.buffered and not state.exhausted:
                try:
                    self._fetch(state)
                except WrongQueryIdError as exc:  # expired on the server meanwhile
                    with self._lock:
                        self._open.pop(query_id, None)
                    return WRONG_ID, describe(exc)
                except PrologException as exc:
                    state.failure = describe(exc)
                    return QUERY_FAILED, state.failure
            if state.buffered:
                return OK, json.dumps(state.buffered.popleft())
            return NO_SOLUTION, ""

    def _fetch(self, state: _OpenQuery) -> None:
        path = f"/queries/{state.server_id}/next"
        if state.mode == INCREMENTAL:
            reply = self._prolog.request("POST", path)
            if reply["status"] == "OK":
                state.buffered.append(reply["solution"])
            else:
                state.exhausted = True
            return
        reply = self._prolog.request("POST", path, params={"n": ALL_MODE_CHUNK})
        solutions = reply.get("solutions") or []
        state.buffered.extend(solutions)
        if len(solutions) < ALL_MODE_CHUNK:
            state.exhausted = True

    def finish(self, query_id: str) -> None:
        with self._lock:
            if query_id == FINISH_ALL:
                finished = list(self._open.values())
                self._open.clear()
            else:
                one = self._open.pop(query_id, None)
                finished = [one] if one is not None else []
        for state in finished:
            if state.server_id:
                self._finish_on_server(state.server_id)

    def _finish_on_server(self, server_id: str) -> None:
        try:
            self._prolog.request("DELETE", f"/queries/{server_id}")
        except WrongQueryIdError:
            pass  # already gone on the server (failed or expired): nothing to free
        except PrologException:
            # json_prolog's finish has no error reply; the server's idle timeout frees
            # the query if it could not be told now.
            return
