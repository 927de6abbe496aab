"""RDF documents coming into the knowledge base: their formats by file suffix, the
safety check run before rdflib parses one, the parse itself, and the content-derived
labelling of blank nodes that makes loading the same document twice add nothing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rdflib import BNode, Graph
from rdflib.term import Node

from artprof_server.errors import OntologyLoadError
from artprof_server.kb.index import TripleIndex


def _xml_check_handler() -> Any:
    from xml.sax.handler import ContentHandler

    return ContentHandler()


def refuse_unsafe_document(data: str | bytes, rdf_format: str, source: str) -> None:
    """Refuse, before rdflib parses it, a document that would make the parser expand
    entities or fetch something: RDF/XML with entity declarations (a "billion laughs"
    document grows without bound) or external references, JSON-LD with a remote
    ``@context`` (rdflib would download it). Raises OntologyLoadError."""
    if rdf_format == "xml":
        import defusedxml.sax
        from defusedxml import DefusedXmlException

        raw = data.encode("utf-8") if isinstance(data, str) else data
        try:
            defusedxml.sax.parseString(
                raw, _xml_check_handler(), forbid_dtd=False, forbid_entities=True
            )
        except DefusedXmlException as exc:
            raise OntologyLoadError(
                f"cannot load {source}: RDF/XML with entity declarations or external "
                f"references is refused ({type(exc).__name__})",
                source=source,
                format=rdf_format,
            ) from None
        except Exception:  # not well-formed: rdflib's parser says where
            pass
    elif rdf_format == "json-ld":
        import json

        try:
            document = json.loads(data)
        except ValueError:
            return  # rdflib reports the syntax error
        stack = [document]
        while stack:
            node = stack.pop()
            if isinstance(node, dict):
                context = node.get("@context")
                contexts = context if isinstance(context, list) else [context]
                if any(isinstance(c, str) for c in contexts) or "@import" in node:
                    raise OntologyLoadError(
                        f"cannot load {source}: a JSON-LD @context by reference is not "
                        "fetched; put the context inline",
                        source=source,
                        format=rdf_format,
                    )
                stack.extend(node.values())
            elif isinstance(node, list):
                stack.extend(node)


RDF_FORMATS_BY_SUFFIX = {
    ".ttl": "turtle",
    ".owl": "xml",
    ".rdf": "xml",
    ".xml": "xml",
    ".nt": "nt",
    ".n3": "n3",
    ".jsonld": "json-ld",
    ".trig": "trig",
}


# formats whose rdflib parser needs a context-aware store (ConjunctiveGraph)
_QUAD_PARSERS = frozenset({"json-ld", "jsonld", "trig", "nquads", "trix"})


def _canonical(graph: Graph) -> Graph:
    # rdflib's public to_canonical_graph collects into a hash-ordered graph; its
    # canonicaliser relabels the blank nodes of our (ordered) graph triple by triple,
    # in the graph's order, which keeps the document's order
    from rdflib.compare import _TripleCanonicalizer

    canonical = Graph(store=TripleIndex())
    for prefix, namespace in graph.namespaces():
        canonical.bind(prefix, namespace)
    for triple in _TripleCanonicalizer(graph).canonical_triples():
        canonical.add(triple)
    return canonical


def parse_document(
    data: str | bytes, rdf_format: str, source: str = "<data>", base: str | None = None
) -> Graph:
    """Parse RDF text into a fresh graph (relative IRIs resolved against ``base``),
    raising OntologyLoadError with the parser's message."""
    refuse_unsafe_document(data, rdf_format, source)
    # an insertion-ordered store: the document's triples keep the parser's (file)
    # order, so rdf/3 enumerates them as SWI-Prolog's rdf_load does, on every start;
    # the parsers of quad formats need rdflib's context-aware store (see document_triples)
    parsed = Graph() if rdf_format in _QUAD_PARSERS else Graph(store=TripleIndex())
    try:
        parsed.parse(data=data, format=rdf_format, publicID=base)
    except Exception as exc:  # rdflib raises many unrelated types for bad input
        raise OntologyLoadError(
            f"cannot parse {source} as {rdf_format}: {exc}", source=source, format=rdf_format
        ) from exc
    return parsed


def document_triples(parsed: Graph, rdf_format: str) -> list[tuple[Node, Node, Node]]:
    """A parsed document's triples in a fixed order, blank nodes labelled by content."""
    if any(isinstance(term, BNode) for triple in parsed for term in triple):
        parsed = _canonical(parsed)
    additions = list(parsed)
    if rdf_format in _QUAD_PARSERS:
        # a hash-ordered store (quad formats): a fixed order at least, the same on
        # every start
        additions.sort(key=lambda t: (t[0].n3(), t[1].n3(), t[2].n3()))
    return additions


def read_rdf_file(path: Path) -> tuple[bytes, str]:
    """An RDF file's bytes and format, chosen by suffix; a ``.owl`` file may be RDF/XML
    or Turtle (sniffed: XML starts with ``<``)."""
    rdf_format = RDF_FORMATS_BY_SUFFIX.get(path.suffix.lower())
    if rdf_format is None:
        raise OntologyLoadError(
            f"unknown ontology file type {path.suffix!r} for {path}", source=str(path)
        )
    data = path.read_bytes()
    if path.suffix.lower() == ".owl" and not data.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"<"):
        rdf_format = "turtle"
    return data, rdf_format
