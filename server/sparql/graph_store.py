"""The SPARQL 1.1 Graph Store HTTP Protocol's operations on the knowledge base.

A graph is named by its IRI (``urn:artprof:graph:abox`` ...) or, for the protocol's
``default``, is ``abox``: the graph every write without a graph goes to. Reads
serialise a snapshot taken under the knowledge base's lock; writes are one batch each
(``PUT`` replaces, ``POST`` merges, ``DELETE`` drops a client graph or empties a
built-in one).
"""

from __future__ import annotations

from dataclasses import dataclass

from rdflib import Dataset, Graph

from artprof_server.errors import NotFound
from artprof_server.kb import ChangeSummary, KnowledgeBase
from artprof_server.kb.store import GRAPH_NAMES, GraphName, graph_iri

# What the server reads: media type -> rdflib parser.
READ_FORMATS: dict[str, str] = {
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
# What a graph is written as, and the whole dataset.
GRAPH_FORMATS: dict[str, str] = {
    "text/turtle": "turtle",
    "application/n-triples": "nt",
    "application/rdf+xml": "xml",
    "application/ld+json": "json-ld",
}
DATASET_FORMATS: dict[str, str] = {
    "application/trig": "trig",
    "application/n-quads": "nquads",
    "application/ld+json": "json-ld",
}


@dataclass(frozen=True)
class WriteOutcome:
    created: bool
    summary: ChangeSummary


def _require(kb: KnowledgeBase, graph: GraphName) -> None:
    if not kb.has_graph(graph):
        raise NotFound(f"no graph named <{graph_iri(graph)}>", graph=str(graph_iri(graph)))


def _bound(graph: Graph, kb: KnowledgeBase) -> Graph:
    for prefix, namespace in kb.prefixes.items():
        graph.bind(prefix, namespace)
    return graph


def serialize_graph(kb: KnowledgeBase, graph: GraphName, rdf_format: str) -> bytes:
    """One graph in an rdflib serialisation format; NotFound when there is no graph."""
    _require(kb, graph)
    copy = _bound(Graph(), kb)
    for triple in kb.graph_triples(graph):
        copy.add(triple)
    return copy.serialize(format=rdf_format, encoding="utf-8")


def serialize_dataset(kb: KnowledgeBase, rdf_format: str) -> bytes:
    """Every graph, each under its IRI (TriG, N-Quads or JSON-LD)."""
    dataset = Dataset()
    for prefix, namespace in kb.prefixes.items():
        dataset.bind(prefix, namespace)
    with kb.lock:
        contents = {name: kb.graph_triples(name) for name in kb.graph_names()}
    for name, triples in contents.items():
        target = dataset.graph(graph_iri(name))
        for triple in triples:
            target.add(triple)
    return dataset.serialize(format=rdf_format, encoding="utf-8")


def write_graph(
    kb: KnowledgeBase,
    graph: GraphName,
    data: bytes,
    rdf_format: str,
    *,
    replace: bool,
) -> WriteOutcome:
    """PUT (``replace``) or POST a document into a graph, creating it when new; the
    document's relative IRIs are resolved against the graph's IRI."""
    with kb.lock:
        created = not kb.has_graph(graph)
        summary = kb.load(
            data,
            rdf_format,
            source="<request body>",
            graph=graph,
            replace=replace,
            base=str(graph_iri(graph)),
        )
    return WriteOutcome(created=created, summary=summary)


def delete_graph(kb: KnowledgeBase, graph: GraphName) -> ChangeSummary:
    """DELETE: a client graph goes with its triples; a built-in graph is emptied."""
    _require(kb, graph)
    if graph in GRAPH_NAMES:
        return kb.clear(graph)
    return kb.drop_graph(graph)
