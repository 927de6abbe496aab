"""Bounds on one SPARQL evaluation, enforced inside rdflib's evaluator.

rdflib evaluates a query as nested Python generators and has no cancellation hook.
Two places see all of its work, so a deadline checked there stops any plan:

* every triple lookup goes through :class:`~artprof_server.sparql.dataset.DatasetView`,
  which calls :func:`check`;
* every algebra operator (join, filter, group, ...) is evaluated through
  :data:`rdflib.plugins.sparql.CUSTOM_EVALS`, where :func:`_bounded_part` wraps the rows
  it yields in a check. A cartesian product that never looks a triple up again still
  yields its rows through the wrapper of its ``Join``.

The checks cost one ``time.monotonic()`` each and only act on a thread that is inside
:func:`bounded` (the state is thread-local), so plain rdflib use in the same process
is untouched.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from rdflib.plugins.sparql import CUSTOM_EVALS
from rdflib.plugins.sparql.evaluate import evalPart

from artprof_server.errors import QueryTimeout

_state = threading.local()

# Called for a SERVICE pattern under a bound evaluation: (ctx, part) -> rows.
ServiceHandler = Callable[[Any, Any], Any]


@contextmanager
def bounded(time_limit: float | None, service: ServiceHandler) -> Iterator[None]:
    """Run the block's SPARQL evaluation under a time limit (None: none) with SERVICE
    patterns handled by ``service``."""
    previous = (
        getattr(_state, "deadline", None),
        getattr(_state, "limit", None),
        getattr(_state, "service", None),
        getattr(_state, "active", False),
    )
    _state.deadline = None if time_limit is None else time.monotonic() + time_limit
    _state.limit = time_limit
    _state.service = service
    _state.active = True
    try:
        yield
    finally:
        _state.deadline, _state.limit, _state.service, _state.active = previous


def remaining() -> float | None:
    """Seconds left before the current evaluation's deadline (None: no deadline)."""
    deadline = getattr(_state, "deadline", None)
    return None if deadline is None else max(0.0, deadline - time.monotonic())


def check() -> None:
    """Raise :class:`QueryTimeout` when the current evaluation is past its deadline."""
    deadline = getattr(_state, "deadline", None)
    if deadline is not None and time.monotonic() > deadline:
        limit = _state.limit
        raise QueryTimeout(
            f"SPARQL evaluation stopped after the time limit of {limit} s", limit=limit
        )


def _checked(rows: Any) -> Iterator[Any]:
    for row in rows:
        check()
        yield row


def _bounded_part(ctx: Any, part: Any) -> Any:
    if not getattr(_state, "active", False):
        raise NotImplementedError  # not ours: rdflib evaluates as usual
    if getattr(_state, "inner", False):
        _state.inner = False
        raise NotImplementedError  # the re-entry below: let rdflib's dispatch run
    check()
    if part.name == "ServiceGraphPattern":
        return _checked(_state.service(ctx, part))
    _state.inner = True
    try:
        result = evalPart(ctx, part)
    finally:
        _state.inner = False
    if isinstance(result, Mapping) or result is None:
        return result  # a whole query's result dict: its rows are already wrapped
    return _checked(result)


CUSTOM_EVALS["artprof_bounded"] = _bounded_part
