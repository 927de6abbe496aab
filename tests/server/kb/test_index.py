"""TripleIndex enumerates every pattern in insertion order (issue 12: SWI-Prolog's rdf_db
does), and a loaded document keeps its order whatever the process's hash seed."""

from __future__ import annotations

import itertools
import os
import random
import subprocess
import sys

import pytest
from rdflib import BNode, Literal, URIRef
from rdflib.term import Node

from artprof_server.kb.index import Triple, TripleIndex
from artprof_server.kb.knowledge_base import KnowledgeBase


def _n(name: str) -> URIRef:
    return URIRef(f"http://example.org/{name}")


# interleaved on purpose: grouping by subject, predicate or object would reorder them
TRIPLES = [
    (_n("b"), _n("p"), _n("x")),
    (_n("a"), _n("q"), _n("y")),
    (_n("a"), _n("p"), _n("x")),
    (_n("b"), _n("q"), _n("x")),
    (_n("a"), _n("p"), _n("z")),
    (_n("c"), _n("p"), _n("y")),
]


def _filled() -> TripleIndex:
    index = TripleIndex()
    for triple in TRIPLES:
        assert index.add_triple(*triple)
    return index


def test_every_pattern_enumerates_in_insertion_order() -> None:
    index = _filled()
    for s in (None, _n("a"), _n("b")):
        for p in (None, _n("p"), _n("q")):
            for o in (None, _n("x"), _n("y")):
                expected = [
                    t
                    for t in TRIPLES
                    if (s is None or t[0] == s)
                    and (p is None or t[1] == p)
                    and (o is None or t[2] == o)
                ]
                assert index.match(s, p, o) == expected, (s, p, o)


def test_removal_keeps_the_order_of_the_rest_and_a_re_added_triple_goes_last() -> None:
    index = _filled()
    assert index.remove_triple(*TRIPLES[0])
    assert index.match(None, None, None) == TRIPLES[1:]
    assert index.add_triple(*TRIPLES[0])
    assert index.match(None, None, None) == TRIPLES[1:] + TRIPLES[:1]
    assert index.match(None, _n("p"), None) == [TRIPLES[2], TRIPLES[4], TRIPLES[5], TRIPLES[0]]
    assert len(index) == len(TRIPLES)
    for triple in TRIPLES:
        assert index.remove_triple(*triple)
    assert index.match(None, None, None) == [] and len(index) == 0
    assert index.added_at(TRIPLES[0]) is None


def test_triples_of_properties_merges_in_insertion_order() -> None:
    kb = KnowledgeBase()
    kb.add(TRIPLES)
    assert kb.triples_of_properties(None, [_n("q"), _n("p")], None) == TRIPLES
    assert kb.triples_of_properties(_n("a"), [_n("q"), _n("p")], None) == [
        TRIPLES[1],
        TRIPLES[2],
        TRIPLES[4],
    ]


DOCUMENT = """@prefix : <http://example.org/> .
:s3 :p :o1 .
:s1 :q :o2 ; :p :o1 .
:s2 :p [ :r :o3 ] .
:s1 :p :o4 .
"""

PRINT_ORDER = f"""
from artprof_server.kb.knowledge_base import KnowledgeBase
kb = KnowledgeBase()
kb.load({DOCUMENT!r}, rdf_format="turtle")
for s, p, o in kb.triples(None, None, None):
    print(s.split("/")[-1] if not s.startswith("cb") else "_", p.split("/")[-1],
          o.split("/")[-1] if not o.startswith("cb") else "_")
"""


