"""The one exception tree of the ARTProF client.

Every error the client raises is a :class:`PrologException`. Errors the server
reports carry its error model (``code``, ``message``, ``details``) and the HTTP
``status_code``; errors that never reached the server (a refused connection, a
read timeout) are :class:`TransportError` and have ``status_code`` ``None``::

    PrologException                  root: code, message, details, status_code
    ├── TransportError               the request did not complete (wraps httpx)
    │   ├── ConnectionFailed         no connection to the server could be made
    │   └── RequestTimeout           the client's own timeout elapsed
    ├── UnexpectedResponseError      a reply that is not the documented JSON
    ├── InvalidInputError            400: bad input; nothing of it was applied
    │   ├── PrologSyntaxError        a goal or rule text does not parse (.line, .column)
    │   ├── UnknownPredicateError    a goal names no built-in and no rule (.predicate)
    │   ├── UnknownPrefixError       prefix:local with an unregistered prefix
    │   ├── InvalidTermError         an IRI, literal or datatype that is not valid
    │   ├── OntologyError            an ontology document that does not parse
    │   └── ValidationError          422: the request body is malformed (.errors)
    ├── QueryError                   a query failed while it ran
    │   ├── QueryTimeoutError        the query ran past the server's time limit
    │   ├── ResourceLimitError       the query grew past a size limit
    │   ├── PrologTypeError          a built-in got an argument of the wrong type
    │   ├── InstantiationError       a built-in needed a bound argument
    │   ├── EvaluationError          arithmetic that cannot be evaluated
    │   └── PerceptionUnavailableError  a perception service did not answer
    ├── NotFoundError                404: an IRI, plan, route or other thing is not there
    │   └── WrongQueryIdError        no open query has that id (json_prolog's WRONG_ID)
    │       └── QueryFinishedError   client-side: the PrologQuery is already finished
    ├── ConflictError                409: the request clashes with the current state
    │   └── QueryIdInUseError        an open query already has that id
    ├── UnauthorizedError            401/403: missing or wrong bearer token
    └── ServerError                  5xx with no more specific code

:func:`error_from_response` is the one place that maps an error reply to a class:
first by the body's ``error`` code, then, for a code it does not know (or a body
that is not the error model), by the HTTP status.

Note that :class:`QueryTimeoutError` (the *server* stopped the query) and
:class:`RequestTimeout` (the *client* gave up waiting) are different things.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ConflictError",
    "ConnectionFailed",
    "EvaluationError",
    "InstantiationError",
    "InvalidInputError",
    "InvalidTermError",
    "NotFoundError",
    "OntologyError",
    "PerceptionUnavailableError",
    "PrologException",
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
    "UnauthorizedError",
    "UnexpectedResponseError",
    "UnknownPredicateError",
    "UnknownPrefixError",
    "ValidationError",
    "WrongQueryIdError",
    "error_from_response",
]


class PrologException(Exception):
    """Base of every error the ARTProF client raises.

    Attributes:
        code: the server's stable error code (``"syntax_error"``, ``"WRONG_ID"``, ...),
            or a client-side code such as ``"connection_failed"``.
        message: a human-readable message.
        details: structured context from the server (line and column, predicate, ...).
        status_code: the HTTP status of the reply, ``None`` when there was none.
    """

    default_code: str = "error"

    def __init__(
        self,
        message: str,
        *,
        code: str | None = None,
        details: dict[str, Any] | None = None,
        status_code: int | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.code = code if code is not None else self.default_code
        self.details: dict[str, Any] = dict(details or {})
        self.status_code = status_code

    def __str__(self) -> str:
        return self.message

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(code={self.code!r}, message={self.message!r}, "
            f"status_code={self.status_code!r})"
        )


# --- transport -------------------------------------------------------------------


class TransportError(PrologException):
    """The request did not complete; the wrapped httpx error is ``__cause__``."""

    default_code = "transport_error"


class ConnectionFailed(TransportError):
    """No connection to the server could be made (refused, unreachable, DNS)."""

    default_code = "connection_failed"


class RequestTimeout(TransportError):
    """The client's own timeout elapsed before the server answered."""

    default_code = "request_timeout"


class UnexpectedResponseError(PrologException):
    """The server answered, but not with the JSON this client expects."""

    default_code = "unexpected_response"


# --- input errors ----------------------------------------------------------------


class InvalidInputError(PrologException):
    """The server rejected the input; nothing of the request was applied."""

    default_code = "invalid_input"


class PrologSyntaxError(InvalidInputError):
    """A goal or rule text that does not parse; ``line`` and ``column`` are 1-based."""

    default_code = "syntax_error"

    @property
    def line(self) -> int | None:
        """The 1-based line of the error, if the server said."""
        return _int_or_none(self.details.get("line"))

    @property
    def column(self) -> int | None:
        """The 1-based column of the error, if the server said."""
        return _int_or_none(self.details.get("column"))


class UnknownPredicateError(InvalidInputError):
    """A goal that names neither a built-in nor a rule."""

    default_code = "unknown_predicate"

    @property
    def predicate(self) -> str | None:
        """The predicate indicator, ``"name/arity"``."""
        value = self.details.get("predicate")
        return None if value is None else str(value)


class UnknownPrefixError(InvalidInputError):
    """A ``prefix:local`` name whose prefix is not registered."""

    default_code = "unknown_prefix"


