"""The one exception tree of the ARTProF domain core.

Every error the core raises is an :class:`ArtprofError`; the HTTP layer maps each
class to a status code in one place (``artprof_server.api.errors``)::

    ArtprofError
    ├── InvalidInput                 bad input; nothing of it was applied
    │   ├── QuerySyntaxError         a query or rule text does not parse (line, column)
    │   ├── UnknownPredicate         a goal names no built-in and no rule (name/arity)
    │   ├── UnknownPrefix            prefix:local with an unregistered prefix
    │   ├── InvalidTerm              an IRI, literal or datatype that is not valid
    │   ├── OntologyLoadError        an ontology file that does not parse
    │   ├── InvalidJson              a JSON body with a key twice, NaN or Infinity
    │   ├── PayloadTooLarge          a request body or text larger than its limit
    │   ├── NotAcceptable            no accepted media type can carry the answer
    │   └── UnsupportedMediaType     a request body of a type the route does not read
    ├── QueryError                   a query failed while it ran
    │   ├── QueryTypeError           a built-in got an argument of the wrong type
    │   ├── InstantiationError       a built-in needed a bound argument
    │   ├── QueryDomainError         an argument of the right type outside its domain
    │   ├── QueryPermissionError     an operation a built-in may not do (modify a static procedure)
    │   ├── RepresentationError      a value beyond what can be represented
    │   ├── EvaluationError          arithmetic that cannot be evaluated
    │   ├── PermissionDenied         permission_error: e.g. assert on a static procedure
    │   ├── QueryTimeout             the query ran past its time limit
    │   ├── ResourceLimitExceeded    the query grew past a size limit
    │   └── PerceptionUnavailable    a perception service did not answer
    ├── Unauthenticated              no bearer token, or one the server does not know
    ├── Forbidden                    the caller's role is too low (names the role needed)
    ├── NotFound                     an IRI, plan, query or other thing that is not there
    │   └── WrongQueryId             no open query has that id (json_prolog's WRONG_ID)
    ├── Conflict                     the request clashes with the current state
    │   └── QueryIdInUse             an open query already has that id
    └── StoreError                   the store could not record a change (nothing applied)
"""

from __future__ import annotations

from typing import Any


class ArtprofError(Exception):
    """Base of every error the ARTProF core raises.

    ``code`` is a stable machine-readable name; ``details`` carries structured context
    (line and column, the offending field, the missing IRI, ...).
    """

    code: str = "error"
    # the query engine's ISO error term, ``error(Formal, Context)``, for errors raised by
    # its built-ins (what ``catch/3`` sees); None elsewhere
    ball: Any = None

    def __init__(self, message: str, **details: Any) -> None:
        super().__init__(message)
        self.message = message
        self.details: dict[str, Any] = {k: v for k, v in details.items() if v is not None}

    def __str__(self) -> str:
        return self.message


class InvalidInput(ArtprofError):
    code = "invalid_input"


class QuerySyntaxError(InvalidInput):
    """A query or rule text that does not parse; ``line`` and ``column`` are 1-based."""

    code = "syntax_error"

    def __init__(
        self,
        message: str,
        *,
        line: int | None = None,
        column: int | None = None,
        source: str | None = None,
        **details: Any,
    ) -> None:
        where = f" at line {line}, column {column}" if line is not None else ""
        origin = f" in {source}" if source else ""
        super().__init__(
            f"{message}{origin}{where}", line=line, column=column, source=source, **details
        )
        self.line = line
        self.column = column


class UnknownPredicate(InvalidInput):
    """A goal that names neither a built-in nor a user rule."""

    code = "unknown_predicate"

    def __init__(self, name: str, arity: int) -> None:
        super().__init__(f"unknown procedure {name}/{arity}", predicate=f"{name}/{arity}")
        self.indicator = f"{name}/{arity}"
        self.suggestions: list[str] = []

    def suggest(self, indicators: list[str]) -> None:
        """Name the nearest defined predicates: ``details["suggestions"]`` and the
        message's "did you mean ...?" (the error term ``catch/3`` sees stays ISO's)."""
        self.suggestions = list(indicators)
        self.message = f"unknown procedure {self.indicator}"
        if indicators:
            self.message += f"; did you mean {' or '.join(indicators)}?"
            self.details["suggestions"] = self.suggestions
        else:
            self.details.pop("suggestions", None)
        self.args = (self.message,)


class UnknownPrefix(InvalidInput):
    code = "unknown_prefix"


class InvalidTerm(InvalidInput):
    code = "invalid_term"


class OntologyLoadError(InvalidInput):
    code = "ontology_error"


class InvalidJson(InvalidInput):
    """A JSON body Python would accept but JSON does not mean: a repeated key, NaN."""

    code = "invalid_json"


class PayloadTooLarge(InvalidInput):
    """A request body, query text or other input larger than its limit (``limit``)."""

    code = "payload_too_large"


class NotAcceptable(InvalidInput):
    """No media type the client accepts can carry the answer (``details.available``)."""

    code = "not_acceptable"


class UnsupportedMediaType(InvalidInput):
    """A request body in a media type the route does not read."""

    code = "unsupported_media_type"


class QueryError(ArtprofError):
    code = "query_failed"


class QueryTypeError(QueryError):
    code = "type_error"


class InstantiationError(QueryError):
    code = "instantiation_error"


class QueryDomainError(QueryError):
    code = "domain_error"


class QueryPermissionError(QueryError):
    code = "permission_error"


class RepresentationError(QueryError):
    code = "representation_error"


class EvaluationError(QueryError):
    code = "evaluation_error"


class PermissionDenied(QueryError):
    """ISO ``permission_error(Action, Type, Culprit)``, e.g. changing a static procedure
    (over HTTP ``details["error"]`` is its error term, as for every Prolog error)."""

    code = "permission_error"


class QueryTimeout(QueryError):
    code = "time_limit_exceeded"


class ResourceLimitExceeded(QueryError):
    code = "resource_limit_exceeded"


class PerceptionUnavailable(QueryError):
    code = "perception_unavailable"


class Unauthenticated(ArtprofError):
    """No bearer token, or an unknown one. The message never repeats what was sent."""

    code = "unauthorized"


class Forbidden(ArtprofError):
    """The caller's token has too low a role; ``required_role`` names the one needed."""

    code = "forbidden"


class NotFound(ArtprofError):
    code = "not_found"


class WrongQueryId(NotFound):
    code = "WRONG_ID"


class Conflict(ArtprofError):
    code = "conflict"


class QueryIdInUse(Conflict):
    code = "query_id_in_use"


class StoreError(ArtprofError):
    """A persistent store failed to record a change; the change was rolled back."""

    code = "store_unavailable"
