"""SPARQL 1.1 Update over the knowledge base: every operation, graphs made and dropped,
one request applied as one batch (all or nothing)."""

from __future__ import annotations

import pytest
from rdflib import BNode, Literal, Namespace

from artprof_server.errors import Conflict, InvalidInput, NotFound
from artprof_server.kb import KnowledgeBase
from artprof_server.sparql import SparqlEngine

EX = Namespace("http://ex/")
G1, G2 = "http://ex/g1", "http://ex/g2"


@pytest.fixture
def kb() -> KnowledgeBase:
    return KnowledgeBase()


@pytest.fixture
def engine(kb: KnowledgeBase) -> SparqlEngine:
    return SparqlEngine(kb)


def graph(kb: KnowledgeBase, name: str) -> set[tuple]:
    return set(kb.graph_triples(name))


def test_insert_data_into_the_default_and_a_new_named_graph(kb, engine) -> None:
    summary = engine.update(
        f"INSERT DATA {{ <http://ex/a> <http://ex/p> 1 . GRAPH <{G1}> {{ <http://ex/b> <http://ex/p> 2 }} }}"
    )
    assert (summary.added, summary.removed) == (2, 0)
    assert graph(kb, "abox") == {(EX.a, EX.p, Literal(1))}
    assert graph(kb, G1) == {(EX.b, EX.p, Literal(2))}
    assert G1 in kb.graph_names()
    # Prolog-side reads (the KB's union) see it at once
    assert kb.contains(EX.b, EX.p, Literal(2))


def test_insert_data_blank_nodes_are_new_nodes_every_time(kb, engine) -> None:
    text = "INSERT DATA { _:x <http://ex/p> 1 }"
    engine.update(text)
    engine.update(text)  # the same (cached) text again: another node
    subjects = {s for s, _, _ in kb.graph_triples("abox")}
    assert len(subjects) == 2 and all(isinstance(s, BNode) for s in subjects)


def test_delete_data_and_delete_where(kb, engine) -> None:
    kb.add([(EX.a, EX.p, Literal(1)), (EX.a, EX.q, Literal(2)), (EX.b, EX.p, Literal(3))])
    engine.update("DELETE DATA { <http://ex/a> <http://ex/q> 2 }")
    assert not kb.contains(EX.a, EX.q, Literal(2))
    engine.update("DELETE WHERE { <http://ex/a> ?p ?o }")
    assert graph(kb, "abox") == {(EX.b, EX.p, Literal(3))}


def test_delete_insert_where_with_and_graph_templates(kb, engine) -> None:
    engine.update(
        f"INSERT DATA {{ GRAPH <{G1}> {{ <http://ex/a> <http://ex/p> 1 . <http://ex/b> <http://ex/p> 2 }} }}"
    )
    engine.update(
        f"WITH <{G1}> DELETE {{ ?s <http://ex/p> ?o }} INSERT {{ GRAPH <{G2}> {{ ?s <http://ex/q> ?o }} }} "
        "WHERE { ?s <http://ex/p> ?o FILTER(?o > 1) }"
    )
    assert graph(kb, G1) == {(EX.a, EX.p, Literal(1))}
    assert graph(kb, G2) == {(EX.b, EX.q, Literal(2))}


def test_where_reads_the_union_and_templates_write_the_abox(kb, engine) -> None:
    kb.add([(EX.Cup, EX.kind, Literal("container"))], graph="tbox")
    engine.update("INSERT { ?c <http://ex/seen> true } WHERE { ?c <http://ex/kind> ?k }")
    assert graph(kb, "abox") == {(EX.Cup, EX.seen, Literal(True))}


def test_using_restricts_what_where_reads(kb, engine) -> None:
    kb.add([(EX.a, EX.p, Literal(1))], graph="tbox")
    kb.add([(EX.b, EX.p, Literal(2))])
    engine.update(
        "INSERT { ?s <http://ex/hit> true } USING <urn:artprof:graph:tbox> WHERE { ?s <http://ex/p> ?o }"
    )
    assert (EX.a, EX.hit, Literal(True)) in graph(kb, "abox")
    assert (EX.b, EX.hit, Literal(True)) not in graph(kb, "abox")
    engine.update(
        "INSERT { ?s <http://ex/hit2> true } WHERE { ?s <http://ex/p> ?o }",
        using_graph_uris=["urn:artprof:graph:abox"],
    )
    assert {s for s, p, _ in kb.graph_triples("abox") if p == EX.hit2} == {EX.b}
    with pytest.raises(InvalidInput, match="USING"):
        engine.update(
            "INSERT { ?s <http://ex/x> 1 } USING <urn:artprof:graph:tbox> WHERE { ?s ?p ?o }",
            using_graph_uris=["urn:artprof:graph:abox"],
        )


