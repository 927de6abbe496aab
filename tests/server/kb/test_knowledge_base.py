"""KnowledgeBase: snapshots, atomic batches, closures and the type index."""

from __future__ import annotations

import threading

import pytest
from rdflib import OWL, RDF, RDFS, Literal, URIRef

from artprof_server.errors import OntologyLoadError
from artprof_server.kb import Batch, KnowledgeBase
from artprof_server.namespaces import ARTPROF as A


@pytest.fixture
def kb() -> KnowledgeBase:
    kb = KnowledgeBase()
    kb.add(
        [
            (A.Fruit, RDFS.subClassOf, A.Food),
            (A.Apple, RDFS.subClassOf, A.Fruit),
            (A.Orange, RDFS.subClassOf, A.Fruit),
        ],
        graph="tbox",
    )
    return kb


def test_subclass_closure_is_reflexive_and_transitive(kb: KnowledgeBase) -> None:
    assert kb.subclasses_of(A.Food) == {A.Food, A.Fruit, A.Apple, A.Orange}
    assert kb.superclasses_of(A.Apple) == {A.Apple, A.Fruit, A.Food}


def test_closure_cache_is_dropped_by_a_hierarchy_write_only(kb: KnowledgeBase) -> None:
    assert A.Banana not in kb.subclasses_of(A.Fruit)
    kb.add([(URIRef("http://x/b1"), RDF.type, A.Banana)])  # ABox write: cache kept
    assert A.Banana not in kb.subclasses_of(A.Fruit)
    kb.add([(A.Banana, RDFS.subClassOf, A.Fruit)])
    assert A.Banana in kb.subclasses_of(A.Fruit)
    assert kb.individuals_of(A.Fruit) == [URIRef("http://x/b1")]


def test_equivalent_classes_join_the_closure(kb: KnowledgeBase) -> None:
    kb.add([(A.Pome, OWL.equivalentClass, A.Apple)], graph="tbox")
    assert A.Pome in kb.subclasses_of(A.Fruit)


def test_individuals_of_walks_subclasses_without_duplicates(kb: KnowledgeBase) -> None:
    a1, o1 = URIRef("http://x/a1"), URIRef("http://x/o1")
    kb.add([(a1, RDF.type, A.Apple), (a1, RDF.type, A.Fruit), (o1, RDF.type, A.Orange)])
    assert sorted(kb.individuals_of(A.Fruit)) == [a1, o1]
    assert kb.individuals_of(A.Orange) == [o1]
    kb.remove([(a1, RDF.type, A.Apple)])
    assert sorted(kb.individuals_of(A.Fruit)) == [a1, o1]  # still typed Fruit directly
    kb.remove([(a1, RDF.type, A.Fruit)])
    assert kb.individuals_of(A.Fruit) == [o1]


def test_triple_in_two_graphs_is_listed_once(kb: KnowledgeBase) -> None:
    t = (URIRef("http://x/a1"), RDF.type, A.Apple)
    kb.add([t], graph="abox")
    kb.add([t], graph="plans")
    assert kb.triples(*t) == [t]
    kb.remove([t], graph="abox")
    assert kb.contains(*t)
    assert kb.individuals_of(A.Apple) == [t[0]]  # index kept: plans graph still has it


def test_reads_are_snapshots_under_concurrent_writes(kb: KnowledgeBase) -> None:
    kb.add([(URIRef(f"http://x/a{i}"), RDF.type, A.Apple) for i in range(1000)])
    stop = threading.Event()

    def writer() -> None:
        i = 1000
        while not stop.is_set():
            kb.add([(URIRef(f"http://x/a{i}"), RDF.type, A.Apple)])
            i += 1

    thread = threading.Thread(target=writer)
    thread.start()
    try:
        for _ in range(200):
            snapshot = kb.triples(None, RDF.type, A.Apple)
            assert len(snapshot) >= 1000
            assert len(set(snapshot)) == len(snapshot)
    finally:
        stop.set()
        thread.join()