class InvalidTermError(InvalidInputError):
    """An IRI, literal or datatype that is not valid."""

    default_code = "invalid_term"


class OntologyError(InvalidInputError):
    """An ontology document that does not parse."""

    default_code = "ontology_error"


class ValidationError(InvalidInputError):
    """The request body does not match the API's schema (HTTP 422)."""

    default_code = "validation_error"

    @property
    def errors(self) -> list[Any]:
        """Pydantic's list of errors, as the server sent it."""
        value = self.details.get("errors", self.details.get("detail"))
        if isinstance(value, list):
            return value
        return [self.details] if self.details else []


# --- errors while a query runs ---------------------------------------------------


class QueryError(PrologException):
    """A query failed while it ran."""

    default_code = "query_failed"


class QueryTimeoutError(QueryError):
    """The query ran past the server's time limit."""

    default_code = "time_limit_exceeded"


class ResourceLimitError(QueryError):
    """The query grew past one of the server's size limits."""

    default_code = "resource_limit_exceeded"


class PrologTypeError(QueryError):
    """A built-in got an argument of the wrong type."""

    default_code = "type_error"


class InstantiationError(QueryError):
    """A built-in needed a bound argument."""

    default_code = "instantiation_error"


class EvaluationError(QueryError):
    """Arithmetic that cannot be evaluated (division by zero, ...)."""

    default_code = "evaluation_error"


class PerceptionUnavailableError(QueryError):
    """A perception service the query needed did not answer."""

    default_code = "perception_unavailable"


# --- state errors ----------------------------------------------------------------


class NotFoundError(PrologException):
    """An IRI, plan, route or other thing that is not there."""

    default_code = "not_found"


class WrongQueryIdError(NotFoundError):
    """No open query has that id (json_prolog's ``WRONG_ID``)."""

    default_code = "WRONG_ID"


class QueryFinishedError(WrongQueryIdError):
    """Raised by the client, without a request, for a query it already finished.

    A :class:`~artprof.PrologQuery` is single-pass: its solutions can be iterated
    once; iterating again, or after :meth:`~artprof.PrologQuery.finish`, raises this.
    """

    default_code = "WRONG_ID"


class ConflictError(PrologException):
    """The request clashes with the current state of the server."""

    default_code = "conflict"


class QueryIdInUseError(ConflictError):
    """An open query already has the requested id."""

    default_code = "query_id_in_use"


class UnauthorizedError(PrologException):
    """The bearer token is missing or wrong."""

    default_code = "unauthorized"


class ServerError(PrologException):
    """The server failed (HTTP 5xx) and gave no more specific error code."""

    default_code = "server_error"


# --- mapping ---------------------------------------------------------------------

_BY_CODE: dict[str, type[PrologException]] = {
    cls.default_code: cls
    for cls in (
        InvalidInputError,
        PrologSyntaxError,
        UnknownPredicateError,
        UnknownPrefixError,
        InvalidTermError,
        OntologyError,
        ValidationError,
        QueryError,
        QueryTimeoutError,
        ResourceLimitError,
        PrologTypeError,
        InstantiationError,
        EvaluationError,
        PerceptionUnavailableError,
        NotFoundError,
        WrongQueryIdError,
        ConflictError,
        QueryIdInUseError,
        UnauthorizedError,
    )
}
_BY_CODE["query_timeout"] = QueryTimeoutError  # tolerated alias

_BY_STATUS: dict[int, type[PrologException]] = {
    400: InvalidInputError,
    401: UnauthorizedError,
    403: UnauthorizedError,
    404: NotFoundError,
    409: ConflictError,
    422: ValidationError,
}


def error_from_response(status_code: int, body: Any) -> PrologException:
    """Build the exception for an HTTP error reply.

    ``body`` is the decoded JSON body (the error model ``{"error", "message",
    "details"}``), or anything else the server sent (text, FastAPI's ``{"detail"}``).
    The class is chosen by the ``error`` code; a code this client does not know falls
    back to the HTTP status (5xx → :class:`ServerError`, 404 → :class:`NotFoundError`,
    ...), keeping the server's code in ``.code``.
    """
    code: str | None = None
    message: str | None = None
    details: dict[str, Any] = {}
    if isinstance(body, dict):
        raw_code = body.get("error")
        if isinstance(raw_code, str):
            code = raw_code
        raw_message = body.get("message")
        if raw_message is not None:
            message = str(raw_message)
        raw_details = body.get("details")
        if isinstance(raw_details, dict):
            details = raw_details
        elif isinstance(raw_details, list):
            details = {"errors": raw_details}
        if code is None and "detail" in body:  # FastAPI's default error body
            detail = body["detail"]
            if isinstance(detail, list):
                details = {"errors": detail}
            elif message is None:
                message = str(detail)
    elif isinstance(body, str) and body.strip():
        message = body.strip()

    cls = _BY_CODE.get(code) if code is not None else None
    if cls is None:
        cls = _BY_STATUS.get(status_code)
    if cls is None:
        cls = ServerError if status_code >= 500 else PrologException
    if message is None:
        message = f"HTTP {status_code}" + (f" ({code})" if code else "")
    return cls(message, code=code or cls.default_code, details=details, status_code=status_code)


def _int_or_none(value: Any) -> int | None:
    try:
        return None if value is None else int(value)
    except (TypeError, ValueError):
        return None
