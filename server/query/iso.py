"""ISO error terms: each raises an error of :mod:`artprof_server.errors` carrying the
``error(Formal, Context)`` term that ``catch/3`` sees and the HTTP error body reports
(``details.error``). Messages follow SWI-Prolog's wording."""

from __future__ import annotations

from typing import TypeVar

from artprof_server.errors import (
    ArtprofError,
    EvaluationError,
    InstantiationError,
    InvalidInput,
    QueryDomainError,
    QueryError,
    QueryPermissionError,
    QuerySyntaxError,
    QueryTimeout,
    QueryTypeError,
    RepresentationError,
    ResourceLimitExceeded,
    UnknownPredicate,
)
from artprof_server.query.terms import Atom, Struct, Term, Var
from artprof_server.query.writer import term_to_text

__all__ = [
    "Thrown",
    "describe",
    "domain_error",
    "error_ball",
    "error_term",
    "evaluation_error",
    "existence_error",
    "instantiation_error",
    "permission_error",
    "representation_error",
    "resource_error",
    "syntax_error",
    "system_error",
    "type_error",
    "with_ball",
]

E = TypeVar("E", bound=ArtprofError)


def error_ball(formal: Term, context: Term | None = None) -> Term:
    return Struct("error", (formal, context if context is not None else Var()))


def with_ball(exc: E, formal: Term) -> E:
    """``exc`` carrying ``error(formal, _)``."""
    exc.ball = error_ball(formal)
    return exc


def _text(term: Term) -> str:
    return term_to_text(term, True, 6)


def describe(term: Term) -> str:
    if type(term) is Atom:
        return "an empty_list" if term.name == "[]" else "an atom"
    if type(term) is int:
        return "an integer"
    if type(term) is float:
        return "a float"
    if type(term) is str:
        return "a string"
    if type(term) is Struct:
        return "a compound"
    return "a variable"


def instantiation_error(where: str = "") -> InstantiationError:
    suffix = f" ({where})" if where else ""
    return with_ball(
        InstantiationError(f"Arguments are not sufficiently instantiated{suffix}"),
        Atom("instantiation_error"),
    )


def type_error(expected: str, culprit: Term) -> QueryTypeError:
    return with_ball(
        QueryTypeError(
            f"Type error: `{expected}' expected, found `{_text(culprit)}' ({describe(culprit)})",
            expected=expected,
        ),
        Struct("type_error", (Atom(expected), culprit)),
    )


def domain_error(domain: str, culprit: Term) -> QueryDomainError:
    return with_ball(
        QueryDomainError(
            f"Domain error: `{domain}' expected, found `{_text(culprit)}'", expected=domain
        ),
        Struct("domain_error", (Atom(domain), culprit)),
    )


def permission_error(action: str, kind: str, culprit: Term) -> QueryPermissionError:
    return with_ball(
        QueryPermissionError(f"No permission to {action} {kind} `{_text(culprit)}'"),
        Struct("permission_error", (Atom(action), Atom(kind), culprit)),
    )


def existence_error(kind: str, culprit: Term) -> QueryError:
    return with_ball(
        QueryError(f"Unknown {kind}: {_text(culprit)}"),
        Struct("existence_error", (Atom(kind), culprit)),
    )


def unknown_procedure(name: str, arity: int) -> UnknownPredicate:
    return with_ball(
        UnknownPredicate(name, arity),
        Struct("existence_error", (Atom("procedure"), Struct("/", (Atom(name), arity)))),
    )


def resource_error(what: str) -> ResourceLimitExceeded:
    """A result too large to build (SWI-Prolog reports ``resource_error(stack)``)."""
    return with_ball(
        ResourceLimitExceeded(f"Not enough resources: {what}"),
        Struct("resource_error", (Atom(what),)),
    )


def representation_error(what: str) -> RepresentationError:
    return with_ball(
        RepresentationError(f"Cannot represent due to `{what}'"),
        Struct("representation_error", (Atom(what),)),
    )


def evaluation_error(what: str) -> EvaluationError:
    return with_ball(
        EvaluationError(f"Arithmetic: evaluation error: {what}"),
        Struct("evaluation_error", (Atom(what),)),
    )


def syntax_error(what: str) -> QuerySyntaxError:
    return with_ball(
        QuerySyntaxError(f"Syntax error: {what}"), Struct("syntax_error", (Atom(what),))
    )


def system_error(message: str) -> QueryError:
    return with_ball(
        QueryError(f"internal error in a built-in: {message}"),
        Struct("system_error", (Atom(message),)),
    )


class Thrown(QueryError):
    """Carrier of a ``throw/1`` ball inside the machine (never escapes a query: an
    uncaught ball is reported as a plain QueryError)."""


def error_term(exc: ArtprofError) -> Term:
    """The ball a Prolog ``catch/3`` sees for a core error: the ISO ``error(Formal,
    Context)`` term the raiser attached, else one made from the error's class."""
    # The error tree keeps balls untyped (it does not know terms); what this package
    # stores there is always a term.
    if isinstance(exc, Thrown):
        thrown: Term = exc.details["ball"]
        return thrown
    ball: Term | None = exc.ball
    if ball is not None:
        return ball
    formal: Term
    if isinstance(exc, InstantiationError):
        formal = Atom("instantiation_error")
    elif isinstance(exc, UnknownPredicate):
        name, _, arity = exc.indicator.rpartition("/")
        formal = Struct(
            "existence_error", (Atom("procedure"), Struct("/", (Atom(name), int(arity))))
        )
    elif isinstance(exc, QueryTypeError):
        formal = Struct("type_error", (Atom(exc.details.get("expected", "unknown")), Var()))
    elif isinstance(exc, EvaluationError):
        what = exc.details.get("error")
        formal = Struct("evaluation_error", (Atom(what if isinstance(what, str) else "undefined"),))
    elif isinstance(exc, QueryTimeout):
        return Atom("time_limit_exceeded")
    elif isinstance(exc, ResourceLimitExceeded):
        formal = Struct("resource_error", (Atom("memory"),))
    elif isinstance(exc, QuerySyntaxError):
        formal = Struct("syntax_error", (Atom(exc.message),))
    elif isinstance(exc, InvalidInput):
        formal = Struct("domain_error", (Atom(exc.code), Atom(exc.message)))
    else:
        # an error of another package (perception_unavailable, ...): error(Code, Message)
        return Struct("error", (Atom(exc.code), Atom(exc.message)))
    return Struct("error", (formal, Struct("context", (Var(), Atom(exc.message)))))
