"""The text form of stored terms: read back exactly as they were in memory."""

from __future__ import annotations

import pytest
from rdflib import XSD, BNode, Literal, URIRef
from store_support import NASTY

from artprof_server.kb.records import TermReader, TermTable, term_entry, term_to_nt

TERMS = [
    *NASTY,
    Literal("01", datatype=XSD.integer, normalize=False),  # kept as it was, not normalised
    Literal("abc", datatype=XSD.integer),  # ill-typed, and stays so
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
    assert_stored_as_built(TermReader()(text), term)


def assert_stored_as_built(back: object, term: object) -> None:
    assert back == term and hash(back) == hash(term) and type(back) is type(term)
    if isinstance(term, Literal):
        assert isinstance(back, Literal)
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


@pytest.mark.parametrize("term", TERMS, ids=repr)
def test_a_term_table_entry_comes_back_as_rdflib_builds_it(term: object) -> None:
    import json

    entry = json.loads(json.dumps(term_entry(7, term)))  # type: ignore[arg-type]
    table = TermTable()
    table.read([entry])
    assert_stored_as_built(table.nodes[7], term)


def test_one_term_table_builds_every_kind_of_literal_again_and_again() -> None:
    # a table makes one builder per datatype and language tag and reuses it: well-typed
    # and ill-typed literals of one datatype, in turn, each come back as rdflib builds it
    import json

    terms = [*TERMS, Literal("7", datatype=XSD.integer), Literal("y", lang="en")] * 3
    table = TermTable()
    table.read([json.loads(json.dumps(term_entry(n, t))) for n, t in enumerate(terms)])  # type: ignore[arg-type]
    for number, term in enumerate(terms):
        assert_stored_as_built(table.nodes[number], term)


@pytest.mark.parametrize(
    "entry",
    [
        [1, "x", "y"],
        ["1", "u", "http://example.org/a"],
        [-1, "u", "http://example.org/a"],
        [2**32, "u", "http://example.org/a"],
        [1, "u", 5],
        [1, "u"],
        [1, "b", ""],
        [1, "l", "x", "http://example.org/dt", "en"],  # a datatype and a language
        [1, "l", "x", None, "bad tag"],
        [1, "l", "x", 5, None],
        "not a list",
    ],
    ids=repr,
)
def test_a_bad_term_table_entry_is_refused(entry: object) -> None:
    with pytest.raises(ValueError, match=r"bad term table entry"):
        TermTable().read([entry])


def test_a_term_table_refuses_one_id_given_twice() -> None:
    with pytest.raises(ValueError, match=r"bad term table entry \[1, 'u', 'b'\]"):
        TermTable().read([[1, "u", "a"], [1, "u", "b"]])
