"""SPARQL 1.1 result formats, written here for every term.

rdflib's XML results writer drops literals whose Python value is false (``false``,
``0``, ``P0D``) and fails on an unbound ``GROUP BY`` key, and it has no TSV writer;
so all four formats (JSON, XML, CSV, TSV) are written by this module, straight from
the spec, and graphs (CONSTRUCT / DESCRIBE, the Graph Store) by rdflib's serialisers.

:func:`negotiate` picks a media type from an ``Accept`` header (q-values honoured,
wildcards mapped to the default) and raises :class:`NotAcceptable` listing what can
be produced when nothing fits.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Mapping, Sequence
from typing import Any
from xml.sax.saxutils import escape, quoteattr

from rdflib import BNode, Literal, URIRef
from rdflib.query import Result

from artprof_server.errors import NotAcceptable

RESULTS_JSON = "application/sparql-results+json"
RESULTS_XML = "application/sparql-results+xml"

# media type -> (writer name, the media type answered with)
RESULT_MEDIA: dict[str, str] = {
    RESULTS_JSON: "json",
    "application/json": "json",
    RESULTS_XML: "xml",
    "application/xml": "xml",
    "text/xml": "xml",
    "text/csv": "csv",
    "text/tab-separated-values": "tsv",
}
CANONICAL_MEDIA = {"json": RESULTS_JSON, "xml": RESULTS_XML}
# ASK has a boolean, which only the JSON and XML formats can carry (SPARQL 1.1 CSV/TSV
# define rows only).
BOOLEAN_MEDIA = {media: name for media, name in RESULT_MEDIA.items() if name in ("json", "xml")}
GRAPH_MEDIA: dict[str, str] = {  # media type -> rdflib serializer
    "text/turtle": "turtle",
    "application/n-triples": "nt",
    "text/plain": "nt",
    "application/rdf+xml": "xml",
    "application/ld+json": "json-ld",
    "application/trig": "trig",
    "application/n-quads": "nquads",
}


def negotiate(accept: str | None, table: Mapping[str, str], default: str) -> str:
    """The media type of ``table`` that ``accept`` prefers (``default`` for a missing
    header or a wildcard); :class:`NotAcceptable` when none fits."""
    if accept is None or not accept.strip():
        return default
    ranked: list[tuple[float, int, str]] = []
    for position, part in enumerate(accept.split(",")):
        fields = [f.strip() for f in part.split(";")]
        quality = 1.0
        for f in fields[1:]:
            if f.startswith("q="):
                try:
                    quality = float(f[2:])
                except ValueError:
                    quality = 0.0
        if fields[0] and quality > 0:
            ranked.append((-quality, position, fields[0].lower()))
    for _, _, media in sorted(ranked):
        if media in table:
            return media
        if media == "*/*" or (media.endswith("/*") and default.startswith(media[:-1])):
            return default
        if media.endswith("/*"):
            for known in table:
                if known.startswith(media[:-1]):
                    return known
    raise NotAcceptable(
        f"cannot answer in any of the accepted media types ({accept}); available: "
        + ", ".join(table),
        accept=accept,
        available=list(table),
    )


# ------------------------------------------------------------------- terms


def _json_term(term: Any) -> dict[str, str]:
    if isinstance(term, URIRef):
        return {"type": "uri", "value": str(term)}
    if isinstance(term, BNode):
        return {"type": "bnode", "value": str(term)}
    if isinstance(term, Literal):
        out = {"type": "literal", "value": str(term)}
        if term.language:
            out["xml:lang"] = term.language
        elif term.datatype is not None:
            out["datatype"] = str(term.datatype)
        return out
    raise TypeError(f"not an RDF term: {term!r}")


def _xml_term(term: Any) -> str:
    if isinstance(term, URIRef):
        return f"<uri>{escape(str(term))}</uri>"
    if isinstance(term, BNode):
        return f"<bnode>{escape(str(term))}</bnode>"
    if isinstance(term, Literal):
        if term.language:
            return f"<literal xml:lang={quoteattr(term.language)}>{escape(str(term))}</literal>"
        if term.datatype is not None:
            return (
                f"<literal datatype={quoteattr(str(term.datatype))}>{escape(str(term))}</literal>"
            )
        return f"<literal>{escape(str(term))}</literal>"
    raise TypeError(f"not an RDF term: {term!r}")


def _tsv_term(term: Any) -> str:
    """A term in SPARQL 1.1 TSV: Turtle syntax on one line, tabs and newlines escaped."""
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
        if term.datatype is not None:
            return f'"{text}"^^<{term.datatype}>'
        return f'"{text}"'
    return f"<{term}>"


def _csv_term(term: Any) -> str:
    """A term in SPARQL 1.1 CSV: IRIs and literals by their text, blank nodes as _:x."""
    if term is None:
        return ""
    if isinstance(term, BNode):
        return f"_:{term}"
    return str(term)


# ----------------------------------------------------------------- writers


def _names(result: Result) -> list[str]:
    return [str(v) for v in (result.vars or [])]


def _rows(result: Result) -> Sequence[Mapping[Any, Any]]:
    return result.bindings or []


def write_json(result: Result) -> str:
    if result.type == "ASK":
        return json.dumps({"head": {}, "boolean": bool(result.askAnswer)})
    names = _names(result)
    bindings = [
        {
            name: _json_term(row[var])
            for name, var in zip(names, result.vars or [], strict=True)
            if row.get(var) is not None
        }
        for row in _rows(result)
    ]
    return json.dumps(
        {"head": {"vars": names}, "results": {"bindings": bindings}}, ensure_ascii=False
    )


def write_xml(result: Result) -> str:
    out = [
        '<?xml version="1.0" encoding="utf-8"?>',
        '<sparql xmlns="http://www.w3.org/2005/sparql-results#">',
    ]
    if result.type == "ASK":
        out += [
            "<head/>",
            f"<boolean>{'true' if result.askAnswer else 'false'}</boolean>",
            "</sparql>",
        ]
        return "\n".join(out) + "\n"
    names = _names(result)
    out.append("<head>" + "".join(f"<variable name={quoteattr(n)}/>" for n in names) + "</head>")
    out.append("<results>")
    for row in _rows(result):
        cells = [
            f"<binding name={quoteattr(name)}>{_xml_term(row[var])}</binding>"
            for name, var in zip(names, result.vars or [], strict=True)
            if row.get(var) is not None
        ]
        out.append("<result>" + "".join(cells) + "</result>")
    out += ["</results>", "</sparql>"]
    return "\n".join(out) + "\n"


def write_tsv(result: Result) -> str:
    variables = result.vars or []
    lines = ["\t".join(f"?{v}" for v in variables)]
    lines += ["\t".join(_tsv_term(row.get(v)) for v in variables) for row in _rows(result)]
    return "\n".join(lines) + "\n"


def write_csv(result: Result) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\r\n")
    variables = result.vars or []
    writer.writerow([str(v) for v in variables])
    for row in _rows(result):
        writer.writerow([_csv_term(row.get(v)) for v in variables])
    return buffer.getvalue()


WRITERS: dict[str, Callable[[Result], str]] = {
    "json": write_json,
    "xml": write_xml,
    "tsv": write_tsv,
    "csv": write_csv,
}


# A client that names a SPARQL format of the wrong kind for the query form (rdflib's
# SPARQLStore asks results+json for CONSTRUCT too; CSV cannot carry ASK's boolean) gets
# the form's nearest format instead of a 406: XML-ish asks get RDF/XML or XML results.
_GRAPH_FALLBACK = {"xml": "application/rdf+xml"}
_BOOLEAN_FALLBACK = {"xml": RESULTS_XML}


def _fallback(
    accept: str | None, table: Mapping[str, str], nearest: Mapping[str, str], default: str
) -> str:
    everything = {**RESULT_MEDIA, **GRAPH_MEDIA}
    try:
        media = negotiate(accept, everything, default)
    except NotAcceptable:
        raise NotAcceptable(
            f"cannot answer in any of the accepted media types ({accept}); available: "
            + ", ".join(table),
            accept=accept,
            available=list(table),
        ) from None
    if media in table:
        return media
    return nearest.get("xml", default) if "xml" in media else default


def render(result: Result, accept: str | None) -> tuple[str | bytes, str]:
    """A query result as (body, media type) for an ``Accept`` header (406 when the
    header names nothing SPARQL can answer in; see ``_fallback``)."""
    if result.type in ("CONSTRUCT", "DESCRIBE"):
        try:
            media = negotiate(accept, GRAPH_MEDIA, "text/turtle")
        except NotAcceptable:
            media = _fallback(accept, GRAPH_MEDIA, _GRAPH_FALLBACK, "text/turtle")
        assert result.graph is not None  # a CONSTRUCT or DESCRIBE result holds its graph
        return result.graph.serialize(format=GRAPH_MEDIA[media]), media
    table = BOOLEAN_MEDIA if result.type == "ASK" else RESULT_MEDIA
    try:
        media = negotiate(accept, table, RESULTS_JSON)
    except NotAcceptable:
        media = _fallback(accept, table, _BOOLEAN_FALLBACK, RESULTS_JSON)
    name = table[media]
    return WRITERS[name](result), CANONICAL_MEDIA.get(name, media)
