"""Helpers for the query-engine tests (a uniquely named module: every test folder has a
conftest, so tests import helpers from here, not from ``conftest``)."""

from __future__ import annotations

from typing import Any

from rdflib import RDF, RDFS, XSD, Literal, URIRef

from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.namespaces import ARTPROF
from artprof_server.query import Engine

EX = "http://example.org/"


def fruit_kb() -> KnowledgeBase:
    kb = KnowledgeBase()
    triples = [
        (ARTPROF.Apple, RDFS.subClassOf, ARTPROF.Fruit),
        (ARTPROF.Banana, RDFS.subClassOf, ARTPROF.Fruit),
        (ARTPROF.GreenApple, RDFS.subClassOf, ARTPROF.Apple),
        (ARTPROF.Fruit, RDFS.subClassOf, ARTPROF.Food),
        (ARTPROF.apple1, RDF.type, ARTPROF.Apple),
        (ARTPROF.apple2, RDF.type, ARTPROF.GreenApple),
        (ARTPROF.banana1, RDF.type, ARTPROF.Banana),
        (ARTPROF.apple1, ARTPROF.length, Literal("0.08", datatype=XSD.double)),
        (ARTPROF.apple1, ARTPROF.trackingId, Literal("apple")),
        (ARTPROF.apple2, ARTPROF.trackingId, Literal("apple-2", datatype=XSD.string)),
        (ARTPROF.apple1, RDFS.label, Literal("Apfel", lang="de")),
        (ARTPROF.apple1, ARTPROF["count"], Literal(3)),
        (ARTPROF.apple1, ARTPROF.isRipe, Literal(True)),
        (ARTPROF.apple1, ARTPROF.seenAt, Literal("2024-01-01", datatype=XSD.date)),
        (ARTPROF.inside, RDFS.subPropertyOf, ARTPROF.locatedAt),
        (ARTPROF.apple1, ARTPROF.inside, ARTPROF.bowl1),
        (ARTPROF.banana1, ARTPROF.locatedAt, ARTPROF.table1),
    ]
    kb.add(triples)
    return kb


def ask(engine: Engine, text: str, limit: int | None = None) -> list[dict[str, Any]]:
    """Solutions in json_prolog encoding (plain Python values, easy to compare)."""
    return engine.solutions(text, limit=limit)


def one(engine: Engine, text: str) -> dict[str, Any]:
    found = engine.solutions(text, limit=1)
    assert found, f"no solution for {text}"
    return found[0]


def col(engine: Engine, text: str, var: str = "X") -> list[Any]:
    return [s[var] for s in engine.solutions(text)]


def iri(local: str) -> str:
    return str(ARTPROF[local])


__all__ = ["EX", "URIRef", "ask", "col", "fruit_kb", "iri", "one"]