def test_a_loaded_document_keeps_its_order_under_any_hash_seed() -> None:
    orders = set()
    for seed in ("1", "2", "3"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        done = subprocess.run(
            [sys.executable, "-c", PRINT_ORDER], env=env, capture_output=True, text=True, check=True
        )
        orders.add(done.stdout)
    assert len(orders) == 1
    (order,) = orders
    # the parser's order, which is SWI-Prolog's rdf_load order too (a nested blank
    # node's triples come before the triple that names it)
    assert order.splitlines() == [
        "s3 p o1",
        "s1 q o2",
        "s1 p o1",
        "_ r o3",
        "s2 p _",
        "s1 p o4",
    ]


def test_adding_many_at_once_builds_the_same_index_as_one_by_one() -> None:
    triples = _bulk_triples()
    one, many = TripleIndex(), TripleIndex()
    new = [one.add_triple(*t) for t in triples]
    assert many.add_triples(triples) == sum(new)  # duplicates are not counted twice
    _same_index(many, one, triples)
    assert many.nodes() == one.nodes()
    for s, p, o in triples[:50]:  # and it stays a normal index: removal, re-adding
        assert many.remove_triple(s, p, o) == one.remove_triple(s, p, o)
    assert many.match(None, None, None) == one.match(None, None, None)


def test_a_link_of_several_properties_comes_in_the_order_it_was_added() -> None:
    # (s, ?, o) is answered from the subject's properties (no object→subject index);
    # the subject met q first, but the link by p between b and x came first
    index = TripleIndex()
    added = [(_n("b"), _n("q"), _n("z")), (_n("b"), _n("p"), _n("x")), (_n("b"), _n("q"), _n("x"))]
    for triple in added:
        index.add_triple(*triple)
    assert index.match(_n("b"), None, _n("x")) == [added[1], added[2]]
    assert index.match(_n("b"), None, _n("z")) == [added[0]]
    assert index.match(_n("b"), None, _n("nothing")) == []
    assert index.match(_n("nobody"), None, _n("x")) == []


def test_a_stream_of_new_values_does_not_grow_the_index() -> None:
    """Each node's id is forgotten with its last triple (and reused): a perception stream
    writes a new literal per sighting and removes the old one."""
    from rdflib import Literal

    index = TripleIndex()
    s, p = _n("cup"), _n("x")
    index.add_triple(s, p, Literal(0.0))
    for n in range(1, 5_000):
        assert index.remove_triple(s, p, Literal(float(n - 1)))
        assert index.add_triple(s, p, Literal(float(n)))
    assert index.match(s, p, None) == [(s, p, Literal(4999.0))]
    assert not index.mentions(Literal(0.0)) and index.mentions(Literal(4999.0))
    assert len(index._ids) == 3 and len(index._nodes) == 3  # memory, not behaviour
    assert max(index._nodes) < 10  # ids are reused, so packed keys stay small
    assert index.remove_triple(s, p, Literal(4999.0)) and len(index._ids) == 0


def test_a_node_in_two_positions_of_one_triple_is_released_once() -> None:
    index = TripleIndex()
    loop = (_n("a"), _n("p"), _n("a"))
    assert index.add_triple(*loop) and index.mentions(_n("a"))
    assert index.remove_triple(*loop) and not index.mentions(_n("a"))
    assert index.add_triple(*loop) and index.match(None, None, None) == [loop]
    assert index.added_at(loop) is not None and index.added_at((_n("a"), _n("p"), _n("b"))) is None


def _bulk_triples() -> list[tuple]:
    from rdflib import Literal

    ex = "http://example.org/bulk#"
    return [
        (
            URIRef(f"{ex}s{n % 7}"),
            URIRef(f"{ex}p{n % 3}"),
            Literal(n % 11) if n % 2 else URIRef(f"{ex}o{n % 5}"),
        )
        for n in range(300)
    ]


def _same_index(a: TripleIndex, b: TripleIndex, triples: list[tuple]) -> None:
    patterns = [(None, None, None)] + [
        tuple(part if keep else None for part, keep in zip(t, mask, strict=True))
        for t in triples[:40]
        for mask in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1), (1, 1, 1)]
    ]
    for pattern in patterns:
        assert a.match(*pattern) == b.match(*pattern), pattern  # same order too
    # (nodes() lists subjects by their first triple still held: after removals, not
    # the order the source index met them)
    assert set(a.nodes()) == set(b.nodes()) and len(a) == len(b)


