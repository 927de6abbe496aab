"""HashedLiteral: the same literal as rdflib's, its hash computed once."""

from __future__ import annotations

import pickle

import pytest
from rdflib import BNode, Literal, URIRef

from artprof_server.kb import KnowledgeBase
from artprof_server.perception import literals
from artprof_server.perception.literals import HashedLiteral, hashed, hashed_double

XSD_NS = "http://www.w3.org/2001/XMLSchema#"  # (rdflib's XSD at module level makes pytest warn)
DOUBLE, FLOAT = URIRef(XSD_NS + "double"), URIRef(XSD_NS + "float")
VALUES = [0.0, -0.0, 0.5, -2.25, 1e-9, 1.7e9, 123.456789]


def test_the_self_test_passes_with_this_rdflib() -> None:
    # otherwise ingest silently writes plain literals: still correct, but the speed-up
    # this module exists for is gone, and this test says so
    assert literals._self_test()
    assert isinstance(hashed_double(1.5), HashedLiteral)


@pytest.mark.parametrize("value", VALUES)
def test_a_hashed_double_is_the_plain_literal(value: float) -> None:
    made, plain = hashed_double(value), Literal(value, datatype=DOUBLE)
    assert made == plain and plain == made
    assert hash(made) == hash(plain)
    assert {plain: "found"}[made] == "found" and {made: "found"}[plain] == "found"
    assert (str(made), made.datatype, made.value, made.n3()) == (
        str(plain),
        plain.datatype,
        plain.value,
        plain.n3(),
    )
    assert repr(made) == repr(plain)


def test_distinct_values_stay_distinct() -> None:
    assert hashed_double(0.0) != hashed_double(-0.0)  # "0.0" and "-0.0" as rdflib has them
    assert hashed_double(1.0) != Literal(1.0, datatype=FLOAT)
    assert hashed(Literal("map")) != Literal("map", lang="en")


def test_ordering_among_other_nodes_is_a_literals() -> None:
    nodes = [URIRef("urn:x"), BNode("b"), Literal(2.0, datatype=DOUBLE), Literal(1.0)]
    made = [URIRef("urn:x"), BNode("b"), hashed_double(2.0), hashed(Literal(1.0))]
    assert [str(n) for n in sorted(made)] == [str(n) for n in sorted(nodes)]
    assert hashed_double(1.0) < hashed_double(2.0)


def test_pickling_gives_a_plain_literal_back() -> None:
    back = pickle.loads(pickle.dumps(hashed_double(0.25)))
    assert back == Literal(0.25, datatype=DOUBLE) and hash(back) == hash(hashed_double(0.25))


def test_the_knowledge_base_finds_one_by_the_other() -> None:
    kb = KnowledgeBase()
    s, p = URIRef("urn:s"), URIRef("urn:p")
    kb.add([(s, p, hashed_double(0.75)), (s, p, Literal("cup"))])
    assert kb.contains(s, p, Literal(0.75, datatype=DOUBLE))
    assert kb.contains(s, p, hashed(Literal("cup")))
    kb.remove([(s, p, Literal(0.75, datatype=DOUBLE)), (s, p, hashed(Literal("cup")))])
    assert kb.triples(s, None, None) == []
