"""Operator selection (§4.2 with the §4.3 similarity fallback) over the real ontology."""

from __future__ import annotations

import random

import pytest
from rdflib import OWL, RDF, RDFS, XSD, Literal

from artprof_server.errors import NotFound
from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF as A
from artprof_server.operators import (
    operators_for,
    rank_operators,
    select_operator,
    similarity_value,
)

# Table 4 of the paper: object -> operator (known = the object has its own operator).
TABLE_4 = {
    "Orange": ("pickingUpOrange", True),
    "Cup": ("pickingUpCup", True),
    "Football": ("pickingUpFootball", True),
    "Apple": ("pickingUpOrange", False),
    "WaterBottle": ("pickingUpCup", False),
    "Watermelon": ("pickingUpFootball", False),
}
PICK = A.PickingUpAnObject


def add_operator(kb: KnowledgeBase, name: str, action, cls, service: str = "svc") -> None:
    kb.add(
        [
            (A[name], RDF.type, A.Algorithm),
            (A[name], A.operatorAction, action),
            (A[name], A.objectActedOn, cls),
            (A[name], A.serviceName, Literal(service)),
            (A[name], A.serviceReq, Literal(f"{name}Req")),
            (A[name], A.serviceRes, Literal("status")),
            (A[name], A.serviceSrv, Literal(name)),
        ]
    )


def add_detected(kb: KnowledgeBase, name: str, cls, size: tuple[float, float, float]) -> None:
    kb.add(
        [(A[name], RDF.type, cls)]
        + [
            (A[name], prop, Literal(v, datatype=XSD.double))
            for prop, v in zip((A.length, A.width, A.height), size, strict=True)
        ]
    )


@pytest.mark.parametrize("name", sorted(TABLE_4))
def test_table_4_selection(kb: KnowledgeBase, name: str) -> None:
    operator, exact = TABLE_4[name]
    best = select_operator(kb, PICK, A[name])
    assert best.operator == A[operator]
    assert best.exact is exact
    assert best.action == PICK


def test_ranking_details(kb: KnowledgeBase) -> None:
    ranking = rank_operators(kb, PICK, A.Apple)
    assert [r.operator for r in ranking] == [
        A.pickingUpOrange,
        A.pickingUpFootball,
        A.pickingUpCup,
    ]
    best = ranking[0]
    assert best.object_class == A.Orange
    assert round(best.similarity, 2) == 0.95
    assert best.similarity == similarity_value(kb, A.Orange, A.Apple)
    assert (best.service_name, best.service_req, best.service_res, best.service_srv) == (
        "pick_top",
        "pickingUpOrangeReq",
        "status",
        "pickUpOrange",
    )
    assert [r.similarity for r in ranking] == sorted((r.similarity for r in ranking), reverse=True)


def test_service_names_for_the_other_primitives(kb: KnowledgeBase) -> None:
    expected = {
        A.PuttingDownAnObject: (A.Apple, "put_down"),
        A.NavigatingTo: (A.Table, "navigate"),
        A.OpeningABox: (A.Box, "open_box_lid"),
        A.OpeningADrawer: (A.Drawer, "open_drawer"),
    }
    for action, (obj, service) in expected.items():
        best = select_operator(kb, action, obj)
        assert best.exact
        assert best.service_name == service
        assert best.similarity == 1.0


def test_exact_beats_any_similarity(kb: KnowledgeBase) -> None:
    # A generic operator for every fruit is exact for an apple and beats the orange one,
    # although the orange is far more similar to an apple than "fruit" is.
    add_operator(kb, "pickingUpFruit", PICK, A.Fruit)
    assert similarity_value(kb, A.Fruit, A.Apple) < similarity_value(kb, A.Orange, A.Apple)
    ranking = rank_operators(kb, PICK, A.Apple)
    assert ranking[0].operator == A.pickingUpFruit
    assert ranking[0].exact and ranking[0].similarity == 1.0
    assert ranking[1].operator == A.pickingUpOrange and not ranking[1].exact


def test_exact_operators_most_specific_first(kb: KnowledgeBase) -> None:
    add_operator(kb, "pickingUpAnything", PICK, A.Object)
    add_operator(kb, "pickingUpFood", PICK, A.Food)
    add_operator(kb, "pickingUpFruit", PICK, A.Fruit)
    ranking = rank_operators(kb, PICK, A.Apple)
    assert [r.operator for r in ranking[:3]] == [
        A.pickingUpFruit,
        A.pickingUpFood,
        A.pickingUpAnything,
    ]
    assert all(r.exact for r in ranking[:3])
    assert not any(r.exact for r in ranking[3:])


