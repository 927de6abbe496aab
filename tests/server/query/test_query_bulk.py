"""All solutions at once (json_prolog's all-solutions mode) through a built-in's bulk
enumerator: the same solutions, in the same order, as stepping the query."""

from __future__ import annotations

import pytest
from rdflib import RDF, Literal, URIRef

from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.query import Engine, encode_solution

EX = "http://example.org/kb#"
FRUIT = "http://artprof.org/ontology#Fruit"

BULK_GOALS = [
    f"rdfs_individual_of(X, '{FRUIT}')",
    f"rdf(X, rdf:type, '{EX}Thing')",
    f"rdf('{EX}a', '{EX}size', V)",  # literals as values
    f"rdfs_individual_of(_, '{FRUIT}')",  # no named variable: one empty solution each
]
STEPPED_GOALS = [
    "rdfs_individual_of(X, C)",  # the class open too: no enumerator
    f"rdfs_individual_of(X, '{FRUIT}'), X \\== foo",  # a conjunction
    "rdf(X, rdf:type, T)",  # two open arguments
    "member(X, [a, b])",  # no enumerator at all
]


def stepped(engine: Engine, text: str) -> list[dict]:
    query = engine.query(text)
    found = []
    while (solution := query.next_solution()) is not None:
        found.append(encode_solution(solution))
    return found


@pytest.fixture
def populated(kb: KnowledgeBase) -> KnowledgeBase:
    kb.add([(URIRef(f"{EX}thing{i}"), RDF.type, URIRef(f"{EX}Thing")) for i in range(50)])
    kb.add(
        [
            (URIRef(f"{EX}a"), URIRef(f"{EX}size"), Literal(0.25)),
            (URIRef(f"{EX}a"), URIRef(f"{EX}size"), Literal("big")),
            (URIRef(f"{EX}a"), URIRef(f"{EX}size"), URIRef(f"{EX}large")),
        ]
    )
    return kb


@pytest.mark.parametrize("text", BULK_GOALS)
def test_bulk_solutions_equal_the_stepped_ones(
    populated: KnowledgeBase, engine: Engine, text: str
) -> None:
    expected = stepped(engine, text)
    assert expected, "the goal must have solutions for the comparison to mean anything"
    bulk = engine.query(text).bulk_solutions(len(expected) + 10)
    assert bulk == (expected, False)


@pytest.mark.parametrize("text", BULK_GOALS[:2])
def test_bulk_solutions_stop_at_the_cap_and_say_there_are_more(populated, engine, text) -> None:
    expected = stepped(engine, text)
    assert engine.query(text).bulk_solutions(2) == (expected[:2], True)
    assert engine.query(text).bulk_solutions(len(expected)) == (expected, False)


@pytest.mark.parametrize("text", STEPPED_GOALS)
def test_other_goals_are_stepped(populated, engine, text) -> None:
    assert engine.query(text).bulk_solutions(100) is None


def test_not_after_the_first_solution(populated, engine) -> None:
    query = engine.query(f"rdfs_individual_of(X, '{FRUIT}')")
    assert query.next_solution() is not None
    assert query.bulk_solutions(100) is None
