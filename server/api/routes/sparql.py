"""SPARQL 1.1 Protocol (query operation) over the union of the knowledge base's graphs.

Read-only: updates go through ``/triples``, so the write path stays single and the
reasoning caches stay right.
"""

from __future__ import annotations

from typing import Annotated
from urllib.parse import parse_qs

from fastapi import APIRouter, Header, Query, Request, Response
from rdflib import BNode, Literal
from rdflib.query import Result
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role
from artprof_server.api.deps import ServicesDep, role
from artprof_server.api.schemas.common import error_responses
from artprof_server.errors import ArtprofError, InvalidInput, QuerySyntaxError

# Documented here, not in app.py: the app adds the token check to this whole router.
router = APIRouter(tags=["sparql"], responses=error_responses(401, 403))

RESULT_FORMATS = {  # media type -> rdflib result serializer
    "application/sparql-results+json": "json",
    "application/json": "json",
    "application/sparql-results+xml": "xml",
    "application/xml": "xml",
    "text/csv": "csv",
    "text/tab-separated-values": "tsv",  # rdflib has no TSV serializer: see _tsv
}
# ASK has a boolean, which only the JSON and XML result formats can carry (SPARQL 1.1
# CSV/TSV define rows only); a client asking CSV for ASK gets the JSON default.
BOOLEAN_FORMATS = {mt: f for mt, f in RESULT_FORMATS.items() if f in ("json", "xml")}
GRAPH_FORMATS = {  # for CONSTRUCT / DESCRIBE
    "text/turtle": "turtle",
    "application/n-triples": "nt",
    "application/rdf+xml": "xml",
    "application/ld+json": "json-ld",
}

_RESPONSES = {
    200: {
        "description": "Results (SELECT/ASK) or a graph (CONSTRUCT/DESCRIBE), by Accept",
        "content": {mt: {} for mt in (*RESULT_FORMATS, *GRAPH_FORMATS)},
    },
    **error_responses(400, 422),
}
_EXAMPLE_QUERY = "SELECT ?c WHERE { ?c rdfs:subClassOf artprof:Fruit } LIMIT 10"


def _negotiate(accept: str, table: dict[str, str], default: str) -> str:
    """The first media type of ``accept`` (in q order) that ``table`` knows, else default."""
    ranked: list[tuple[float, int, str]] = []
    for i, part in enumerate(accept.split(",")):
        fields = [f.strip() for f in part.split(";")]
        q = 1.0
        for f in fields[1:]:
            if f.startswith("q="):
                try:
                    q = float(f[2:])
                except ValueError:
                    q = 0.0
        ranked.append((-q, i, fields[0].lower()))
    for _, _, media in sorted(ranked):
        if media in table:
            return media
        if media in ("*/*", "application/*", "text/*"):
            return default
    return default


def _tsv_term(term: object) -> str:
    """One RDF term in SPARQL 1.1 TSV (Turtle syntax, one line, tabs escaped)."""
    if term is None:
        return ""
    if isinstance(term, BNode):
        return f"_:{term}"
    if isinstance(term, Literal):
        text = (
            str(term)
            .replace("\\", "\\\\")
            .replace('"', '\\"')
            .replace("\n", "\\n")
            .replace("\r", "\\r")
            .replace("\t", "\\t")
        )
        if term.language:
            return f'"{text}"@{term.language}'
        if term.datatype:
            return f'"{text}"^^<{term.datatype}>'
        return f'"{text}"'
    return f"<{term}>"


def _tsv(result: Result) -> str:
    """SELECT results as text/tab-separated-values (rdflib serializes only csv/json/xml)."""
    names = list(result.vars or [])
    lines = ["\t".join(f"?{v}" for v in names)]
    lines += ["\t".join(_tsv_term(row.get(v)) for v in names) for row in result.bindings]
    return "\n".join(lines) + "\n"


def _run(services: ServicesDep, query: str, accept: str) -> Response:
    try:
        result = services.kb.sparql(
            query,
            time_limit=services.settings.query_time_limit,
            max_rows=services.settings.max_solutions_per_request,
        )
    except ArtprofError:
        raise
    except Exception as exc:  # rdflib's parser raises pyparsing errors
        line = getattr(exc, "lineno", None)
        column = getattr(exc, "col", None)
        if line is not None:
            raise QuerySyntaxError(
                f"SPARQL: {getattr(exc, 'msg', exc)}", line=line, column=column
            ) from None
        raise InvalidInput(f"SPARQL query failed: {exc}") from None
    if result.type in ("CONSTRUCT", "DESCRIBE"):
        media = _negotiate(accept, GRAPH_FORMATS, "text/turtle")
        body = result.graph.serialize(format=GRAPH_FORMATS[media])
        return Response(content=body, media_type=media)
    table = BOOLEAN_FORMATS if result.type == "ASK" else RESULT_FORMATS
    media = _negotiate(accept, table, "application/sparql-results+json")
    if media == "application/json":
        media = "application/sparql-results+json"
    if media == "application/xml":
        media = "application/sparql-results+xml"
    if RESULT_FORMATS[media] == "tsv":
        return Response(content=_tsv(result), media_type=media)
    body = result.serialize(format=RESULT_FORMATS[media])
    return Response(content=body, media_type=media)


@router.get(
    "/sparql",
    operation_id="sparqlQuery",
    responses=_RESPONSES,
    response_class=Response,
    openapi_extra=role(Role.READ),
)
async def sparql_get(
    services: ServicesDep,
    query: Annotated[str, Query(min_length=1, description="A SPARQL 1.1 query.")],
    accept: Annotated[str, Header()] = "application/sparql-results+json",
) -> Response:
    """SPARQL query by GET (``?query=``)."""
    return await run_in_threadpool(_run, services, query, accept)


@router.post(
    "/sparql",
    operation_id="sparqlQueryPost",
    responses=_RESPONSES,
    response_class=Response,
    openapi_extra=role(Role.READ) | {
        "requestBody": {
            "required": True,
            "content": {
                "application/sparql-query": {
                    "schema": {"type": "string"},
                    "example": _EXAMPLE_QUERY,
                },
                "application/x-www-form-urlencoded": {
                    "schema": {
                        "type": "object",
                        "properties": {"query": {"type": "string"}},
                        "required": ["query"],
                    },
                    "example": {"query": _EXAMPLE_QUERY},
                },
            },
        }
    },
)
async def sparql_post(
    request: Request,
    services: ServicesDep,
    accept: Annotated[str, Header()] = "application/sparql-results+json",
) -> Response:
    """SPARQL query by POST: a form (``query=...``) or a raw ``application/sparql-query`` body."""
    media = request.headers.get("content-type", "").split(";")[0].strip().lower()
    raw = (await request.body()).decode("utf-8", errors="replace")
    if media == "application/sparql-query":
        query = raw
    elif media == "application/x-www-form-urlencoded":
        query = (parse_qs(raw).get("query") or [""])[0]
    else:
        raise InvalidInput(
            "POST /sparql takes application/sparql-query or a form with query=...",
            content_type=media,
        )
    if not query.strip():
        raise InvalidInput("empty SPARQL query")
    return await run_in_threadpool(_run, services, query, accept)
