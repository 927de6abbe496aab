"""The text form of stored terms: read back exactly as they were in memory."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from rdflib import XSD, BNode, Literal, URIRef
from store_support import NASTY, version_2_entries

from artprof_server.kb.records import TermReader, TermTable, term_groups, term_to_nt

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


def stored_groups(terms: list[object]) -> list[object]:
    """The term table of ``terms`` numbered in order, through JSON as a snapshot stores it."""
    return json.loads(json.dumps(term_groups(enumerate(terms))))  # type: ignore[arg-type]


@pytest.mark.parametrize("term", TERMS, ids=repr)
def test_a_term_table_group_comes_back_as_rdflib_builds_it(term: object) -> None:
    table = TermTable()
    table.read_groups(stored_groups([term]))
    assert_stored_as_built(table.nodes[0], term)


def test_a_term_table_groups_terms_by_kind_keeping_their_order() -> None:
    terms = [
        URIRef("http://example.org/x#a"),
        Literal(1),
        Literal("x", lang="en"),
        URIRef("http://example.org/x#b"),
        Literal(2),
        BNode("n1"),
        Literal("y", lang="en"),
        Literal("z", lang="de"),
        Literal("plain"),
    ]
    assert stored_groups(terms) == [
        ["u", None, [0, 3], ["http://example.org/x#a", "http://example.org/x#b"]],
        ["l", str(XSD.integer), [1, 4], ["1", "2"]],
        ["lang", "en", [2, 6], ["x", "y"]],
        ["b", None, [5], ["n1"]],
        ["lang", "de", [7], ["z"]],
        ["l", None, [8], ["plain"]],
    ]


def test_one_term_table_builds_every_kind_of_literal_again_and_again() -> None:
    # a table makes one builder per datatype and language tag and reuses it: well-typed
    # and ill-typed literals of one datatype, in turn, each come back as rdflib builds it;
    # and the same table reads several chunks' groups
    terms = [*TERMS, Literal("7", datatype=XSD.integer), Literal("y", lang="en")] * 3
    table = TermTable()
    half = len(terms) // 2
    table.read_groups(stored_groups(terms[:half]))
    rest = json.loads(json.dumps(term_groups((half + n, t) for n, t in enumerate(terms[half:]))))  # type: ignore[misc]
    table.read_groups(rest)
    for number, term in enumerate(terms):
        assert_stored_as_built(table.nodes[number], term)


@pytest.mark.parametrize(
    "group",
    [
        ["x", None, [1], ["y"]],  # no such kind
        ["u", None, ["1"], ["http://example.org/a"]],
        ["u", None, [True], ["http://example.org/a"]],
        ["u", None, [-1], ["http://example.org/a"]],
        ["u", None, [2**32], ["http://example.org/a"]],
        ["u", None, [1], [5]],
        ["u", None, [1, 2], ["http://example.org/a"]],  # more numbers than texts
        ["u", None, [], []],
        ["u", "tag", [1], ["http://example.org/a"]],  # an IRI has no tag
        ["u", None, [1]],
        ["b", None, [1], [""]],
        ["l", 5, [1], ["x"]],
        ["lang", "bad tag", [1], ["x"]],
        ["lang", "", [1], ["x"]],
        ["lang", None, [1], ["x"]],
        "not a group",
    ],
    ids=repr,
)
def test_a_bad_term_table_group_is_refused(group: object) -> None:
    with pytest.raises(ValueError, match=r"bad term table group"):
        TermTable().read_groups(json.loads(json.dumps([group])))


def test_a_term_table_refuses_one_number_given_twice() -> None:
    with pytest.raises(ValueError, match=r"bad term table group \['u', None, 2 numbers\]"):
        TermTable().read_groups([["u", None, [1, 1], ["a", "b"]]])
    with pytest.raises(ValueError, match=r"bad term table group \['l', None, 1 numbers\]"):
        TermTable().read_groups([["u", None, [1], ["a"]], ["l", None, [1], ["b"]]])


# format 2's term tables, one entry per term: still read (a store is rewritten in
# groups at its first open for writing)


@pytest.mark.parametrize("term", TERMS, ids=repr)
def test_a_format_2_term_table_entry_comes_back_as_rdflib_builds_it(term: object) -> None:
    table = TermTable()
    table.read_entries(version_2_entries(stored_groups([term])))  # type: ignore[arg-type]
    assert_stored_as_built(table.nodes[0], term)


def test_format_2_entries_of_every_kind_come_back_again_and_again() -> None:
    terms = [*TERMS, Literal("7", datatype=XSD.integer), Literal("y", lang="en")] * 3
    table = TermTable()
    table.read_entries(version_2_entries(stored_groups(terms)))  # type: ignore[arg-type]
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
def test_a_bad_format_2_term_table_entry_is_refused(entry: object) -> None:
    with pytest.raises(ValueError, match=r"bad term table entry"):
        TermTable().read_entries([entry])


def test_a_format_2_term_table_refuses_one_id_given_twice() -> None:
    with pytest.raises(ValueError, match=r"bad term table entry \[1, 'u', 'b'\]"):
        TermTable().read_entries([[1, "u", "a"], [1, "u", "b"]])


def test_the_shared_awkward_terms_are_made_without_a_logged_traceback() -> None:
    """Regression: making the ill-typed literal of ``NASTY`` logged rdflib's traceback,
    which every benchmark printed at its start (they import the tests' conftest)."""
    made = subprocess.run(
        [sys.executable, "-c", "import store_support; print(store_support.NASTY[-1].ill_typed)"],
        cwd=Path(__file__).resolve().parents[2],
        capture_output=True,
        text=True,
        check=True,
    )
    assert made.stdout.strip() == "True"
    assert "Failed to convert" not in made.stderr


def test_a_record_names_the_graphs_its_batch_created_and_dropped() -> None:
    from artprof_server.kb.records import decode_batch, encode_batch

    def is_graph(name: str) -> bool:
        return name.startswith("http://")

    text = encode_batch([], [], created=["http://ex/new"], dropped=["http://ex/old"])
    decoded = decode_batch(text, is_graph)
    assert list(decoded.created) == ["http://ex/new"] and list(decoded.dropped) == ["http://ex/old"]
    assert "new" not in json.loads(encode_batch([], []))  # nothing to say, nothing written
    for bad in ({"new": "http://ex/new"}, {"new": [1]}, {"drop": ["no graph"]}):
        with pytest.raises(ValueError, match="graphs"):
            decode_batch(json.dumps({"add": [], "del": [], **bad}), is_graph)
