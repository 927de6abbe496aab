"""ARTProF client: json_prolog-style queries to an ARTProF knowledge server.

::

    import artprof

    with artprof.Prolog("http://127.0.0.1:8000") as prolog:
        prolog.once("member(X, [a, b])")                  # {'X': 'a'}
        prolog.all_solutions("member(X, [a, b])")         # [{'X': 'a'}, {'X': 'b'}]
        with prolog.query("member(X, [1, 2, 3])") as q:   # incremental, chunked
            for solution in q.solutions():
                ...

:class:`AsyncProlog` is the asyncio twin. Every error is a :class:`PrologException`
(the tree is drawn in :mod:`artprof._exceptions`). The ``artprof`` command line is
:mod:`artprof.cli`.
"""

from ._async_client import AsyncProlog, AsyncPrologQuery, AsyncPrologSubscription
from ._base import Event, GraphName, PlanStatus, Trigger
from ._client import Prolog, PrologQuery, PrologSubscription
from ._exceptions import (
    ConflictError,
    ConnectionFailed,
    EvaluationError,
    InstantiationError,
    InvalidInputError,
    InvalidTermError,
    NotFoundError,
    OntologyError,
    PerceptionUnavailableError,
    PrologException,
    PrologSyntaxError,
    PrologTypeError,
    QueryError,
    QueryFinishedError,
    QueryIdInUseError,
    QueryTimeoutError,
    RequestTimeout,
    ResourceLimitError,
    ServerError,
    TransportError,
    UnauthorizedError,
    UnexpectedResponseError,
    UnknownPredicateError,
    UnknownPrefixError,
    ValidationError,
    WrongQueryIdError,
)
from ._version import __version__

__all__ = [
    "AsyncProlog",
    "AsyncPrologQuery",
    "AsyncPrologSubscription",
    "ConflictError",
    "ConnectionFailed",
    "EvaluationError",
    "Event",
    "GraphName",
    "InstantiationError",
    "InvalidInputError",
    "InvalidTermError",
    "NotFoundError",
    "OntologyError",
    "PerceptionUnavailableError",
    "PlanStatus",
    "Prolog",
    "PrologException",
    "PrologQuery",
    "PrologSubscription",
    "PrologSyntaxError",
    "PrologTypeError",
    "QueryError",
    "QueryFinishedError",
    "QueryIdInUseError",
    "QueryTimeoutError",
    "RequestTimeout",
    "ResourceLimitError",
    "ServerError",
    "TransportError",
    "Trigger",
    "UnauthorizedError",
    "UnexpectedResponseError",
    "UnknownPredicateError",
    "UnknownPrefixError",
    "ValidationError",
    "WrongQueryIdError",
    "__version__",
]

# Show the public names as artprof.X in tracebacks and reprs (as httpx does).
for _name in __all__:
    # (type aliases have no __module__ to set)
    if _name not in ("__version__", "Event", "GraphName", "PlanStatus", "Trigger"):
        globals()[_name].__module__ = "artprof"
del _name
