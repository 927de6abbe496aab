"""The SPARQL 1.1 Protocol: query and update operations on ``/sparql``.

Thin: the protocol's parameters are read and checked here (one ``query`` or one
``update``, the dataset parameters, the request's media type), evaluation is
:class:`artprof_server.sparql.SparqlEngine`'s, result formats
:mod:`artprof_server.sparql.results`'.
"""

from __future__ import annotations

from typing import Annotated
from urllib.parse import parse_qsl

from fastapi import APIRouter, Header, Request, Response
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role, acting_as, require
from artprof_server.api.deps import ServicesDep, get_caller, role
from artprof_server.api.schemas.common import error_responses
from artprof_server.api.schemas.knowledge import ChangeResult
from artprof_server.errors import InvalidInput, UnsupportedMediaType
from artprof_server.sparql.results import BOOLEAN_MEDIA, GRAPH_MEDIA, RESULT_MEDIA, render

# Documented here, not in app.py: the app adds the token check to this whole router.
router = APIRouter(tags=["sparql"], responses=error_responses(401, 403))

QUERY_MEDIA = "application/sparql-query"
UPDATE_MEDIA = "application/sparql-update"
FORM_MEDIA = "application/x-www-form-urlencoded"
DATASET_PARAMETERS = ("default-graph-uri", "named-graph-uri")
# Update operations that create, empty, replace or drop whole graphs.
GRAPH_MANAGEMENT = frozenset({"create", "drop", "clear", "copy", "move"})
USING_PARAMETERS = ("using-graph-uri", "using-named-graph-uri")

_EXAMPLE_QUERY = "SELECT ?c WHERE { ?c rdfs:subClassOf artprof:Fruit } LIMIT 10"
_EXAMPLE_UPDATE = "INSERT DATA { artprof:cup1 a artprof:Cup }"
_QUERY_RESPONSES = {
    200: {
        "description": "Results (SELECT/ASK) or a graph (CONSTRUCT/DESCRIBE), by Accept",
        "content": {mt: {} for mt in (*RESULT_MEDIA, *GRAPH_MEDIA)},
    },
    **error_responses(400, 406, 415, 422),
}
_GRAPH_PARAMETERS = [
    {
        "name": name,
        "in": "query",
        "required": False,
        "schema": {"type": "array", "items": {"type": "string"}},
        "style": "form",
        "explode": True,
        "description": description,
    }
    for name, description in (
        ("default-graph-uri", "A graph of the query's default graph (repeatable)."),
        ("named-graph-uri", "A named graph of the query's dataset (repeatable)."),
        ("using-graph-uri", "A graph of an update's WHERE default graph (repeatable)."),
        ("using-named-graph-uri", "A named graph of an update's WHERE dataset (repeatable)."),
    )
]


def _one(params: list[tuple[str, str]], name: str) -> str | None:
    values = [v for k, v in params if k == name]
    if len(values) > 1:
        raise InvalidInput(f"the SPARQL protocol allows one {name!r} parameter, got {len(values)}")
    return values[0] if values else None


def _many(params: list[tuple[str, str]], name: str) -> list[str] | None:
    values = [v for k, v in params if k == name]
    return values or None


def _check_known(params: list[tuple[str, str]], operation: str) -> None:
    """Dataset parameters of the other operation are a client mistake, not ignorable."""
    wrong = USING_PARAMETERS if operation == "query" else DATASET_PARAMETERS
    for name in wrong:
        if any(k == name for k, _ in params):
            raise InvalidInput(f"{name!r} is not a parameter of a SPARQL {operation}")


def _run_query(
    services: ServicesDep, text: str, params: list[tuple[str, str]], accept: str | None
) -> Response:
    _check_known(params, "query")
    result = services.sparql.query(
        text,
        default_graph_uris=_many(params, "default-graph-uri"),
        named_graph_uris=_many(params, "named-graph-uri"),
    )
    body, media = render(result, accept)
    return Response(content=body, media_type=media)


def _run_update(
    request: Request, services: ServicesDep, text: str, params: list[tuple[str, str]]
) -> Response:
    _check_known(params, "update")
    # An update needs the write role; one that manages whole graphs, the admin role
    # (as DELETE /store does). Decided from the parsed request, before it runs.
    operations = services.sparql.update_operations(text)
    needed = Role.ADMIN if operations & GRAPH_MANAGEMENT else Role.WRITE
    require(
        get_caller(request),
        needed,
        "a SPARQL update"
        + (
            f" with {', '.join(sorted(operations & GRAPH_MANAGEMENT)).upper()}"
            if needed is Role.ADMIN
            else ""
        ),
    )
    with acting_as(get_caller(request).role):  # a change to the TBox needs admin
        summary = services.sparql.update(
            text,
            using_graph_uris=_many(params, "using-graph-uri"),
            using_named_graph_uris=_many(params, "using-named-graph-uri"),
        )
    body = ChangeResult(added=summary.added, removed=summary.removed)
    return Response(content=body.model_dump_json(), media_type="application/json")