def test_create_clear_drop(kb, engine) -> None:
    engine.update(f"CREATE GRAPH <{G1}>")
    assert G1 in kb.graph_names() and kb.graph_size(G1) == 0
    with pytest.raises(Conflict):
        engine.update(f"CREATE GRAPH <{G1}>")
    engine.update(f"CREATE SILENT GRAPH <{G1}>")  # SILENT: no error, no change
    engine.update(f"INSERT DATA {{ GRAPH <{G1}> {{ <http://ex/a> <http://ex/p> 1 }} }}")
    engine.update(f"CLEAR GRAPH <{G1}>")
    assert G1 in kb.graph_names() and kb.graph_size(G1) == 0
    engine.update(f"DROP GRAPH <{G1}>")
    assert G1 not in kb.graph_names()
    with pytest.raises(NotFound):
        engine.update(f"DROP GRAPH <{G1}>")
    engine.update(f"DROP SILENT GRAPH <{G1}>")


def test_clear_default_empties_the_abox_only(kb, engine) -> None:
    kb.add([(EX.a, EX.p, Literal(1))], graph="tbox")
    kb.add([(EX.b, EX.p, Literal(2))])
    engine.update("CLEAR DEFAULT")
    assert graph(kb, "abox") == set() and graph(kb, "tbox") == {(EX.a, EX.p, Literal(1))}


def test_add_copy_move(kb, engine) -> None:
    kb.add([(EX.a, EX.p, Literal(1))])
    engine.update(f"INSERT DATA {{ GRAPH <{G1}> {{ <http://ex/old> <http://ex/p> 0 }} }}")
    engine.update(f"COPY DEFAULT TO <{G1}>")
    assert graph(kb, G1) == {(EX.a, EX.p, Literal(1))}
    engine.update(f"ADD <{G1}> TO <{G2}>")
    assert graph(kb, G2) == {(EX.a, EX.p, Literal(1))}
    engine.update(f"MOVE <{G2}> TO <http://ex/g3>")
    assert G2 not in kb.graph_names()
    assert graph(kb, "http://ex/g3") == {(EX.a, EX.p, Literal(1))}
    with pytest.raises(NotFound):
        engine.update(f"ADD <{G2}> TO DEFAULT")


def test_a_failing_operation_undoes_the_whole_request(kb, engine) -> None:
    kb.add([(EX.keep, EX.p, Literal(1))])
    before = {name: graph(kb, name) for name in kb.graph_names()}
    generation = kb.generation
    with pytest.raises(NotFound):
        engine.update(
            f"INSERT DATA {{ <http://ex/a> <http://ex/p> 1 }} ; CREATE GRAPH <{G1}> ; "
            "CLEAR DEFAULT ; DROP GRAPH <http://ex/nothere>"
        )
    assert {name: graph(kb, name) for name in kb.graph_names()} == before
    assert kb.generation == generation


def test_later_operations_see_earlier_ones(kb, engine) -> None:
    engine.update(
        "INSERT DATA { <http://ex/a> <http://ex/p> 1 } ; "
        "INSERT { ?s <http://ex/q> ?o } WHERE { ?s <http://ex/p> ?o } ; "
        "DELETE DATA { <http://ex/a> <http://ex/p> 1 }"
    )
    assert graph(kb, "abox") == {(EX.a, EX.q, Literal(1))}


def test_load_is_refused_by_default(kb, engine) -> None:
    with pytest.raises(InvalidInput, match="LOAD <file:///etc/hostname> is not allowed"):
        engine.update("LOAD <file:///etc/hostname>")
    # SILENT: the refusal is not an error, and nothing is fetched or changed
    summary = engine.update("LOAD SILENT <http://127.0.0.1:9/x.ttl> INTO GRAPH <http://ex/g>")
    assert (summary.added, summary.removed) == (0, 0) and "http://ex/g" not in kb.graph_names()


def test_an_empty_update_changes_nothing(kb, engine) -> None:
    summary = engine.update("")
    assert (summary.added, summary.removed) == (0, 0)


def test_a_syntax_error_names_the_place(engine) -> None:
    with pytest.raises(InvalidInput) as caught:
        engine.update("INSERT DATA { <http://ex/a> <http://ex/p> }")
    assert caught.value.code == "syntax_error"


def test_clear_named_spares_the_default_graph_and_all_clears_everything(kb, engine) -> None:
    kb.add([(EX.a, EX.p, Literal(1))])
    kb.add([(EX.b, EX.p, Literal(2))], graph="tbox")
    engine.update(f"INSERT DATA {{ GRAPH <{G1}> {{ <http://ex/c> <http://ex/p> 3 }} }}")
    engine.update("CLEAR NAMED")
    assert graph(kb, "abox") == {(EX.a, EX.p, Literal(1))}
    assert graph(kb, "tbox") == set() and graph(kb, G1) == set()
    engine.update("DROP ALL")
    assert graph(kb, "abox") == set() and G1 not in kb.graph_names()
