"""The SPARQL core over a knowledge base: the union view, named graphs, the dataset
clauses, limits, RE2 and the prepared-query cache (no HTTP)."""

from __future__ import annotations

import threading
import time

import pytest
from rdflib import RDF, Literal, Namespace, URIRef

from artprof_server.errors import InvalidInput, QueryTimeout, ResourceLimitExceeded
from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF as A
from artprof_server.sparql import SparqlEngine

EX = Namespace("http://ex/")
TBOX = "urn:artprof:graph:tbox"
ABOX = "urn:artprof:graph:abox"


@pytest.fixture
def small() -> KnowledgeBase:
    kb = KnowledgeBase()
    kb.add([(EX.a, EX.p, EX.b), (EX.b, EX.p, EX.c)], graph="abox")
    kb.add([(EX.a, EX.p, EX.b)], graph="tbox")  # the same triple in two graphs
    return kb


def rows(engine: SparqlEngine, text: str, **kw) -> list[dict[str, object]]:
    return [{str(k): v for k, v in row.items()} for row in engine.query(text, **kw).bindings]


def test_property_paths_over_the_union_count_each_path_once(small: KnowledgeBase) -> None:
    """Regression: the ReadOnlyGraphAggregate union evaluated a path once per member
    graph: `?s :p+ ?o` gave 5 rows instead of 3."""
    found = rows(SparqlEngine(small), "SELECT ?s ?o WHERE { ?s <http://ex/p>+ ?o }")
    assert sorted((r["s"], r["o"]) for r in found) == [
        (EX.a, EX.b),
        (EX.a, EX.c),
        (EX.b, EX.c),
    ]


def test_a_triple_in_two_graphs_is_one_triple_of_the_default_graph(small: KnowledgeBase) -> None:
    """Regression: COUNT(*) counted a triple held by two graphs twice."""
    engine = SparqlEngine(small)
    assert rows(engine, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }") == [{"n": Literal(2)}]
    graphs = rows(
        engine, "SELECT ?g (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } } GROUP BY ?g ORDER BY ?g"
    )
    assert graphs == [
        {"g": URIRef(ABOX), "n": Literal(2)},
        {"g": URIRef(TBOX), "n": Literal(1)},
    ]


def test_sparql_sees_every_graph(kb: KnowledgeBase) -> None:
    kb.add([(URIRef("http://x/a1"), RDF.type, A.Apple)])
    found = rows(
        SparqlEngine(kb), "SELECT ?x WHERE { ?x a ?c . ?c rdfs:subClassOf* artprof:Fruit }"
    )
    assert found == [{"x": URIRef("http://x/a1")}]


def test_from_and_from_named_select_among_the_servers_graphs(small: KnowledgeBase) -> None:
    engine = SparqlEngine(small)
    only_tbox = rows(engine, f"SELECT ?s ?o FROM <{TBOX}> WHERE {{ ?s ?p ?o }}")
    assert only_tbox == [{"s": EX.a, "o": EX.b}]
    # FROM NAMED alone: the default graph is empty, GRAPH sees only the named one
    assert rows(engine, f"SELECT * FROM NAMED <{TBOX}> WHERE {{ ?s ?p ?o }}") == []
    named = rows(engine, f"SELECT ?g FROM NAMED <{TBOX}> WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }}")
    assert named == [{"g": URIRef(TBOX)}]
    # the protocol's parameters take precedence over the query's clauses
    protocol = rows(
        engine,
        f"SELECT ?s ?o FROM <{TBOX}> WHERE {{ ?s ?p ?o }} ORDER BY ?o",
        default_graph_uris=[ABOX],
    )
    assert [r["o"] for r in protocol] == [EX.b, EX.c]


@pytest.mark.parametrize(
    "iri", ["file:///etc/passwd", "http://127.0.0.1:9/data.ttl", "http://ex/not-a-graph"]
)
def test_from_never_loads_a_document(small: KnowledgeBase, iri: str) -> None:
    """FROM <iri> names a graph of the server's or an empty one; nothing is fetched or
    read (a loaded /etc/passwd would fail to parse, a fetch would raise)."""
    engine = SparqlEngine(small)
    assert rows(engine, f"SELECT * FROM <{iri}> WHERE {{ ?s ?p ?o }}") == []
    assert rows(engine, f"SELECT * FROM NAMED <{iri}> WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }}") == []


def test_service_is_refused_unless_allow_listed(small: KnowledgeBase) -> None:
    engine = SparqlEngine(small)
    with pytest.raises(InvalidInput, match="not an allowed endpoint"):
        engine.query("SELECT * WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }")
    with pytest.raises(InvalidInput, match="not an allowed endpoint"):
        engine.query("SELECT * WHERE { SERVICE SILENT <http://127.0.0.1:9/x> { ?s ?p ?o } }")