@router.get(
    "/sparql",
    operation_id="sparqlQuery",
    responses=_QUERY_RESPONSES,
    response_class=Response,
    openapi_extra=role(Role.READ)
    | {
        "parameters": [
            {
                "name": "query",
                "in": "query",
                "required": True,
                "schema": {"type": "string", "minLength": 1},
                "description": "A SPARQL 1.1 query (exactly one).",
                "example": _EXAMPLE_QUERY,
            },
            *_GRAPH_PARAMETERS[:2],
        ]
    },
)
async def sparql_get(
    request: Request,
    services: ServicesDep,
    accept: Annotated[str | None, Header()] = None,
) -> Response:
    """SPARQL query by GET (``?query=``; updates need POST)."""
    params = list(request.query_params.multi_items())
    if _one(params, "update") is not None:
        raise InvalidInput("a SPARQL update must be sent by POST")
    text = _one(params, "query")
    if text is None or not text.strip():
        raise InvalidInput("GET /sparql needs one non-empty 'query' parameter")
    return await run_in_threadpool(_run_query, services, text, params, accept)


@router.post(
    "/sparql",
    operation_id="sparqlQueryPost",
    responses={
        **_QUERY_RESPONSES,
        200: {
            "description": "Query results by Accept, or for an update what it changed",
            "content": {
                **{mt: {} for mt in (*RESULT_MEDIA, *GRAPH_MEDIA) if mt != "application/json"},
                "application/json": {"schema": {"$ref": "#/components/schemas/ChangeResult"}},
            },
        },
    },
    response_class=Response,
    openapi_extra=role(Role.READ)
    | {
        "parameters": _GRAPH_PARAMETERS,
        "requestBody": {
            "required": True,
            "content": {
                QUERY_MEDIA: {"schema": {"type": "string"}, "example": _EXAMPLE_QUERY},
                UPDATE_MEDIA: {"schema": {"type": "string"}, "example": _EXAMPLE_UPDATE},
                FORM_MEDIA: {
                    "schema": {
                        "type": "object",
                        "properties": {
                            "query": {"type": "string"},
                            "update": {"type": "string"},
                            **{
                                p["name"]: {"type": "array", "items": {"type": "string"}}
                                for p in _GRAPH_PARAMETERS
                            },
                        },
                    },
                    "example": {"query": _EXAMPLE_QUERY},
                },
            },
        },
    },
)
async def sparql_post(
    request: Request,
    services: ServicesDep,
    accept: Annotated[str | None, Header()] = None,
) -> Response:
    """SPARQL query or update by POST: a raw ``application/sparql-query`` or
    ``application/sparql-update`` body, or a form with ``query=`` or ``update=``.

    An update is applied as one write (all of its operations or none) and answers
    ``{"added", "removed"}``."""
    media = request.headers.get("content-type", "").split(";")[0].strip().lower()
    params = list(request.query_params.multi_items())
    raw = await request.body()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InvalidInput("the request body is not UTF-8") from None
    if media == FORM_MEDIA:
        params += parse_qsl(text, keep_blank_values=True)
        query, update = _one(params, "query"), _one(params, "update")
        if query is not None and update is not None:
            raise InvalidInput("a SPARQL request carries 'query' or 'update', not both")
        if query is None and update is None:
            raise InvalidInput("the form needs a 'query' or an 'update' field")
        if update is not None:
            return await run_in_threadpool(_run_update, request, services, update, params)
        text = query or ""
    elif media == UPDATE_MEDIA:
        return await run_in_threadpool(_run_update, request, services, text, params)
    elif media != QUERY_MEDIA:
        raise UnsupportedMediaType(
            f"POST /sparql reads {QUERY_MEDIA}, {UPDATE_MEDIA} or {FORM_MEDIA}, "
            f"not {media or 'no type'}",
            content_type=media,
            accepted=[QUERY_MEDIA, UPDATE_MEDIA, FORM_MEDIA],
        )
    if not text.strip():
        raise InvalidInput("empty SPARQL query")
    return await run_in_threadpool(_run_query, services, text, params, accept)


__all__ = ["BOOLEAN_MEDIA", "router"]
