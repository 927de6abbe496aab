"""Semweb built-ins over a real KnowledgeBase."""

from __future__ import annotations

import threading

import pytest
from query_support import ask, col, iri, one
from rdflib import RDF, RDFS, XSD, BNode, Literal, URIRef

from artprof_server.errors import InstantiationError, InvalidTerm, QueryError
from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.kb.lifespans import Lifespans
from artprof_server.namespaces import ARTPROF
from artprof_server.query import Atom, Engine, Struct, Var
from artprof_server.query.rdf_terms import from_node, to_node

XSD_DOUBLE = str(XSD.double)


def test_rdf_all_modes(engine: Engine) -> None:
    assert col(engine, "rdf(X, rdf:type, artprof:'Apple')") == [iri("apple1")]
    assert col(engine, "rdf(artprof:apple1, rdf:type, X)") == [iri("Apple")]
    assert set(col(engine, "rdf(artprof:apple1, X, artprof:bowl1)")) == {iri("inside")}
    assert ask(engine, "rdf(artprof:apple1, rdf:type, artprof:'Apple')") == [{}]
    assert ask(engine, "rdf(artprof:apple1, rdf:type, artprof:'Banana')") == []
    everything = ask(engine, "rdf(S, P, O)")
    assert len(everything) == 17
    assert len(ask(engine, "rdf(S, rdf:type, O)")) == 3
    assert ask(engine, "rdf(not_an_iri, P, O)") == []
    assert ask(engine, "rdf(S, P, f(x))") == []


def test_prefixed_and_full_iris_name_the_same_node(engine: Engine) -> None:
    full = "rdf('http://artprof.org/ontology#apple1', rdf:type, X)"
    assert ask(engine, full) == ask(engine, "rdf(artprof:apple1, rdf:type, X)")


def test_literals_from_the_store(engine: Engine) -> None:
    assert one(engine, "rdf(artprof:apple1, artprof:length, X)")["X"] == {
        "term": ["literal", {"term": ["type", XSD_DOUBLE, 0.08]}]
    }
    assert one(engine, "rdf(artprof:apple1, artprof:trackingId, X)")["X"] == {
        "term": ["literal", "apple"]
    }
    # xsd:string reads as a plain literal
    assert one(engine, "rdf(artprof:apple2, artprof:trackingId, X)")["X"] == {
        "term": ["literal", "apple-2"]
    }
    assert one(engine, "rdf(artprof:apple1, rdfs:label, X)")["X"] == {
        "term": ["literal", {"term": ["lang", "de", "Apfel"]}]
    }
    assert one(engine, "rdf(artprof:apple1, artprof:count, literal(type(_, V)))")["V"] == 3
    assert one(engine, "rdf(artprof:apple1, artprof:isRipe, literal(type(_, V)))")["V"] == "true"
    assert one(engine, "rdf(artprof:apple1, artprof:seenAt, literal(type(T, V)))") == {
        "T": str(XSD.date),
        "V": "2024-01-01",
    }


def test_literal_patterns_match_by_value(engine: Engine) -> None:
    assert ask(engine, "rdf(X, artprof:length, literal(type(xsd:double, 0.08)))") == [
        {"X": iri("apple1")}
    ]
    assert ask(engine, "rdf(X, artprof:length, literal(type(xsd:double, 0.080)))") != []
    assert ask(engine, "rdf(X, artprof:length, literal(type(xsd:double, 0.09)))") == []
    assert col(engine, "rdf(X, artprof:trackingId, literal(apple))") == [iri("apple1")]
    assert col(engine, 'rdf(X, artprof:trackingId, literal("apple"))') == [iri("apple1")]
    assert col(engine, "rdf(X, artprof:trackingId, literal('apple-2'))") == [iri("apple2")]
    assert col(engine, "rdf(X, _, literal('apple-2'))") == [iri("apple2")]
    assert col(engine, "rdf(X, artprof:trackingId, literal(V))", "V") == ["apple", "apple-2"]
    assert col(engine, "rdf(artprof:apple1, rdfs:label, literal(lang(de, X)))") == ["Apfel"]
    assert ask(engine, "rdf(artprof:apple1, rdfs:label, literal(lang(en, X)))") == []


