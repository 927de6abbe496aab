"""The ontology helpers every package shares (artprof_server.kb.ontology), on the shipped
TBox and on small hand-made hierarchies."""

from __future__ import annotations

from rdflib import OWL, RDF, RDFS, URIRef

from artprof_server.kb import KnowledgeBase
from artprof_server.kb.ontology import (
    is_class_or_has_superclass,
    is_declared_class,
    is_schema_term,
    local_name,
    most_specific_class,
    most_specific_classes,
    named_types,
    split_iri,
)
from artprof_server.namespaces import ARTPROF

EX = "http://example.org/test#"


def test_local_name_is_after_the_last_hash_or_slash() -> None:
    assert local_name(ARTPROF.Apple) == "Apple"
    assert local_name(URIRef("http://artprof.org/kb/object/Apple_1")) == "Apple_1"
    assert local_name("http://a.org/x#y/z") == "z"
    assert local_name("http://a.org/x/y#z") == "z"
    assert local_name("plain") == "plain"
    assert local_name("http://a.org/ends/") == ""


def test_split_iri_gives_the_namespace_and_the_local_name() -> None:
    # the hints' "did you mean" search splits IRIs with the same rule as local_name
    assert split_iri(str(ARTPROF.Apple)) == ("http://artprof.org/ontology#", "Apple")
    assert split_iri("http://a.org/x#y/z") == ("http://a.org/x#y/", "z")
    assert split_iri("plain") == ("", "plain")


def test_most_specific_of_a_class_and_its_superclasses(kb: KnowledgeBase) -> None:
    classes = [ARTPROF.Fruit, ARTPROF.Apple, ARTPROF.Plate]
    assert most_specific_classes(kb, classes) == [ARTPROF.Apple, ARTPROF.Plate]
    assert most_specific_class(kb, classes) == ARTPROF.Apple
    assert most_specific_class(kb, [ARTPROF.Fruit]) == ARTPROF.Fruit
    assert most_specific_class(kb, []) is None


def test_most_specific_of_a_cycle_of_classes_is_none(kb: KnowledgeBase) -> None:
    a, b = URIRef(EX + "A"), URIRef(EX + "B")
    kb.add([(a, RDFS.subClassOf, b), (b, RDFS.subClassOf, a)], graph="tbox")
    assert most_specific_classes(kb, [a, b]) == []
    assert most_specific_class(kb, [a, b]) is None


def test_the_two_class_questions_differ_on_a_class_only_placed_in_the_hierarchy(
    kb: KnowledgeBase,
) -> None:
    declared, placed, individual = URIRef(EX + "Declared"), URIRef(EX + "Placed"), URIRef(EX + "x")
    kb.add(
        [
            (declared, RDF.type, RDFS.Class),
            (placed, RDFS.subClassOf, ARTPROF.Fruit),
            (individual, RDF.type, ARTPROF.Apple),
        ],
        graph="tbox",
    )
    assert is_declared_class(kb, ARTPROF.Apple)  # owl:Class
    assert is_declared_class(kb, declared)  # rdfs:Class
    assert not is_declared_class(kb, placed)
    assert is_class_or_has_superclass(kb, placed)
    assert is_class_or_has_superclass(kb, declared)
    assert not is_declared_class(kb, individual)
    assert not is_class_or_has_superclass(kb, individual)


def test_named_types_leave_the_schema_terms_out(kb: KnowledgeBase) -> None:
    apple = URIRef("http://artprof.org/kb/object/Apple_9")
    kb.add([(apple, RDF.type, ARTPROF.Apple), (apple, RDF.type, OWL.NamedIndividual)])
    assert is_schema_term(OWL.NamedIndividual)
    assert not is_schema_term(ARTPROF.Apple)
    assert named_types(kb, apple) == [ARTPROF.Apple]
