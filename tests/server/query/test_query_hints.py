"""'Did you mean' hints: unknown predicates name the nearest defined ones, and a goal's
IRIs that the knowledge base never mentions get warnings (issue 12 item 4)."""

from __future__ import annotations

import pytest

from artprof_server.errors import UnknownPredicate
from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.namespaces import ARTPROF
from artprof_server.query import Engine, hints


def unknown(engine: Engine, text: str) -> UnknownPredicate:
    with pytest.raises(UnknownPredicate) as caught:
        engine.run(text)
    return caught.value


def test_a_misspelled_built_in_names_the_one_meant(engine: Engine) -> None:
    error = unknown(engine, "rdfs_subclas_of(X, artprof:'Fruit')")
    assert error.details["suggestions"][0] == "rdfs_subclass_of/2"
    assert error.details["predicate"] == "rdfs_subclas_of/2"
    assert error.message.startswith(
        "unknown procedure rdfs_subclas_of/2; did you mean rdfs_subclass_of/2"
    )


def test_the_same_name_with_another_arity_comes_first(engine: Engine) -> None:
    assert unknown(engine, "member(X)").details["suggestions"][0] == "member/2"


def test_user_rules_and_library_predicates_are_candidates(engine: Engine) -> None:
    engine.consult("fruit_on_table(X) :- rdf(X, artprof:locatedAt, artprof:table1).", "user")
    assert "fruit_on_table/1" in unknown(engine, "fruit_on_tabel(X)").details["suggestions"]
    # a library predicate written in Prolog (the prelude), not a Python built-in
    assert engine.database.preds[("last", 2)].library
    assert "last/2" in unknown(engine, "lastt([1, 2], X)").details["suggestions"]


def test_a_call_only_seen_when_it_runs_gets_suggestions_too(engine: Engine) -> None:
    # G is unbound when the goal is checked: the machine raises, the query adds the hint
    error = unknown(engine, "G = lenght(L, 2), call(G)")
    assert error.details["suggestions"] == ["length/2"]
    assert "did you mean length/2?" in error.message


def test_a_name_near_nothing_gets_no_suggestions(engine: Engine) -> None:
    error = unknown(engine, "zqxv_wombat(1)")
    assert "suggestions" not in error.details
    assert error.message == "unknown procedure zqxv_wombat/1"


def test_catch_sees_the_iso_term_whatever_the_hint(engine: Engine) -> None:
    solutions = engine.solutions("_G = membr(a, [a]), catch(_G, error(E, _), true)")
    assert solutions == [
        {"E": {"term": ["existence_error", "procedure", {"term": ["/", "membr", 2]}]}}
    ]


def test_predicate_suggestions_skip_internal_helpers() -> None:
    defined = [("$member_helper", 2), ("member", 2), ("memberchk", 2)]
    assert hints.predicate_suggestions("membr", 2, defined) == ["member/2", "memberchk/2"]


def warnings(kb: KnowledgeBase, engine: Engine, text: str) -> list[str]:
    goal, _ = engine.parse(text)
    return hints.iri_warnings(goal, kb, kb.prefixes)


def test_an_iri_nobody_mentions_is_named_with_the_nearest(
    kb: KnowledgeBase, engine: Engine
) -> None:
    assert warnings(kb, engine, "rdfs_individual_of(X, artprof:'Aple')") == [
        "artprof:Aple is not mentioned anywhere; did you mean artprof:Apple?"
    ]


def test_known_iris_standard_vocabulary_and_literals_give_no_warning(
    kb: KnowledgeBase, engine: Engine
) -> None:
    text = (
        "rdf(X, rdf:type, artprof:'Apple'), rdf(X, rdfs:label, literal('http://x.org/nowhere')),"
        " rdfs_individual_of(X, owl:'Thing')"
    )
    assert warnings(kb, engine, text) == []


def test_full_iris_and_other_namespaces_are_checked(kb: KnowledgeBase, engine: Engine) -> None:
    found = warnings(kb, engine, "rdf(X, 'http://example.org/vocab#colour', _)")
    assert found == ["http://example.org/vocab#colour is not mentioned anywhere"]
    # a typo in a W3C vocabulary is found among its own terms
    assert warnings(kb, engine, "rdf(X, rdfs:subClasOf, Y)") == [
        "rdfs:subClasOf is not mentioned anywhere; did you mean rdfs:subClassOf?"
    ]


def test_a_write_makes_an_iri_mentioned(kb: KnowledgeBase, engine: Engine) -> None:
    assert warnings(kb, engine, "rdf(artprof:'Kiwi', X, Y)")
    kb.add([(ARTPROF.Kiwi, ARTPROF.locatedAt, ARTPROF.table1)])
    assert warnings(kb, engine, "rdf(artprof:'Kiwi', X, Y)") == []
    # and the suggestions follow the knowledge base (the cache of names is per generation)
    assert warnings(kb, engine, "rdf(artprof:'Kiwii', X, Y)") == [
        "artprof:Kiwii is not mentioned anywhere; did you mean artprof:Kiwi?"
    ]