def test_node_term_conversion_round_trips() -> None:
    nodes = [
        URIRef("http://a.org/x"),
        BNode("b1"),
        Literal("plain"),
        Literal("hallo", lang="de"),
        Literal("0.5", datatype=XSD.double),
        Literal(7),
        Literal(True),
        Literal("2024-01-01", datatype=XSD.date),
    ]
    for node in nodes:
        term = from_node(node)
        back = to_node(term)
        assert from_node(back) == term if isinstance(term, Struct) else from_node(back) is term
    assert from_node(BNode("b1")) is Atom("_:b1")
    assert to_node(Struct("literal", ("text",))) == Literal("text")
    with pytest.raises(InvalidTerm):
        to_node(Atom("not an iri"))
    with pytest.raises(InstantiationError):
        to_node(Var())
    with pytest.raises(InstantiationError):
        to_node(Struct("literal", (Var(),)))


def test_rdf_has_follows_subproperties(engine: Engine) -> None:
    assert set(col(engine, "rdf_has(X, artprof:locatedAt, Y)", "Y")) == {
        iri("bowl1"),
        iri("table1"),
    }
    assert col(engine, "rdf_has(artprof:apple1, artprof:locatedAt, Y)", "Y") == [iri("bowl1")]
    assert ask(engine, "rdf(artprof:apple1, artprof:locatedAt, _)") == []
    assert one(engine, "rdf_has(artprof:apple1, artprof:locatedAt, _, P)")["P"] == iri("inside")


def test_subclass_and_individuals(engine: Engine) -> None:
    assert ask(engine, "rdfs_subclass_of(artprof:'GreenApple', artprof:'Food')") == [{}]
    assert ask(engine, "rdfs_subclass_of(artprof:'Food', artprof:'Apple')") == []
    assert col(engine, "rdfs_subclass_of(X, artprof:'Apple')") == [
        iri("Apple"),
        iri("GreenApple"),
    ]
    # breadth-first up the hierarchy, as semweb walks it
    assert col(engine, "rdfs_subclass_of(artprof:'Apple', X)") == [
        iri("Apple"),
        iri("Fruit"),
        iri("Food"),
    ]
    with pytest.raises(QueryError, match="not sufficiently instantiated"):
        ask(engine, "rdfs_subclass_of(X, Y)")  # SWI raises an instantiation error too
    assert set(col(engine, "rdfs_individual_of(X, artprof:'Fruit')")) == {
        iri("apple1"),
        iri("apple2"),
        iri("banana1"),
    }
    assert ask(engine, "rdfs_individual_of(artprof:apple2, artprof:'Apple')") == [{}]
    assert ask(engine, "rdfs_individual_of(artprof:banana1, artprof:'Apple')") == []
    assert set(col(engine, "rdfs_individual_of(artprof:apple2, X)")) == {
        iri("GreenApple"),
        iri("Apple"),
        iri("Fruit"),
        iri("Food"),
    }
    with pytest.raises(QueryError, match="not sufficiently instantiated"):
        ask(engine, "rdfs_individual_of(X, C)")  # as SWI: one of the two must be bound
    assert ask(engine, "rdfs_subproperty_of(artprof:inside, artprof:locatedAt)") == [{}]
    assert col(engine, "rdfs_subproperty_of(X, artprof:locatedAt)") == [
        iri("locatedAt"),
        iri("inside"),
    ]


def test_bulk_enumeration_matches_the_general_path(engine: Engine) -> None:
    fast = one(engine, "findall(X, rdfs_individual_of(X, artprof:'Fruit'), L)")["L"]
    slow = one(engine, "findall(X, (rdfs_individual_of(X, artprof:'Fruit'), true), L)")["L"]
    assert fast == slow and len(fast) == 3
    assert one(engine, "aggregate_all(count, rdfs_individual_of(_, artprof:'Fruit'), N)")["N"] == 3
    assert one(engine, "aggregate_all(count, rdf(_, rdf:type, _), N)")["N"] == 3
    assert one(engine, "findall(X, rdf(X, rdf:type, artprof:'Apple'), L)")["L"] == [iri("apple1")]
    assert one(engine, "aggregate_all(set(C), rdf(artprof:apple1, rdf:type, C), L)")["L"] == [
        iri("Apple")
    ]