def test_batch_is_applied_whole_and_readers_never_see_half(kb: KnowledgeBase) -> None:
    subjects = [URIRef(f"http://x/p{i}") for i in range(2000)]
    seen_sizes: set[int] = set()
    done = threading.Event()

    def reader() -> None:
        while not done.is_set():
            seen_sizes.add(len(kb.triples(None, RDF.type, A.Orange)))

    thread = threading.Thread(target=reader)
    thread.start()
    for _ in range(5):
        kb.apply(Batch(additions=[(s, RDF.type, A.Orange) for s in subjects]))
        kb.apply(Batch(removals=[(s, RDF.type, A.Orange) for s in subjects]))
    done.set()
    thread.join()
    assert seen_sizes <= {0, 2000}


def test_transaction_applies_nothing_when_the_block_raises(kb: KnowledgeBase) -> None:
    before = len(kb)
    with pytest.raises(RuntimeError), kb.transaction() as batch:
        batch.add(URIRef("http://x/z"), RDF.type, A.Apple)
        raise RuntimeError("robot dropped it")
    assert len(kb) == before


def test_malformed_ontology_adds_nothing(kb: KnowledgeBase) -> None:
    before = len(kb)
    with pytest.raises(OntologyLoadError) as info:
        kb.load(b"@prefix ex: <http://ex/> .\nex:a ex:b ex:c .\nex:d ex:e", "turtle")
    assert "turtle" in info.value.message
    assert len(kb) == before


def test_owl_file_in_turtle_is_sniffed(tmp_path, kb: KnowledgeBase) -> None:
    path = tmp_path / "mine.owl"
    path.write_text("@prefix ex: <http://ex/> .\nex:a a ex:C .\n")
    assert kb.load_file(path).added == 1
    assert kb.prefixes.get("ex") == "http://ex/"


def test_generation_counts_effective_writes(kb: KnowledgeBase) -> None:
    g = kb.generation
    kb.add([(A.Apple, RDFS.subClassOf, A.Fruit)], graph="tbox")  # already there
    assert kb.generation == g
    kb.add([(URIRef("http://x/n"), A.length, Literal(0.08))])
    assert kb.generation == g + 1


def test_schema_generation_ignores_volatile_writes(kb: KnowledgeBase) -> None:
    kb.mark_volatile([A.positionX])
    kb.watch_types([A.Algorithm])
    apple = URIRef("http://x/apple_1")
    g = kb.schema_generation
    kb.add([(apple, RDF.type, A.Apple), (apple, A.positionX, Literal(0.5))])
    assert kb.schema_generation == g  # a new individual and its pose: not schema
    kb.add([(URIRef("http://x/op"), RDF.type, A.Algorithm)])
    assert kb.schema_generation == g + 1  # a new operator is
    kb.add([(A.Apple, A.shapeOfObject, A.Sphere)])
    assert kb.schema_generation == g + 2  # a class feature written into the ABox is
    kb.add([(URIRef("http://x/q"), A.positionX, Literal(1.0))], graph="tbox")
    assert kb.schema_generation == g + 3  # and any TBox write is
    kb.remove([(apple, A.positionX, Literal(0.5))])
    assert kb.schema_generation == g + 3


def test_loading_a_document_with_blank_nodes_twice_adds_nothing(kb: KnowledgeBase) -> None:
    """Regression: blank nodes got fresh labels at every parse, so each start (and each
    repeated POST /ontologies) added another copy of every OWL restriction."""
    ttl = b"""@prefix a: <http://artprof.org/ontology#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
a:TakeACup rdfs:subClassOf [ a owl:Restriction ; owl:onProperty a:objectActedOn ;
                              owl:someValuesFrom a:Cup ] .
"""
    first = kb.load(ttl, "turtle")
    assert first.added == 4
    assert kb.load(ttl, "turtle").added == 0


