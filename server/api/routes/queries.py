"""json_prolog over HTTP: query / next_solution / finish, and one-shot queries.

Solving runs in the thread pool, so a long query never blocks the event loop; the
engine's time limit stops a runaway one.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status
from fastapi.responses import JSONResponse
from starlette.concurrency import run_in_threadpool

from artprof_server.api.deps import ServicesDep
from artprof_server.api.schemas.common import body_example, error_responses, model_example
from artprof_server.api.schemas.queries import (
    CreateQuery,
    CreateQueryResult,
    FinishResult,
    NextSolutionResult,
    RunQuery,
    RunQueryResult,
)

# Documented here, not in app.py: the app adds the token check to this whole router.
router = APIRouter(tags=["queries"], responses=error_responses(401))


@router.post(
    "/query",
    operation_id="runQuery",
    response_model=RunQueryResult,
    responses=error_responses(400, 422),
    openapi_extra=body_example(model_example(RunQuery)),
)
async def run_query(body: RunQuery, services: ServicesDep) -> JSONResponse:
    """All solutions of a goal (up to ``limit``): json_prolog's ``once`` / ``all_solutions``."""
    solutions, more = await run_in_threadpool(services.queries.run, body.query, body.limit)
    # The engine's encoding is already JSON-ready: skip re-validating it on the hot path.
    return JSONResponse({"solutions": solutions, "more": more})


@router.post(
    "/queries",
    operation_id="createQuery",
    status_code=status.HTTP_201_CREATED,
    response_model=CreateQueryResult,
    responses=error_responses(400, 409, 422),
    openapi_extra=body_example(model_example(CreateQuery)),
)
async def create_query(body: CreateQuery, services: ServicesDep) -> CreateQueryResult:
    """Open a query (json_prolog ``query``); step it with ``nextSolution``."""
    session = await run_in_threadpool(services.queries.open, body.query, body.id, body.mode)
    return CreateQueryResult(id=session.id, ok=True, message="")


@router.post(
    "/queries/{query_id}/next",
    operation_id="nextSolution",
    response_model=NextSolutionResult,
    response_model_exclude_none=True,
    responses=error_responses(400, 404, 422),
)
async def next_solution(
    query_id: str,
    services: ServicesDep,
    n: Annotated[int | None, Query(ge=1, description="Return up to n solutions as a list.")] = None,
) -> JSONResponse:
    """The next solution (json_prolog ``next_solution``), or up to ``n`` of them."""
    found = await run_in_threadpool(services.queries.next, query_id, n or 1)
    if not found:
        return JSONResponse({"status": "NO_SOLUTION", **({"solutions": []} if n else {})})
    if n is None:
        return JSONResponse({"status": "OK", "solution": found[0]})
    return JSONResponse({"status": "OK", "solutions": found})


@router.delete(
    "/queries/{query_id}",
    operation_id="finishQuery",
    response_model=FinishResult,
    responses=error_responses(404, 422),
)
def finish_query(query_id: str, services: ServicesDep) -> FinishResult:
    """Finish one query (json_prolog ``finish``)."""
    services.queries.finish(query_id)
    return FinishResult(finished=1)


@router.delete("/queries", operation_id="finishAllQueries", response_model=FinishResult)
def finish_all_queries(services: ServicesDep) -> FinishResult:
    """Finish every open query (json_prolog ``finish`` with id ``*``)."""
    return FinishResult(finished=services.queries.finish_all())