def test_rdf_assert_and_retract_visible_to_next_goal(engine: Engine, kb: KnowledgeBase) -> None:
    assert ask(
        engine,
        "rdf_assert(artprof:pear1, rdf:type, artprof:'Fruit'),"
        " rdfs_individual_of(artprof:pear1, artprof:'Food')",
    ) == [{}]
    assert (ARTPROF.pear1, RDF.type, ARTPROF.Fruit) in kb.graph_triples("abox")
    assert ask(
        engine,
        "rdf_assert(artprof:pear1, artprof:weight, literal(type(xsd:double, 1)))"
        ", rdf(artprof:pear1, artprof:weight, literal(type(_, W)))",
    ) == [{"W": 1.0}]
    assert ask(
        engine,
        'rdf_assert(artprof:pear1, artprof:tag, "green"), rdf(artprof:pear1, artprof:tag, L)',
    ) == [{"L": {"term": ["literal", "green"]}}]
    assert ask(engine, "rdf_assert(artprof:pear1, rdfs:label, literal(lang(en, pear)), tbox)") == [
        {}
    ]
    assert (ARTPROF.pear1, RDFS.label, Literal("pear", lang="en")) in kb.graph_triples("tbox")
    assert ask(engine, "rdf_retract(artprof:pear1, _, _), rdf(artprof:pear1, _, _)") == []
    assert kb.triples(ARTPROF.pear1, None, None) == []
    assert ask(engine, "rdf_retract(X, artprof:length, literal(type(xsd:double, 0.08)))") != []
    assert kb.triples(ARTPROF.apple1, ARTPROF.length, None) == []


@pytest.mark.parametrize(
    "goal",
    [
        "rdf_assert('not an iri', rdf:type, artprof:'Fruit')",
        "rdf_assert(artprof:x, 'bad iri', artprof:'Fruit')",
        "rdf_assert(artprof:x, artprof:p, literal(type('no datatype', 1)))",
        "rdf_assert(artprof:x, artprof:p, literal(type(xsd:integer, abc)))",
        "rdf_assert(artprof:x, artprof:p, literal(lang('not a tag!', x)))",
        "rdf_assert(artprof:x, artprof:p, f(x))",
        "rdf_assert(artprof:x, artprof:p, artprof:y, nograph)",
    ],
)
def test_invalid_asserts(engine: Engine, kb: KnowledgeBase, goal: str) -> None:
    before = len(kb)
    with pytest.raises(InvalidTerm):
        engine.solutions(goal)
    assert len(kb) == before


def test_assert_needs_bound_arguments(engine: Engine) -> None:
    with pytest.raises(InstantiationError):
        engine.solutions("rdf_assert(X, rdf:type, artprof:'Fruit')")


def test_prefix_builtins(engine: Engine) -> None:
    assert ask(engine, "rdf_register_prefix(ex, 'http://example.org/')") == [{}]
    assert one(engine, "X = ex:thing")["X"] == "http://example.org/thing"
    assert one(engine, "rdf_global_id(ex:thing, X)")["X"] == "http://example.org/thing"
    assert one(engine, "rdf_global_id(X, 'http://example.org/thing')")["X"] == {
        "term": [":", "ex", "thing"]
    }
    assert one(engine, "rdf_global_id(P:L, 'http://artprof.org/ontology#Apple')") == {
        "P": "artprof",
        "L": "Apple",
    }
    assert ask(engine, "rdf_equal(artprof:'Apple', 'http://artprof.org/ontology#Apple')") == [{}]
    assert ask(engine, "rdf_is_resource(artprof:x), \\+ rdf_is_resource(literal(a))") == [{}]
    assert ask(engine, "rdf_is_literal(literal(a)), \\+ rdf_is_literal(artprof:x)") == [{}]
    assert one(engine, "rdf_literal_value(literal(type(xsd:double, 0.5)), V)")["V"] == 0.5
    assert one(engine, "rdf_literal_value(literal(lang(en, hi)), V)")["V"] == "hi"
    assert one(engine, "rdf_literal_value(literal(hi), V)")["V"] == "hi"
    with pytest.raises(InvalidTerm):
        engine.solutions("rdf_register_prefix(bad, 'not an iri')")