def test_exact_ties_break_by_iri(kb: KnowledgeBase) -> None:
    add_operator(kb, "zz", PICK, A.Fruit)
    add_operator(kb, "aa", PICK, A.Fruit)
    assert [r.operator for r in rank_operators(kb, PICK, A.Apple)[:2]] == [A.aa, A.zz]


def test_similarity_ties_break_by_iri(kb: KnowledgeBase) -> None:
    add_operator(kb, "orangeB", PICK, A.Orange)
    add_operator(kb, "orangeA", PICK, A.Orange)
    ranking = rank_operators(kb, PICK, A.Apple)
    assert [r.operator for r in ranking[:3]] == [A.orangeA, A.orangeB, A.pickingUpOrange]
    assert rank_operators(kb, PICK, A.Apple) == ranking


def test_detected_individual_exact(kb: KnowledgeBase) -> None:
    add_detected(kb, "orange1", A.Orange, (0.08, 0.08, 0.08))
    best = select_operator(kb, PICK, A.orange1)
    assert best.operator == A.pickingUpOrange and best.exact


def test_detected_individual_any_of_its_types_is_exact(kb: KnowledgeBase) -> None:
    add_detected(kb, "thing1", A.Apple, (0.08, 0.08, 0.08))
    kb.add([(A.thing1, RDF.type, A.Cup), (A.thing1, RDF.type, OWL.NamedIndividual)])
    best = select_operator(kb, PICK, A.thing1)
    assert best.operator == A.pickingUpCup and best.exact


def test_detected_apple_uses_its_measured_size(kb: KnowledgeBase) -> None:
    add_detected(kb, "apple1", A.Apple, (0.081, 0.079, 0.08))
    best = select_operator(kb, PICK, A.apple1)
    assert best.operator == A.pickingUpOrange and not best.exact
    # A watermelon-sized apple is handled like a football.
    add_detected(kb, "apple2", A.Apple, (0.20, 0.20, 0.20))
    best = select_operator(kb, PICK, A.apple2)
    assert best.operator == A.pickingUpFootball and not best.exact


def test_operator_added_at_run_time_is_used_at_once(kb: KnowledgeBase) -> None:
    assert select_operator(kb, PICK, A.Apple).operator == A.pickingUpOrange  # warm caches
    add_operator(kb, "pickingUpApple", PICK, A.Apple, "pick_apple")
    best = select_operator(kb, PICK, A.Apple)
    assert best.operator == A.pickingUpApple and best.exact
    assert best.service_name == "pick_apple"
    kb.remove_matching((A.pickingUpApple, None, None))
    assert select_operator(kb, PICK, A.Apple).operator == A.pickingUpOrange


def test_operator_for_a_subaction_counts(kb: KnowledgeBase) -> None:
    kb.add(
        [
            (A.PickingUpGently, RDF.type, OWL.Class),
            (A.PickingUpGently, RDFS.subClassOf, PICK),
        ],
        "tbox",
    )
    add_operator(kb, "pickingUpAppleGently", A.PickingUpGently, A.Apple)
    assert A.pickingUpAppleGently in operators_for(kb, PICK)
    best = select_operator(kb, PICK, A.Apple)
    assert best.operator == A.pickingUpAppleGently
    assert best.action == A.PickingUpGently
    assert operators_for(kb, A.PickingUpGently) == [A.pickingUpAppleGently]


def test_operators_for(kb: KnowledgeBase) -> None:
    assert operators_for(kb, PICK) == sorted(
        [A.pickingUpCup, A.pickingUpFootball, A.pickingUpOrange], key=str
    )
    assert operators_for(kb, A.OpeningABox) == [A.openingBox]
    assert operators_for(kb, A.PuttingSomethingSomewhere) == []


def test_an_individual_not_typed_algorithm_is_not_an_operator(kb: KnowledgeBase) -> None:
    kb.add([(A.fake, A.operatorAction, PICK), (A.fake, A.objectActedOn, A.Apple)])
    assert A.fake not in operators_for(kb, PICK)


def test_tuning_k_keeps_the_order_but_changes_scores(kb: KnowledgeBase) -> None:
    before = rank_operators(kb, PICK, A.Apple)
    kb.remove_matching((A.defaultSimilarityModel, A.sigmoidSlope, None), "tbox")
    kb.add([(A.defaultSimilarityModel, A.sigmoidSlope, Literal(1.0))], "tbox")
    after = rank_operators(kb, PICK, A.Apple)
    assert [r.operator for r in after] == [r.operator for r in before]
    assert after[0].similarity > before[0].similarity


