"""The SPARQL 1.1 Graph Store HTTP Protocol at ``/store`` (``?graph=<IRI>`` or
``?default``) and the list of graphs at ``/graphs``. Thin: the operations are
:mod:`artprof_server.sparql.graph_store`'s."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Request, Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role, acting_as
from artprof_server.api.deps import ServicesDep, get_caller, role
from artprof_server.api.schemas.common import JSON_LD_SCHEMA, error_responses, rdf_body_schemas
from artprof_server.api.schemas.knowledge import ChangeResult
from artprof_server.errors import InvalidInput, UnsupportedMediaType
from artprof_server.kb.store import GraphName, graph_iri, graph_reference
from artprof_server.sparql import graph_store
from artprof_server.sparql.results import negotiate

router = APIRouter(tags=["graphs"], responses=error_responses(401, 403))

_TARGET_PARAMETERS = [
    {
        "name": "graph",
        "in": "query",
        "required": False,
        "schema": {"type": "string", "minLength": 1},
        "description": "The graph's IRI (e.g. urn:artprof:graph:abox or a client graph's).",
    },
    {
        "name": "default",
        "in": "query",
        "required": False,
        "schema": {"type": "string", "enum": [""]},
        "allowEmptyValue": True,
        "description": "The default graph (abox, where writes without a graph go).",
    },
]
_GRAPH_BODY = {
    "required": True,
    "content": rdf_body_schemas(graph_store.READ_FORMATS)
    | {
        "application/ld+json": {
            "schema": JSON_LD_SCHEMA,
            "example": {
                "@id": "http://example.org/cup1",
                "@type": "http://artprof.org/ontology#Cup",
            },
        }
    },
}
_READ_RESPONSES = {
    200: {
        "description": "The graph (or with neither parameter the whole dataset), by Accept",
        "content": {m: {} for m in (*graph_store.GRAPH_FORMATS, *graph_store.DATASET_FORMATS)},
    },
    **error_responses(400, 404, 406, 422),
}
_WRITE_RESPONSES = {
    201: {"description": "The graph was created", "model": ChangeResult},
    **error_responses(400, 404, 415, 422),
}


class GraphInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")

    iri: str = Field(description="The graph's IRI (what GRAPH, FROM and /store name).")
    name: str = Field(description="tbox, abox or plans for a built-in graph, else the IRI.")
    triples: int


class GraphList(BaseModel):
    graphs: list[GraphInfo]


def _target(request: Request, required: bool) -> GraphName | None:
    params = request.query_params
    graphs = params.getlist("graph")
    default = "default" in params
    if len(graphs) > 1:
        raise InvalidInput("name one graph: 'graph' given more than once")
    if graphs and default:
        raise InvalidInput("give 'graph' or 'default', not both")
    if default and any(value for value in params.getlist("default")):
        # The Graph Store Protocol's ?default takes no value; one given is a mistake
        # (?default=tbox does not select the TBox), not a wish to be ignored.
        raise InvalidInput("'default' takes no value: ?default names the default graph")
    if graphs:
        return graph_reference(graphs[0])
    if default:
        return "abox"
    if required:
        raise InvalidInput("name the graph: ?graph=<IRI> or ?default")
    return None


def _format(content_type: str | None) -> str:
    media = (content_type or "").split(";")[0].strip().lower()
    rdf_format = graph_store.READ_FORMATS.get(media)
    if rdf_format is None:
        raise UnsupportedMediaType(
            f"cannot read a graph of type {media or 'none'}; send one of "
            + ", ".join(graph_store.READ_FORMATS),
            content_type=media,
            accepted=list(graph_store.READ_FORMATS),
        )
    return rdf_format


def _read(services: ServicesDep, request: Request, accept: str | None) -> Response:
    graph = _target(request, required=False)
    if graph is None:
        media = negotiate(accept, graph_store.DATASET_FORMATS, "application/trig")
        body = graph_store.serialize_dataset(services.kb, graph_store.DATASET_FORMATS[media])
    else:
        media = negotiate(accept, graph_store.GRAPH_FORMATS, "text/turtle")
        body = graph_store.serialize_graph(services.kb, graph, graph_store.GRAPH_FORMATS[media])
    return Response(content=body, media_type=media)


@router.get(
    "/store",
    operation_id="getGraph",
    response_class=Response,
    responses=_READ_RESPONSES,
    openapi_extra=role(Role.READ) | {"parameters": _TARGET_PARAMETERS},
)
async def get_graph(
    request: Request, services: ServicesDep, accept: Annotated[str | None, Header()] = None
) -> Response:
    """A graph in the accepted RDF format (Turtle by default); with neither ``graph``
    nor ``default`` the whole dataset (TriG, N-Quads or JSON-LD)."""
    return await run_in_threadpool(_read, services, request, accept)


@router.head(
    "/store",
    operation_id="headGraph",
    response_class=Response,
    responses=_READ_RESPONSES,
    openapi_extra=role(Role.READ) | {"parameters": _TARGET_PARAMETERS},
)
async def head_graph(
    request: Request, services: ServicesDep, accept: Annotated[str | None, Header()] = None
) -> Response:
    """As GET, headers only."""
    full = await run_in_threadpool(_read, services, request, accept)
    return Response(
        status_code=full.status_code,
        headers={"content-length": str(len(full.body))},
        media_type=full.media_type,
    )


async def _write(request: Request, services: ServicesDep, replace: bool) -> Response:
    graph = _target(request, required=True)
    assert graph is not None
    rdf_format = _format(request.headers.get("content-type"))
    data = await request.body()
    role = get_caller(request).role

    def write() -> graph_store.WriteOutcome:
        with acting_as(role):  # the knowledge base holds a write to the TBox to admin
            return graph_store.write_graph(services.kb, graph, data, rdf_format, replace=replace)

    outcome = await run_in_threadpool(write)
    body = ChangeResult(added=outcome.summary.added, removed=outcome.summary.removed)
    return Response(
        content=body.model_dump_json(),
        status_code=201 if outcome.created else 200,
        media_type="application/json",
    )


@router.put(
    "/store",
    operation_id="putGraph",
    response_model=ChangeResult,
    responses=_WRITE_RESPONSES,
    openapi_extra=role(Role.WRITE) | {"parameters": _TARGET_PARAMETERS, "requestBody": _GRAPH_BODY},
)
async def put_graph(request: Request, services: ServicesDep) -> Response:
    """Replace the graph's content with the document (all or nothing); 201 when the
    graph is new."""
    return await _write(request, services, replace=True)


@router.post(
    "/store",
    operation_id="postGraph",
    response_model=ChangeResult,
    responses=_WRITE_RESPONSES,
    openapi_extra=role(Role.WRITE) | {"parameters": _TARGET_PARAMETERS, "requestBody": _GRAPH_BODY},
)
async def post_graph(request: Request, services: ServicesDep) -> Response:
    """Merge the document into the graph (all or nothing); 201 when the graph is new."""
    return await _write(request, services, replace=False)


@router.delete(
    "/store",
    operation_id="deleteGraph",
    response_model=ChangeResult,
    responses=error_responses(400, 404, 422),
    openapi_extra=role(Role.ADMIN) | {"parameters": _TARGET_PARAMETERS},
)
async def delete_graph(request: Request, services: ServicesDep) -> ChangeResult:
    """Drop a client graph with its triples, or empty a built-in one."""
    graph = _target(request, required=True)
    assert graph is not None
    summary = await run_in_threadpool(graph_store.delete_graph, services.kb, graph)
    return ChangeResult(removed=summary.removed)


@router.get(
    "/graphs", operation_id="listGraphs", response_model=GraphList, openapi_extra=role(Role.READ)
)
def list_graphs(services: ServicesDep) -> GraphList:
    """Every graph of the knowledge base with its IRI and size."""
    with services.kb.lock:
        return GraphList(
            graphs=[
                GraphInfo(iri=str(graph_iri(name)), name=name, triples=services.kb.graph_size(name))
                for name in services.kb.graph_names()
            ]
        )