def test_regex_runs_in_linear_time(small: KnowledgeBase) -> None:
    """`(a+)+b` against 40 a's and a c backtracks for hours in Python's re."""
    engine = SparqlEngine(small, time_limit=5.0)
    text = "a" * 40 + "c"
    start = time.monotonic()
    answer = engine.query(f"ASK {{ FILTER(REGEX('{text}', '(a+)+b')) }}").askAnswer
    assert answer is False
    assert time.monotonic() - start < 1.0
    assert engine.query("ASK { FILTER(REGEX('ABC', '^a.c$', 'i')) }").askAnswer is True
    assert engine.query("ASK { FILTER(REGEX('a\\nb', 'a.b', 's')) }").askAnswer is True
    assert engine.query("ASK { FILTER(REGEX('x\\nb', '^b', 'm')) }").askAnswer is True
    assert engine.query("ASK { FILTER(REGEX('a.c', '.', 'q')) }").askAnswer is True
    replaced = rows(engine, "SELECT (REPLACE('abcabc', 'b(c)', 'X$1') AS ?r) {}")
    assert replaced == [{"r": Literal("aXcaXc")}]


def test_regex_with_a_backreference_is_a_clear_error(small: KnowledgeBase) -> None:
    with pytest.raises(InvalidInput, match="linear time") as refused:
        SparqlEngine(small).query("ASK { FILTER(REGEX('aa', '(a)\\\\1')) }")
    # the pattern as written, one backslash (a repr in the message doubled it)
    assert "«(a)\\1»" in refused.value.message
    assert refused.value.details["pattern"] == "(a)\\1"


@pytest.mark.parametrize(
    "text",
    [
        "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }",
        "SELECT (COUNT(*) AS ?n) WHERE { {?a ?b ?c} {?d ?e ?f} {?g ?h ?i} {?j ?k ?l} }",
        "SELECT * WHERE { {?a ?b ?c} {?d ?e ?f} {?g ?h ?i} FILTER(?c = -1) }",
        "ASK { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i FILTER(STR(?c) = 'no') }",
    ],
)
def test_any_plan_stops_within_one_and_a_half_time_limits(text: str) -> None:
    kb = KnowledgeBase()
    kb.add([(EX[f"s{i}"], EX.p, Literal(i)) for i in range(300)])
    engine = SparqlEngine(kb, time_limit=1.0)
    start = time.monotonic()
    with pytest.raises(QueryTimeout):
        engine.query(text)
    assert time.monotonic() - start < 1.5


def test_rows_are_capped(small: KnowledgeBase) -> None:
    engine = SparqlEngine(small, max_rows=2)
    with pytest.raises(ResourceLimitExceeded):
        engine.query("SELECT * WHERE { ?s ?p ?o . ?x ?y ?z }")


def test_a_repeated_query_is_not_parsed_again(small: KnowledgeBase) -> None:
    engine = SparqlEngine(small)
    text = "SELECT ?s WHERE { ?s ?p ?o }"
    engine.query(text)
    parses = engine.cache.parses
    for _ in range(5):
        engine.query(text)
    assert engine.cache.parses == parses


def test_sparql_runs_beside_writers_without_holding_the_lock(kb: KnowledgeBase) -> None:
    """Regression: SPARQL held the lock for its whole evaluation, so a long SPARQL query
    stalled perception and every other query. Now it takes the lock per lookup: a write
    completes while the query is still being evaluated."""
    kb.add([(URIRef(f"http://x/a{i}"), RDF.type, A.Apple) for i in range(8000)])
    evaluating = threading.Event()
    real_triples_in = kb.triples_in

    def triples_in(graphs, s, p, o):  # every lookup rdflib's evaluator makes
        evaluating.set()
        return real_triples_in(graphs, s, p, o)

    kb.triples_in = triples_in  # type: ignore[method-assign]
    found: list[int] = []
    answered = threading.Event()
    engine = SparqlEngine(kb, time_limit=60, max_rows=None)

    def long_query() -> None:
        result = engine.query("SELECT ?x ?p WHERE { ?x a artprof:Apple . ?x ?p ?o }")
        answered.set()
        found.append(len(result.bindings))

    thread = threading.Thread(target=long_query)
    thread.start()
    assert evaluating.wait(timeout=30)
    kb.add([(URIRef("http://x/late"), RDF.type, A.Orange)])
    still_running = not answered.is_set()
    thread.join()
    assert still_running, "the write waited for the SPARQL query to finish"
    assert found and found[0] >= 8000
