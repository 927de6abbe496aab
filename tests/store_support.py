"""Knowledge shared by the store tests: awkward terms, a filled knowledge base, and
the SQLite integrity check every test on an SQLite file ends with."""

from __future__ import annotations

import sqlite3
from pathlib import Path

from rdflib import RDF, RDFS, BNode, Literal, URIRef
from rdflib import namespace as rdfns

from artprof_server.kb import GRAPH_NAMES, KnowledgeBase

X = "http://example.org/x#"
P = URIRef(X + "p")
NASTY = [
    Literal("plain"),
    Literal(""),
    Literal("two\nlines\r\nand a tab\t"),
    Literal('quotes " and """ and \\ backslash \\n'),
    Literal('a\n"""b'),
    Literal("héllo ☃ \u2028 sep", lang="de-AT"),
    Literal("5", datatype=rdfns.XSD.integer),
    Literal(2.5),
    Literal(True),
    Literal("2020-01-01T10:00:00+00:00", datatype=rdfns.XSD.dateTime),
    Literal("odd", datatype=URIRef(X + "myType")),
    Literal("not a number", datatype=rdfns.XSD.integer),
]


def u(local: str) -> URIRef:
    return URIRef(X + local)


def state(kb: KnowledgeBase) -> dict[str, set]:
    return {g: set(kb.graph_triples(g)) for g in GRAPH_NAMES}


def fill(kb: KnowledgeBase) -> BNode:
    shared = BNode()
    kb.add([(u("Apple"), RDFS.subClassOf, u("Fruit")), (u("Apple"), RDFS.label, NASTY[5])], "tbox")
    kb.add([(u("a1"), RDF.type, u("Apple"))] + [(u("a1"), P, lit) for lit in NASTY])
    kb.add([(shared, P, u("a1")), (u("a1"), u("q"), shared)])
    kb.add([(u("plan1"), u("step"), shared)], "plans")
    kb.remove([(u("a1"), P, Literal("plain"))])
    with kb.transaction() as batch:  # removal and re-addition in one batch
        batch.remove(u("a1"), P, Literal(""))
        batch.add(u("a1"), P, Literal(""))
        batch.add(u("a2"), RDF.type, u("Apple"))
    return shared


def assert_sqlite_sound(path: Path) -> None:
    """``PRAGMA integrity_check`` finds nothing wrong in the SQLite file ``path``."""
    connection = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        assert connection.execute("PRAGMA integrity_check").fetchall() == [("ok",)], path
    finally:
        connection.close()