def test_retuning_a_score_changes_the_selection(kb: KnowledgeBase) -> None:
    # With shape and material worth nothing, a cup-sized apple goes by its size alone.
    with kb.transaction("tbox") as batch:
        for feature, prop, value in [
            (A.shapeFeature, A.scoreSame, 0.0),
            (A.shapeFeature, A.scoreDifferent, 0.0),
            (A.materialFeature, A.scoreSame, 0.0),
            (A.materialFeature, A.scoreDifferent, 0.0),
        ]:
            batch.remove(feature, prop, kb.value(feature, prop))
            batch.add(feature, prop, Literal(value, datatype=XSD.double))
    add_detected(kb, "bigapple", A.Apple, (0.06, 0.06, 0.16))  # cup-sized
    assert select_operator(kb, PICK, A.bigapple).operator == A.pickingUpCup


def test_not_found(kb: KnowledgeBase) -> None:
    with pytest.raises(NotFound, match="NoSuchAction"):
        rank_operators(kb, A.NoSuchAction, A.Apple)
    with pytest.raises(NotFound, match="NoSuchObject"):
        rank_operators(kb, PICK, A.NoSuchObject)
    with pytest.raises(NotFound, match=r"no operator for action .*PuttingSomethingSomewhere"):
        select_operator(kb, A.PuttingSomethingSomewhere, A.Apple)
    with pytest.raises(NotFound, match="NoSuchAction"):
        operators_for(kb, A.NoSuchAction)


def test_ranking_1000_operators_is_stable_across_cached_calls(kb: KnowledgeBase) -> None:
    """1,000 operators ranked again from the caches give the same ranking (the speed
    target, < 10 ms, is measured in bench/bench_operators.py, not asserted here)."""
    rnd = random.Random(7)
    shapes = [A.Sphere, A.Cylinder, A.Cuboid, A.Disc]
    materials = [A.Metal, A.Plastic, A.Wood, A.Glass]
    triples = []
    for i in range(1000):
        cls, op = A[f"Thing{i}"], A[f"op{i}"]
        triples += [
            (cls, RDF.type, OWL.Class),
            (cls, RDFS.subClassOf, A.Object),
            (cls, A.shapeOfObject, rnd.choice(shapes)),
            (cls, A.materialOfObject, rnd.choice(materials)),
            (cls, A.typicalLength, Literal(rnd.uniform(0.02, 0.3))),
            (cls, A.typicalWidth, Literal(rnd.uniform(0.02, 0.3))),
            (cls, A.typicalHeight, Literal(rnd.uniform(0.02, 0.3))),
            (op, RDF.type, A.Algorithm),
            (op, A.operatorAction, PICK),
            (op, A.objectActedOn, cls),
            (op, A.serviceName, Literal("pick_top")),
        ]
    kb.add(triples)
    add_detected(kb, "novel", A.Apple, (0.081, 0.079, 0.08))
    first = rank_operators(kb, PICK, A.novel)  # builds the per-generation caches
    assert len(first) == 1003
    assert first[0].operator == A.pickingUpOrange
    for _ in range(3):
        assert rank_operators(kb, PICK, A.novel) == first


def test_ranking_cache_survives_observations_but_not_new_operators(kb) -> None:
    """Regression: every perception write used to drop the ranking's cached class
    features and operator records (a 1,000-operator ranking then took ~250 ms)."""
    from rdflib import RDF, Literal, URIRef

    from artprof_server.namespaces import ARTPROF as A
    from artprof_server.operators import rank_operators
    from artprof_server.operators._kbutil import schema_cache

    kb.mark_volatile([A.positionX, A.length, A.width, A.height])
    apple = URIRef("http://artprof.org/kb/object/apple_1")
    kb.add([(apple, RDF.type, A.Apple)])
    rank_operators(kb, A.PickingUpAnObject, apple)
    cached = schema_cache(kb)
    kb.add([(apple, A.positionX, Literal(0.3)), (apple, A.length, Literal(0.2))])
    assert schema_cache(kb) is cached
    op = URIRef("http://artprof.org/ontology#pickingUpApple")
    kb.add(
        [
            (op, RDF.type, A.Algorithm),
            (op, A.operatorAction, A.PickingUpAnObject),
            (op, A.objectActedOn, A.Apple),
        ]
    )
    assert schema_cache(kb) is not cached
    assert rank_operators(kb, A.PickingUpAnObject, apple)[0].operator == op
