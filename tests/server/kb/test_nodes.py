from __future__ import annotations

import pytest
from rdflib import XSD, BNode, Literal, URIRef

from artprof_server.errors import InvalidTerm
from artprof_server.kb.nodes import literal, resource, triple
from artprof_server.namespaces import ARTPROF, PrefixMap


@pytest.fixture
def prefixes() -> PrefixMap:
    return PrefixMap()


def test_prefixed_and_full_iris_name_the_same_node(prefixes: PrefixMap) -> None:
    assert resource("artprof:Apple", prefixes) == resource(str(ARTPROF.Apple), prefixes)
    assert resource("_:b1", prefixes) == BNode("b1")


@pytest.mark.parametrize("bad", ["not an iri", "apple", "http://x/a b", "<http://x>"])
def test_invalid_iri_is_refused(prefixes: PrefixMap, bad: str) -> None:
    with pytest.raises(InvalidTerm):
        resource(bad, prefixes)


def test_json_values_get_xsd_types(prefixes: PrefixMap) -> None:
    assert literal(3, prefixes) == Literal(3)
    assert literal(0.08, prefixes).datatype == XSD.double
    assert literal(True, prefixes).datatype == XSD.boolean
    assert literal("hi", prefixes, lang="en") == Literal("hi", lang="en")
    assert literal("0.5", prefixes, datatype="xsd:double") == Literal("0.5", datatype=XSD.double)


def test_ill_typed_literal_is_refused_with_where(prefixes: PrefixMap) -> None:
    with pytest.raises(InvalidTerm) as info:
        triple(
            "artprof:a",
            "artprof:length",
            {"value": "abc", "datatype": "xsd:integer"},
            prefixes,
            index=3,
        )
    assert "triples[3].object" in info.value.message


def test_bad_language_tag_and_both_lang_and_type(prefixes: PrefixMap) -> None:
    with pytest.raises(InvalidTerm):
        literal("x", prefixes, lang="not a tag")
    with pytest.raises(InvalidTerm):
        literal("x", prefixes, lang="en", datatype="xsd:string")


def test_predicate_must_be_an_iri(prefixes: PrefixMap) -> None:
    with pytest.raises(InvalidTerm):
        triple("artprof:a", "_:p", "artprof:b", prefixes)
    assert triple("artprof:a", "rdf:type", "artprof:Apple", prefixes)[2] == URIRef(ARTPROF.Apple)