def test_query_survives_graph_changes_while_open(engine: Engine, kb: KnowledgeBase) -> None:
    kb.add([(ARTPROF[f"thing{i}"], RDF.type, ARTPROF.Thing) for i in range(200)])
    q = engine.query("rdf(X, rdf:type, artprof:'Thing')")
    seen = [q.next_solution()["X"].name]  # the call has taken its snapshot
    stop = threading.Event()

    def writer() -> None:
        i = 0
        while not stop.is_set():
            kb.add([(ARTPROF[f"late{i}"], RDF.type, ARTPROF.Thing)])
            if i % 3 == 0:
                kb.remove([(ARTPROF[f"thing{i % 200}"], RDF.type, ARTPROF.Thing)])
            i += 1

    thread = threading.Thread(target=writer)
    thread.start()
    try:
        while True:
            solution = q.next_solution()
            if solution is None:
                break
            seen.append(solution["X"].name)
    finally:
        stop.set()
        thread.join()
    assert len(seen) == len(set(seen)) == 200
    assert all("thing" in s for s in seen)


def test_rdf_and_individual_queries_in_threads(engine: Engine) -> None:
    errors: list[BaseException] = []

    def work() -> None:
        try:
            for _ in range(30):
                found = engine.solutions("rdfs_individual_of(X, artprof:'Fruit')")
                assert len(found) == 3
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors


def test_rdf4_names_the_graph_as_semweb_does(engine: Engine) -> None:
    graph = "http://example.org/robot-map"
    one(engine, f"rdf_assert(artprof:mug1, rdf:type, artprof:'Cup', '{graph}')")
    assert engine.kb.has_graph(graph)  # created by the write, as semweb's rdf_assert/4
    found = ask(engine, "rdf(artprof:mug1, rdf:type, C, G)")
    assert [(s["C"], s["G"]) for s in found] == [(str(ARTPROF.Cup), graph)]
    # a built-in graph answers to its IRI and to its word
    engine.kb.add([(ARTPROF.Mug, RDFS.subClassOf, ARTPROF.Cup)], graph="tbox")
    assert ask(engine, "rdf(artprof:'Mug', rdfs:subClassOf, artprof:'Cup', tbox)") == [{}]
    tbox = "urn:artprof:graph:tbox"
    assert ask(engine, f"rdf(artprof:'Mug', rdfs:subClassOf, X, '{tbox}')") == [
        {"X": str(ARTPROF.Cup)}
    ]
    assert ask(engine, "rdf(artprof:'Mug', rdfs:subClassOf, _, abox)") == []
    assert ask(engine, f"rdf(artprof:mug1, P, O, '{tbox}')") == []
    assert ask(engine, "rdf(artprof:mug1, P, O, 'http://example.org/no-such-graph')") == []
    one(engine, f"rdf_retract(artprof:mug1, rdf:type, _, '{graph}')")
    assert ask(engine, "rdf(artprof:mug1, _, _)") == []


def test_rdf_assert_with_a_lifespan_option(engine: Engine, kb: KnowledgeBase) -> None:
    now = [100.0]
    spans = Lifespans(kb, clock=lambda: now[0], start=False)
    ask(engine, "rdf_assert(artprof:door1, artprof:isOpen, literal(true), lifespan(2))")
    ask(
        engine,
        "rdf_assert(artprof:door2, artprof:isOpen, literal(true), [graph(abox), lifespan(5)])",
    )
    ask(engine, "rdf_assert(artprof:door3, artprof:isOpen, literal(true), [graph(user)])")
    now[0] += 3
    assert spans.expire_due() == 1
    doors = ask(engine, "rdf(D, artprof:isOpen, _)")
    assert sorted(s["D"] for s in doors) == [str(ARTPROF.door2), str(ARTPROF.door3)]
    for bad, error in [
        ("lifespan(0)", InvalidTerm),
        ("lifespan(soon)", InvalidTerm),
        ("[colour(red)]", InvalidTerm),
        ("lifespan(_)", InstantiationError),
        # regression: accepted and ignored (the TBox never expires); POST /triples refuses it
        ("[graph(tbox), lifespan(1)]", InvalidTerm),
        ("[lifespan(1), graph(tbox)]", InvalidTerm),
    ]:
        with pytest.raises(error):
            ask(engine, f"rdf_assert(artprof:d, artprof:isOpen, literal(true), {bad})")