def test_listeners_see_the_triples_a_batch_really_changed(kb: KnowledgeBase) -> None:
    seen = []
    kb.add_listener(seen.append)
    a1 = URIRef("http://x/a1")
    kb.add([(a1, RDF.type, A.Apple)])
    kb.add([(a1, RDF.type, A.Apple)])  # nothing new: no call
    kb.apply(Batch(additions=[(a1, A.length, Literal(0.1))], removals=[(a1, RDF.type, A.Apple)]))
    kb.add([(A.Pear, RDFS.subClassOf, A.Fruit)], graph="tbox")
    assert [(s.additions, s.removals, s.schema) for s in seen] == [
        (((a1, RDF.type, A.Apple),), (), False),
        (((a1, A.length, Literal(0.1)),), ((a1, RDF.type, A.Apple),), True),
        (((A.Pear, RDFS.subClassOf, A.Fruit),), (), True),
    ]


def test_a_recording_thread_notes_the_patterns_of_its_reads_only(kb: KnowledgeBase) -> None:
    a1 = URIRef("http://x/a1")
    kb.add([(a1, RDF.type, A.Apple)])
    other: list[object] = []
    kb.subclasses_of(A.Fruit)  # a warm closure cache: no hierarchy reads below
    with kb.recording_reads() as patterns:
        assert kb.is_recording()
        kb.individuals_of(A.Fruit)
        kb.objects(a1, A.length)
        kb.value(a1, None)
        worker = threading.Thread(target=lambda: other.append(kb.triples(None, None, None)))
        worker.start()
        worker.join()
    assert not kb.is_recording()
    assert patterns == {
        (None, RDF.type, A.Fruit),
        (None, RDF.type, A.Apple),
        (None, RDF.type, A.Orange),
        (a1, A.length, None),
        (a1, None, None),
    }
    kb.triples(None, None, None)  # after the block: not recorded
    assert len(patterns) == 5


# ------------------------------------------------------------ atomic sections


def _x(local: str) -> URIRef:
    return URIRef(f"http://x/{local}")


def test_an_atomic_section_is_one_store_transaction(tmp_path) -> None:
    """Three batches in one section: one log row on a durable store, holding their net
    effect (a triple added then removed again is in neither list); they survive a
    reopen."""
    from artprof_server.kb.sqlite_log import SQLiteStore

    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase(SQLiteStore(path))
    kb.add([(_x("keep"), RDF.type, A.Apple)])
    head = kb.store.engine.head()
    with kb.atomic():
        kb.add([(_x("a"), RDF.type, A.Apple), (_x("gone"), RDF.type, A.Apple)])
        kb.remove([(_x("gone"), RDF.type, A.Apple), (_x("keep"), RDF.type, A.Apple)])
        kb.add([(_x("p"), RDF.type, A.Apple)], graph="plans")
    assert kb.store.engine.head() == head + 1
    (row,) = kb.store.engine.entries_after(head)
    assert "gone" not in row[1]
    kb.store.close()
    reopened = KnowledgeBase(SQLiteStore(path))
    assert reopened.individuals_of(A.Apple) == [_x("a"), _x("p")]
    reopened.store.close()


@pytest.mark.parametrize("durable", [False, True])
def test_an_atomic_section_that_raises_leaves_nothing(tmp_path, durable: bool) -> None:
    from artprof_server.kb.sqlite_log import SQLiteStore

    store = SQLiteStore(tmp_path / "kb.sqlite3") if durable else None
    kb = KnowledgeBase(store)
    kb.add([(_x("keep"), RDF.type, A.Apple)])
    seen: list[int] = []
    kb.add_listener(lambda summary: seen.append(summary.added))
    before = {g: set(kb.graph_triples(g)) for g in kb.graph_names()}
    generation = kb.generation
    with pytest.raises(RuntimeError), kb.atomic():
        kb.add([(_x("a"), RDF.type, A.Apple)])
        kb.remove([(_x("keep"), RDF.type, A.Apple)])
        kb.add([(_x("p"), RDF.type, A.Apple)], graph="plans")
        assert kb.individuals_of(A.Apple) == [_x("a"), _x("p")]  # seen inside
        raise RuntimeError("the decision failed")
    assert {g: set(kb.graph_triples(g)) for g in kb.graph_names()} == before
    assert kb.individuals_of(A.Apple) == [_x("keep")]
    assert kb.generation != generation  # caches built inside are not trusted
    assert seen == []  # listeners hear only of what was committed
    if durable:
        head = kb.store.engine.head()
        kb.add([(_x("b"), RDF.type, A.Apple)])  # the store still takes writes
        assert kb.store.engine.head() == head + 1
        kb.store.close()