def test_an_index_loaded_from_its_packed_ids_is_the_same_index() -> None:
    triples = _bulk_triples()
    original = TripleIndex()
    for triple in triples:
        original.add_triple(*triple)
    for triple in triples[:30:3]:  # holes in the ids, to be reused after the load
        original.remove_triple(*triple)
    nodes = dict(original.node_ids())
    chunks = list(original.packed_triples(per_chunk=17))  # several chunks, one part-filled
    assert len(chunks) == -(-len(original) // 17) and all(len(c) % 12 == 0 for c in chunks)
    loaded = TripleIndex()
    assert loaded.load_packed(dict(nodes), chunks) == len(original)
    _same_index(loaded, original, triples)
    assert dict(loaded.node_ids()) == nodes  # the same ids
    for s, p, o in triples[:50]:  # and it goes on as a normal index
        assert loaded.remove_triple(s, p, o) == original.remove_triple(s, p, o)
        assert loaded.add_triple(o if isinstance(o, URIRef) else s, p, s) == original.add_triple(
            o if isinstance(o, URIRef) else s, p, s
        )
    _same_index(loaded, original, triples)


def test_a_packed_load_into_a_filled_index_adds_node_by_node() -> None:
    triples = _bulk_triples()
    source = TripleIndex()
    source.add_triples(triples[150:])
    target, expected = TripleIndex(), TripleIndex()
    target.add_triples(triples[:150])
    expected.add_triples(triples)
    assert target.load_packed(dict(source.node_ids()), source.packed_triples(100)) == len(source)
    _same_index(target, expected, triples)


def test_a_packed_load_refuses_what_it_cannot_read() -> None:
    import pytest

    source = _filled()
    nodes = dict(source.node_ids())
    (chunk,) = source.packed_triples(100)
    with pytest.raises(ValueError, match=r"a chunk of triples is cut \(70 bytes\)"):
        TripleIndex().load_packed(dict(nodes), [chunk[:70]])
    missing = dict(nodes)
    del missing[max(missing)]
    with pytest.raises(ValueError, match=rf"names term {max(nodes)}, which the term table lacks"):
        TripleIndex().load_packed(missing, [chunk])
    twice = {**nodes, max(nodes) + 1: nodes[0]}
    with pytest.raises(ValueError, match="names a term twice"):
        TripleIndex().load_packed(twice, [chunk])


def test_terms_a_packed_load_does_not_use_are_forgotten() -> None:
    source = _filled()
    nodes = {**dict(source.node_ids()), 99: _n("unused")}
    loaded = TripleIndex()
    loaded.load_packed(nodes, source.packed_triples(100))
    assert not loaded.mentions(_n("unused")) and 99 not in dict(loaded.node_ids())
    loaded.add_triple(_n("new"), _n("p"), _n("x"))  # takes a free id below the top
    assert dict(loaded.node_ids())[len(source.node_ids())] == _n("new")


def _copy(node: Node) -> Node:
    """An equal node that is another object (as a query's parsed term is)."""
    if isinstance(node, Literal):
        return Literal(str(node), lang=node.language, datatype=node.datatype)
    return type(node)(str(node))


@pytest.mark.parametrize("seed", range(6))
def test_leaves_of_one_triple_and_of_many_answer_like_a_list_of_the_triples(seed: int) -> None:
    # A leaf holding one triple is the triple itself and becomes a dict at the second;
    # a few nodes and many random additions and removals pass through every shape
    # (one, several, back to one, none), checked against a plain insertion-ordered model.
    chance = random.Random(seed)
    subjects = [_n(f"s{i}") for i in range(3)]
    predicates = [_n(f"p{i}") for i in range(3)]
    objects = [*subjects[:2], Literal(1), Literal("1"), Literal("a", lang="en"), BNode("b0")]
    index, held = TripleIndex(), dict[Triple, None]()
    for step in range(400):
        triple = (chance.choice(subjects), chance.choice(predicates), chance.choice(objects))
        asked = tuple(_copy(node) for node in triple)
        if chance.random() < 0.55:
            assert index.add_triple(*asked) == (triple not in held)
            held.setdefault(triple)
        else:
            assert index.remove_triple(*asked) == (triple in held)
            held.pop(triple, None)
        if step % 20:
            continue
        for pattern in itertools.product(
            [None, *subjects], [None, *predicates], [None, *objects, _n("absent")]
        ):
            expected = [
                t for t in held if all(a is None or a == b for a, b in zip(pattern, t, strict=True))
            ]
            assert index.match(*(None if a is None else _copy(a) for a in pattern)) == expected
            s, p, o = pattern
            if s is not None and p is not None and o is not None:
                assert index.has(_copy(s), _copy(p), _copy(o)) == (pattern in held)
            if p is not None and o is not None and s is None:
                assert index.subjects_of(_copy(p), _copy(o)) == [t[0] for t in expected]
            if s is not None and p is not None and o is None:
                assert index.objects_of(_copy(s), _copy(p)) == [t[2] for t in expected]
    assert len(index) == len(held)
    assert set(index.nodes()) == {node for t in held for node in t}
    # exactly the nodes still mentioned keep an id: removals release the rest (they are
    # checked only when a role of theirs empties)
    assert set(index._nodes.values()) == set(index._ids) == set(index.nodes())
    assert all(index._ids[node] == number for number, node in index._nodes.items())
    loaded = TripleIndex()  # a snapshot of it reads back the same
    assert loaded.load_packed(dict(index.node_ids()), index.packed_triples(per_chunk=7)) == len(
        held
    )
    assert loaded.match(None, None, None) == list(held)
    bulk = TripleIndex()
    assert bulk.add_triples(list(held) * 2) == len(held)
    _same_index(bulk, index, list(held))


def test_add_each_and_remove_each_report_what_they_changed() -> None:
    """The bulk methods a batch is applied with: the triples that were new (as the index
    holds them), the positions of those that were removed; the index ends as one changed
    triple by triple."""
    triples = _bulk_triples()
    bulk, single = TripleIndex(), TripleIndex()
    new = bulk.add_each(triples)
    expected = [t for t in triples if single.add_triple(*t)]
    assert new == expected and len(new) < len(triples)  # _bulk_triples repeats some
    first: dict[Node, Node] = {}  # the first equal node given
    for node in itertools.chain.from_iterable(triples):
        first.setdefault(node, node)
    assert all(node is first[node] for t in new for node in t)
    _same_index(bulk, single, triples)

    # one missing, one listed twice (removed at its first position)
    doomed = [triples[5], (_n("nobody"), _n("p"), _n("x")), triples[5], triples[9]]
    assert triples[5] != triples[9]
    assert bulk.remove_each(doomed) == [0, 3]
    for t in dict.fromkeys(doomed):
        single.remove_triple(*t)
    _same_index(bulk, single, triples)
    assert bulk.remove_each(doomed) == [] and bulk.add_each([]) == []


def test_removing_a_subjects_triples_at_once_frees_each_id_once() -> None:
    """remove_each releases the nodes its triples mentioned at its end: an evicted
    sighting's subject, in a dozen of its triples, is freed once; a node another triple
    still mentions keeps its id; the freed ids are reused, never handed out twice."""
    index = TripleIndex()
    sighting, kept = _n("perception_1"), _n("perception_2")
    shared = Literal(0.5)
    doomed = [(sighting, _n(f"p{n}"), Literal(float(n))) for n in range(12)]
    doomed.append((sighting, _n("score"), shared))
    index.add_each([*doomed, (kept, _n("score"), shared)])
    before = len(index._ids)
    released: list[Node] = []
    assert index.remove_each(doomed, released) == list(range(13))
    # gone: the sighting, its 12 own predicates and literals; kept: what the other
    # sighting's triple mentions (its subject, "score", the shared literal)
    assert not index.mentions(sighting) and index.mentions(shared)
    assert len(released) == 25 and set(released) == {
        node for triple in doomed for node in triple if not index.mentions(node)
    }
    assert sighting in released and shared not in released and _n("score") not in released
    assert before == 28 and len(index._ids) == 3 and len(index._nodes) == 3
    assert len(index._free_ids) == len(set(index._free_ids))
    index.add_each(doomed)
    ids = list(index._ids.values())
    assert len(ids) == len(set(ids)) == before  # the freed ids came back, each once
    assert index.match(sighting, None, None) == doomed
    assert index.match(None, _n("score"), shared) == [(kept, _n("score"), shared), doomed[-1]]
