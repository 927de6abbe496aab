"""The one place where core exceptions become HTTP responses.

Every error body has the same shape (:class:`~artprof_server.api.schemas.common.ErrorBody`):
``{"error": code, "message": text, "details": {...}}``; json_prolog-style status words
(``QUERY_FAILED``, ``WRONG_ID``) ride along in ``status`` where they apply.
"""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from artprof_server.errors import (
    ArtprofError,
    Conflict,
    Forbidden,
    InvalidInput,
    NotAcceptable,
    NotFound,
    PayloadTooLarge,
    PerceptionUnavailable,
    QueryError,
    StoreError,
    Unauthenticated,
    UnsupportedMediaType,
    WrongQueryId,
)
from artprof_server.query import with_error

log = logging.getLogger("artprof.api")

# Most specific first: the first class an error is an instance of decides.
STATUS_BY_ERROR: tuple[tuple[type[ArtprofError], int], ...] = (
    (Unauthenticated, 401),
    (Forbidden, 403),
    (PayloadTooLarge, 413),
    (WrongQueryId, 404),
    (NotFound, 404),
    (Conflict, 409),
    (PerceptionUnavailable, 502),
    (StoreError, 503),
    (NotAcceptable, 406),
    (UnsupportedMediaType, 415),
    (QueryError, 400),
    (InvalidInput, 400),
    (ArtprofError, 400),
)


def status_for(exc: ArtprofError) -> int:
    for cls, status in STATUS_BY_ERROR:
        if isinstance(exc, cls):
            return status
    return 500


def error_body(
    code: str,
    message: str,
    details: dict[str, object] | None = None,
    json_prolog_status: str | None = None,
) -> dict[str, object]:
    body: dict[str, object] = {"error": code, "message": message, "details": details or {}}
    if json_prolog_status is not None:
        body["status"] = json_prolog_status
    return body


def error_response(
    http_status: int,
    code: str,
    message: str,
    details: dict[str, object] | None = None,
    json_prolog_status: str | None = None,
) -> JSONResponse:
    body = error_body(code, message, details, json_prolog_status)
    return JSONResponse(status_code=http_status, content=body)


def status_word(exc: ArtprofError) -> str | None:
    if isinstance(exc, WrongQueryId):
        return "WRONG_ID"
    if isinstance(exc, QueryError):
        return "QUERY_FAILED"
    return None


def error_payload(exc: ArtprofError) -> tuple[int, dict[str, object]]:
    """The HTTP status and body of a core error (the app's handler and the fast path).
    A Prolog error's ``details.error`` is its error term in json_prolog's encoding,
    whichever path raised it (a query, a consult, a rule upload)."""
    if exc.ball is not None:
        with_error(exc)
    body = error_body(exc.code, exc.message, exc.details, status_word(exc))
    return status_for(exc), body


def unexpected_payload(exc: Exception) -> tuple[int, dict[str, object]]:
    """The 500 for a bug: logged with its traceback, named in the body."""
    log.exception("unhandled error", exc_info=exc)
    return 500, error_body("internal_error", f"internal error: {type(exc).__name__}: {exc}")


async def _artprof_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ArtprofError)
    http_status, body = error_payload(exc)
    response = JSONResponse(status_code=http_status, content=body)
    if isinstance(exc, Unauthenticated):
        response.headers["WWW-Authenticate"] = "Bearer"
    return response


async def _validation_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [
        {"loc": list(e.get("loc", ())), "msg": e.get("msg", ""), "type": e.get("type", "")}
        for e in exc.errors()
    ]
    where = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in errors[:5])
    return error_response(422, "validation_error", f"invalid request: {where}", {"errors": errors})


def allowed_methods(request: Request) -> list[str]:
    """Every method some route of the app answers at the request's path: the ``Allow``
    header of a 405 (RFC 9110). Starlette names only the first route that matched the
    path, and GET and POST of one path are often two routes."""
    from starlette.routing import Match, Route

    from artprof_server.api.deps import app_routes

    methods: set[str] = set()
    scope = {**request.scope, "method": "GET"}
    for route in app_routes(request.app.router.routes):
        if isinstance(route, Route) and route.methods:
            match, _ = route.matches(scope)
            if match is not Match.NONE:
                methods |= route.methods
    return sorted(methods)


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    code = {401: "unauthorized", 403: "forbidden", 404: "not_found", 405: "method_not_allowed"}.get(
        exc.status_code, "http_error"
    )
    response = error_response(exc.status_code, code, str(exc.detail))
    if exc.status_code == 405:
        response.headers["Allow"] = ", ".join(allowed_methods(request))
    return response


async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
    http_status, body = unexpected_payload(exc)
    return JSONResponse(status_code=http_status, content=body)


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ArtprofError, _artprof_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected)
