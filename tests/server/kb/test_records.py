"""The text form of stored terms: read back exactly as they were in memory."""

from __future__ import annotations

import pytest
from rdflib import XSD, BNode, Literal, URIRef
from store_support import NASTY

from artprof_server.kb.records import TermReader, term_to_nt

TERMS = [
    *NASTY,
    Literal("01", datatype=XSD.integer, normalize=False),  # kept as it was, not normalised
    Literal("  two   words ", datatype=XSD.token, normalize=False),
    Literal("x", lang="en"),
    Literal("", datatype=URIRef("http://example.org/x#empty")),
    URIRef("http://example.org/x#a"),
    URIRef("urn:isbn:0451450523"),
    BNode("b1"),
]


@pytest.mark.parametrize("term", TERMS, ids=repr)
def test_a_stored_term_comes_back_as_rdflib_builds_it(term: object) -> None:
    text = term_to_nt(term)  # type: ignore[arg-type]
    back = TermReader()(text)
    assert back == term and hash(back) == hash(term) and type(back) is type(term)
    if isinstance(term, Literal):
        # as Literal(lexical, ..., normalize=False) builds it from the stored text
        built = Literal(str(term), lang=term.language, datatype=term.datatype, normalize=False)
        assert str(back) == str(term)
        assert (back.language, back.datatype) == (built.language, built.datatype)
        assert back.value == built.value and back.ill_typed == built.ill_typed
        assert back.eq(built) if built.value is not None else True


@pytest.mark.parametrize(
    "text",
    ["<a>b>", "<>", '"x"@', '"x"^^<', '"x', 'x"', '"x"@bad tag', '"x"^^<a>b>', "plain"],
)
def test_text_that_is_no_term_is_refused(text: str) -> None:
    with pytest.raises(ValueError, match=r"not a term|valid language tag"):
        TermReader()(text)