def test_writes_of_one_graph_leave_the_counter_excluding_it() -> None:
    kb = KnowledgeBase()
    outside = kb.generation_excluding("plans")
    kb.add([(_x("p"), RDF.type, A.Apple)], graph="plans")
    assert kb.generation_excluding("plans") == outside
    kb.add([(_x("a"), RDF.type, A.Apple)])
    assert kb.generation_excluding("plans") != outside


def test_a_batch_is_judged_by_every_predicate_and_class_it_writes(kb: KnowledgeBase) -> None:
    """Schema changes are decided per predicate and class of a batch (not per triple):
    one non-volatile triple, or one typed with a watched class, among many volatile ones
    moves the counter; a batch of volatile ones alone does not."""
    kb.mark_volatile([A.positionX, A.positionY])
    kb.watch_types([A.Algorithm])
    poses = [(URIRef(f"http://x/o{n}"), A.positionX, Literal(float(n))) for n in range(500)]
    g = kb.schema_generation
    kb.add([*poses, (URIRef("http://x/o1"), RDF.type, A.Apple)])
    assert kb.schema_generation == g
    kb.add([*poses[:10], (URIRef("http://x/o1"), A.positionY, Literal(1.0))])
    assert kb.schema_generation == g  # nothing new but a volatile triple
    kb.add([(URIRef("http://x/o2"), A.positionY, Literal(2.0)), (A.Apple, A.colour, A.Red)])
    assert kb.schema_generation == g + 1
    kb.add(
        [
            (URIRef("http://x/o3"), A.positionY, Literal(3.0)),
            (URIRef("http://x/op"), RDF.type, A.Algorithm),
        ]
    )
    assert kb.schema_generation == g + 2
    kb.remove([*poses[:3], (A.Apple, A.colour, A.Red)])
    assert kb.schema_generation == g + 3
    kb.remove(poses[3:])
    assert kb.schema_generation == g + 3


def test_a_removal_from_every_graph_counts_a_triple_once_and_keeps_the_type_index(
    kb: KnowledgeBase,
) -> None:
    """A triple held by two graphs is removed from both and counted once; an individual
    stays an instance while some graph still types it."""
    apple, pear = URIRef("http://x/apple"), URIRef("http://x/pear")
    typed = (apple, RDF.type, A.Apple)
    kb.add([typed, (pear, RDF.type, A.Apple)])
    kb.add([typed], graph="plans")
    seen: list[object] = []
    kb.add_listener(seen.append)
    summary = kb.remove([typed, (pear, RDF.type, A.Apple), typed])
    assert (summary.removed, seen[-1].removals) == (2, (typed, (pear, RDF.type, A.Apple)))
    assert kb.individuals_of(A.Apple) == []
    kb.add([typed, (pear, RDF.type, A.Apple)])
    kb.add([typed], graph="plans")
    assert kb.remove([typed], graph="abox").removed == 1
    assert kb.individuals_of(A.Apple) == [apple, pear]  # plans still types the apple
    assert kb.remove([typed], graph="plans").removed == 1
    assert kb.individuals_of(A.Apple) == [pear]


def test_graph_additions_keep_their_order_across_graphs(kb: KnowledgeBase) -> None:
    """A batch's triples for several graphs are added in the order given, so reads across
    graphs list them in that order (rdf_has/3 over a property's subproperties)."""
    s = URIRef("http://x/s")
    given = [
        ("plans", (s, A.p1, Literal(1))),
        ("abox", (s, A.p2, Literal(2))),
        ("plans", (s, A.p3, Literal(3))),
    ]
    kb.apply(Batch(graph_additions=given))
    found = kb.triples_of_properties(s, [A.p3, A.p2, A.p1], None)
    assert found == [t for _, t in given]
