"""json_prolog over HTTP: query / next_solution / finish, and one-shot queries.

Solving runs in the thread pool, so a long query never blocks the event loop; the
engine's time limit stops a runaway one.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, status
from fastapi.responses import JSONResponse
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role
from artprof_server.api.deps import CallerDep, ServicesDep, role
from artprof_server.api.schemas.common import body_example, error_responses, model_example
from artprof_server.api.schemas.queries import (
    CreateQuery,
    CreateQueryResult,
    FinishResult,
    NextSolutionResult,
    RunQuery,
    RunQueryResult,
    Solution,
)
from artprof_server.sessions import Answer

# Documented here, not in app.py: the app adds the token check to this whole router.
router = APIRouter(tags=["queries"], responses=error_responses(401, 403))


def run_reply(answer: Answer) -> dict[str, Any]:
    """The body of a runQuery reply (``warnings`` only when there are some)."""
    reply: dict[str, Any] = {"solutions": answer.solutions, "more": answer.more}
    if answer.warnings:
        reply["warnings"] = answer.warnings
    return reply


def next_reply(found: list[Solution], warnings: list[str], *, many: bool) -> dict[str, Any]:
    """The body of a nextSolution reply: one ``solution``, or ``solutions`` when ``n``
    was given; the query's ``warnings`` only when there are some."""
    reply: dict[str, Any]
    if not found:
        reply = {"status": "NO_SOLUTION", **({"solutions": []} if many else {})}
    elif many:
        reply = {"status": "OK", "solutions": found}
    else:
        reply = {"status": "OK", "solution": found[0]}
    if warnings:
        reply["warnings"] = warnings
    return reply


@router.post(
    "/query",
    operation_id="runQuery",
    response_model=RunQueryResult,
    responses=error_responses(400, 422),
    openapi_extra=role(Role.READ) | body_example(model_example(RunQuery)),
)
async def run_query(body: RunQuery, services: ServicesDep, caller: CallerDep) -> JSONResponse:
    """All solutions of a goal (up to ``limit``): json_prolog's ``once`` / ``all_solutions``.
    A goal with side effects (``rdf_assert/3``, ``assertz/1``, ...) needs the write role
    (``rdf_register_prefix/2``: admin); a 403 says so before anything runs."""
    answer = await run_in_threadpool(services.queries.run, body.query, body.limit, caller)
    # The engine's encoding is already JSON-ready: skip re-validating it on the hot path.
    return JSONResponse(run_reply(answer))


@router.post(
    "/queries",
    operation_id="createQuery",
    status_code=status.HTTP_201_CREATED,
    response_model=CreateQueryResult,
    response_model_exclude_none=True,
    responses=error_responses(400, 409, 422),
    openapi_extra=role(Role.READ) | body_example(model_example(CreateQuery)),
)
async def create_query(
    body: CreateQuery, services: ServicesDep, caller: CallerDep
) -> CreateQueryResult:
    """Open a query (json_prolog ``query``); step it with ``nextSolution``. The query
    belongs to the token that opened it: no other token can step or finish it. A goal
    with side effects needs the write role, as for ``runQuery``."""
    session = await run_in_threadpool(services.queries.open, body.query, body.id, body.mode, caller)
    return CreateQueryResult(id=session.id, ok=True, message="", warnings=session.warnings or None)


@router.post(
    "/queries/{query_id}/next",
    operation_id="nextSolution",
    response_model=NextSolutionResult,
    response_model_exclude_none=True,
    responses=error_responses(400, 404, 422),
    openapi_extra=role(Role.READ),
)
async def next_solution(
    query_id: str,
    services: ServicesDep,
    caller: CallerDep,
    n: Annotated[int | None, Query(ge=1, description="Return up to n solutions as a list.")] = None,
) -> JSONResponse:
    """The next solution (json_prolog ``next_solution``), or up to ``n`` of them."""
    found, warnings = await run_in_threadpool(services.queries.step, query_id, n or 1, caller)
    return JSONResponse(next_reply(found, warnings, many=n is not None))


@router.delete(
    "/queries/{query_id}",
    operation_id="finishQuery",
    response_model=FinishResult,
    responses=error_responses(404, 422),
    openapi_extra=role(Role.READ),
)
def finish_query(query_id: str, services: ServicesDep, caller: CallerDep) -> FinishResult:
    """Finish one query (json_prolog ``finish``)."""
    services.queries.finish(query_id, caller)
    return FinishResult(finished=1)


@router.delete(
    "/queries",
    operation_id="finishAllQueries",
    response_model=FinishResult,
    openapi_extra=role(Role.ADMIN),
)
def finish_all_queries(services: ServicesDep) -> FinishResult:
    """Finish every open query of every token (json_prolog ``finish`` with id ``*``)."""
    return FinishResult(finished=services.queries.finish_all())
