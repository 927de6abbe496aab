"""Writing knowledge: triples, ontology documents, rule files, prefixes."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Body, Query, Request
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role, acting_as
from artprof_server.api.deps import CallerDep, ServicesDep, role
from artprof_server.api.schemas.common import (
    JSON_LD_SCHEMA,
    RDF_TEXT_SCHEMA,
    body_example,
    error_responses,
    model_example,
    rdf_body_schemas,
)
from artprof_server.api.schemas.knowledge import (
    ChangeResult,
    Prefix,
    PrefixTable,
    RulesResult,
    TripleBatch,
    TripleRemoval,
)
from artprof_server.errors import InvalidInput, UnsupportedMediaType
from artprof_server.kb import Triple, nodes
from artprof_server.kb.store import graph_reference

# Documented here, not in app.py: the app adds the token check to this whole router.
router = APIRouter(tags=["knowledge"], responses=error_responses(401, 403))

RDF_CONTENT_TYPES = {
    "text/turtle": "turtle",
    "application/x-turtle": "turtle",
    "application/rdf+xml": "xml",
    "application/xml": "xml",
    "text/xml": "xml",
    "application/owl+xml": "xml",
    "application/n-triples": "nt",
    "text/n3": "n3",
    "application/ld+json": "json-ld",
}

# Request-body examples of loadOntology in the OpenAPI document.
TURTLE_EXAMPLE = """@prefix artprof: <http://artprof.org/ontology#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
artprof:Pear rdfs:subClassOf artprof:Fruit .
"""
JSONLD_EXAMPLE = {
    "@id": "http://artprof.org/ontology#Pear",
    "http://www.w3.org/2000/01/rdf-schema#subClassOf": {"@id": "http://artprof.org/ontology#Fruit"},
}


def _triples(batch: TripleRemoval, services: ServicesDep) -> list[Triple]:
    prefixes = services.kb.prefixes
    return [
        nodes.triple(
            t.subject,
            t.predicate,
            t.object if isinstance(t.object, str) else t.object.model_dump(),
            prefixes,
            index=i,
        )
        for i, t in enumerate(batch.triples)
    ]


@router.post(
    "/triples",
    operation_id="assertTriples",
    response_model=ChangeResult,
    responses=error_responses(400, 422),
    openapi_extra=role(Role.WRITE) | body_example(model_example(TripleBatch)),
)
def assert_triples(batch: TripleBatch, services: ServicesDep, caller: CallerDep) -> ChangeResult:
    """Add triples; the batch is validated whole and applied whole, or not at all. With
    ``ttl`` they expire after that many seconds (removed in one write). Into the TBox:
    the admin role."""
    if batch.ttl is not None and batch.graph != "abox":
        raise InvalidInput("ttl applies to the ABox only; the TBox does not expire", field="ttl")
    with acting_as(caller.role):  # the knowledge base holds a write to the TBox to admin
        summary = services.kb.add(_triples(batch, services), graph=batch.graph, lifespan=batch.ttl)
    return ChangeResult(added=summary.added)


@router.delete(
    "/triples",
    operation_id="retractTriples",
    response_model=ChangeResult,
    responses=error_responses(400, 422),
    openapi_extra=role(Role.WRITE) | body_example(model_example(TripleRemoval)),
)
def retract_triples(batch: TripleRemoval, services: ServicesDep, caller: CallerDep) -> ChangeResult:
    """Remove exactly these triples from the named graph, all together. From the TBox:
    the admin role."""
    with acting_as(caller.role):
        summary = services.kb.remove(_triples(batch, services), graph=batch.graph)
    return ChangeResult(removed=summary.removed)


@router.delete(
    "/graphs/{graph}",
    operation_id="clearGraph",
    response_model=ChangeResult,
    responses=error_responses(422),
    openapi_extra=role(Role.ADMIN),
)
def clear_graph(graph: Literal["abox", "tbox"], services: ServicesDep) -> ChangeResult:
    """Remove every triple of the ABox (what perception and the robot reported) or the
    TBox, in one write. Plans keep their own graph; delete them with ``deletePlan``."""
    summary = services.kb.clear(graph)
    return ChangeResult(removed=summary.removed)


@router.post(
    "/ontologies",
    operation_id="loadOntology",
    response_model=ChangeResult,
    responses=error_responses(400, 415, 422),
    openapi_extra=role(Role.ADMIN)
    | {
        "requestBody": {
            "required": True,
            "content": rdf_body_schemas(RDF_CONTENT_TYPES)
            | {
                "text/turtle": {"schema": RDF_TEXT_SCHEMA, "example": TURTLE_EXAMPLE},
                "application/ld+json": {"schema": JSON_LD_SCHEMA, "example": JSONLD_EXAMPLE},
            },
        }
    },
)
async def load_ontology(
    request: Request,
    services: ServicesDep,
    graph: Annotated[
        str,
        Query(description="tbox, abox, or the IRI of a graph (a new one is created by the load)."),
    ] = "tbox",
    source: Annotated[str, Query(max_length=200)] = "<posted>",
) -> ChangeResult:
    """Load an RDF document (Turtle, RDF/XML, N-Triples, JSON-LD ... by Content-Type)
    into the TBox (default), the ABox or a named graph: all of it, or nothing when it
    does not parse."""
    # The raw body, whatever its type: a declared body parameter would have FastAPI
    # decode a JSON-LD document as JSON and then refuse it as not bytes.
    content = await request.body()
    if not content.strip():
        raise InvalidInput("the request body is empty: an RDF document is needed")
    media = request.headers.get("content-type", "text/turtle").split(";")[0].strip().lower()
    rdf_format = RDF_CONTENT_TYPES.get(media)
    if rdf_format is None:
        raise UnsupportedMediaType(
            f"unsupported Content-Type {media!r}; use one of {', '.join(RDF_CONTENT_TYPES)}",
            content_type=media,
            accepted=list(RDF_CONTENT_TYPES),
        )
    target = graph_reference(graph)
    if target == "plans":
        raise InvalidInput(
            "the plans graph is the planner's; load into tbox, abox or a named graph"
        )
    summary = await run_in_threadpool(services.kb.load, content, rdf_format, source, target)
    return ChangeResult(added=summary.added)


@router.post(
    "/rules",
    operation_id="loadRules",
    response_model=RulesResult,
    responses=error_responses(400, 422),
    openapi_extra=role(Role.ADMIN)
    | {
        "requestBody": {
            "required": True,
            "content": {
                "text/plain": {
                    "schema": {"type": "string", "minLength": 1},
                    "example": "reachable(X) :- rdf_has(X, artprof:latestDetection, _).\n",
                }
            },
        }
    },
)
async def load_rules(
    services: ServicesDep,
    text: Annotated[bytes, Body(media_type="text/plain")],
    source: Annotated[
        str,
        Query(
            min_length=1,
            max_length=200,
            description="Name of this rule text; posting the same source again replaces it.",
        ),
    ] = "http",
) -> RulesResult:
    """Consult Prolog clauses: the whole text is accepted or none of it."""
    try:
        decoded = text.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"rule text is not UTF-8: {exc}") from None
    predicates = await run_in_threadpool(services.consult, decoded, source)
    return RulesResult(source=source, predicates=list(predicates))


@router.get(
    "/prefixes",
    operation_id="listPrefixes",
    response_model=PrefixTable,
    openapi_extra=role(Role.READ),
)
def list_prefixes(services: ServicesDep) -> PrefixTable:
    return PrefixTable(prefixes=dict(services.kb.prefixes.items()))


@router.post(
    "/prefixes",
    operation_id="registerPrefix",
    response_model=PrefixTable,
    responses=error_responses(400, 422),
    openapi_extra=role(Role.ADMIN) | body_example(model_example(Prefix)),
)
def register_prefix(body: Prefix, services: ServicesDep) -> PrefixTable:
    """Register ``prefix`` for ``iri`` (``rdf_register_prefix/2``) for later queries."""
    services.kb.prefixes.register(body.prefix, body.iri)
    return PrefixTable(prefixes=dict(services.kb.prefixes.items()))
