"""The similarity model of §4.3 over the real ontology (Tables 1-4 of the paper)."""

from __future__ import annotations

import math

import pytest
from rdflib import OWL, RDF, RDFS, XSD, Literal

from artprof_server.errors import InvalidInput, NotFound
from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF as A
from artprof_server.operators import (
    load_model,
    object_features,
    similarity,
    similarity_value,
)
from artprof_server.operators.similarity import SizeFeature, TargetScorer, similarity_of_features

# Table 3 of the paper (printed to 2 decimals), reproduced from the Table 4 features.
TABLE_3 = [
    ("Apple", "Orange", 0.95),
    ("Apple", "WaterBottle", 0.14),
    ("Orange", "WaterBottle", 0.14),
]
DIAGONAL = 1.0 / (1.0 + math.exp(-0.3 * 20))  # Sig(0.3 * 20) = 0.9975


def sig(x: float, k: float = 0.3) -> float:
    return 1.0 / (1.0 + math.exp(-k * x))


def scores(kb: KnowledgeBase, a: str, b: str) -> dict[str, float]:
    return {f.name: f.score for f in similarity(kb, A[a], A[b]).features}


def add_detected(
    kb: KnowledgeBase, name: str, cls: str, size: tuple[float, float, float] | None
) -> None:
    triples = [(A[name], RDF.type, A[cls]), (A[name], A.trackingId, Literal(name))]
    if size is not None:
        for prop, value in zip((A.length, A.width, A.height), size, strict=True):
            triples.append((A[name], prop, Literal(value, datatype=XSD.double)))
    kb.add(triples)


def replace_value(kb: KnowledgeBase, s, p, value: float) -> None:
    with kb.transaction("tbox") as batch:
        for old in kb.objects(s, p):
            batch.remove(s, p, old)
        batch.add(s, p, Literal(value, datatype=XSD.double))


@pytest.mark.parametrize(("a", "b", "expected"), TABLE_3)
def test_table_3(kb: KnowledgeBase, a: str, b: str, expected: float) -> None:
    assert round(similarity_value(kb, A[a], A[b]), 2) == expected
    assert round(similarity_value(kb, A[b], A[a]), 2) == expected


@pytest.mark.parametrize(
    "name", ["Apple", "Orange", "WaterBottle", "Cup", "Football", "Watermelon"]
)
def test_table_3_diagonal(kb: KnowledgeBase, name: str) -> None:
    explanation = similarity(kb, A[name], A[name])
    assert explanation.sum == 20
    assert explanation.similarity == pytest.approx(DIAGONAL)
    assert round(explanation.similarity, 2) == 1.0


def test_apple_orange_explained(kb: KnowledgeBase) -> None:
    explanation = similarity(kb, A.Apple, A.Orange)
    assert explanation.k == pytest.approx(0.3)
    assert explanation.sum == 10
    assert explanation.similarity == pytest.approx(0.9526, abs=1e-4)
    assert [f.name for f in explanation.features] == [
        "category", "shape", "material", "volume", "length", "width", "height",
    ]  # fmt: skip
    category = explanation.features[0]
    assert (category.value_a, category.value_b, category.score) == (A.Apple, A.Orange, 0)
    volume = explanation.features[3]
    assert volume.value_a == pytest.approx(512e-6)
    assert volume.deviation == 0


def test_apple_water_bottle_explained(kb: KnowledgeBase) -> None:
    explanation = similarity(kb, A.Apple, A.WaterBottle)
    by_name = {f.name: f for f in explanation.features}
    assert by_name["category"].value_b == A.Bottle  # Table 4: category Bottle
    assert [by_name[n].score for n in ("category", "shape", "material")] == [0, -4, -1]
    assert by_name["volume"].deviation == pytest.approx(20.8)  # 208 cm3 in 10 cm3 units
    assert by_name["length"].deviation == pytest.approx(1.0)
    assert by_name["width"].deviation == pytest.approx(2.0)
    assert by_name["height"].deviation == pytest.approx(12.0)
    assert [by_name[n].score for n in ("volume", "length", "width", "height")] == [-1, 1, 0, -1]
    assert explanation.sum == -6
    assert explanation.similarity == pytest.approx(0.1419, abs=1e-4)


def test_similarity_is_symmetric(kb: KnowledgeBase) -> None:
    names = ["Apple", "Orange", "Cup", "Football", "WaterBottle", "Watermelon", "Box", "Plate"]
    for a in names:
        for b in names:
            assert similarity_value(kb, A[a], A[b]) == similarity_value(kb, A[b], A[a])


def test_category_of_a_class_defaults_to_the_class(kb: KnowledgeBase) -> None:
    assert scores(kb, "WaterBottle", "MilkBottle")["category"] == 10  # both Bottle
    assert scores(kb, "Apple", "Orange")["category"] == 0


def test_features_are_inherited_from_superclasses(kb: KnowledgeBase) -> None:
    kb.add([(A.Kiwi, RDF.type, OWL.Class), (A.Kiwi, RDFS.subClassOf, A.Fruit)], graph="tbox")
    features = object_features(kb, A.Kiwi)
    model = load_model(kb)
    values = dict(zip([f.name for f in model.features], features.values, strict=True))
    assert values["material"] == A.FruitMaterial  # from Fruit
    assert values["shape"] is None  # Fruit has none: unknown
    assert values["category"] == A.Kiwi
    assert values["volume"] is None


def test_unknown_features_score_zero(kb: KnowledgeBase) -> None:
    kb.add([(A.Thing1, RDF.type, OWL.Class), (A.Thing1, RDFS.subClassOf, A.Object)], "tbox")
    explanation = similarity(kb, A.Thing1, A.Apple)
    by_name = {f.name: f for f in explanation.features}
    assert by_name["category"].score == 0  # Thing1 vs Apple: different
    for name in ("shape", "material", "volume", "length", "width", "height"):
        assert by_name[name].score == 0, name
        assert by_name[name].value_a is None
    assert by_name["volume"].deviation is None
    assert explanation.similarity == 0.5


def test_a_partial_size_makes_only_the_dependent_features_unknown(kb: KnowledgeBase) -> None:
    kb.add(
        [
            (A.Stick, RDF.type, OWL.Class),
            (A.Stick, RDFS.subClassOf, A.Object),
            (A.Stick, A.typicalLength, Literal(0.08, datatype=XSD.double)),
        ],
        "tbox",
    )
    by_name = {f.name: f for f in similarity(kb, A.Stick, A.Apple).features}
    assert by_name["length"].score == 1
    assert by_name["volume"].value_a is None and by_name["volume"].score == 0
    assert by_name["width"].score == 0 and by_name["height"].score == 0


def test_an_individual_uses_its_measured_size(kb: KnowledgeBase) -> None:
    add_detected(kb, "apple1", "Apple", (0.20, 0.20, 0.20))
    explanation = similarity(kb, A.apple1, A.Watermelon)
    by_name = {f.name: f for f in explanation.features}
    assert by_name["volume"].value_a == pytest.approx(0.008)
    assert by_name["category"].value_a == A.Apple  # its most specific class
    assert by_name["material"].value_a == A.FruitMaterial  # from its class
    assert explanation.sum == 0 + 4 + 1 + 5


def test_a_measured_dimension_overrides_only_itself(kb: KnowledgeBase) -> None:
    kb.add([(A.apple2, RDF.type, A.Apple), (A.apple2, A.height, Literal(0.10))])
    by_name = {f.name: f for f in similarity(kb, A.apple2, A.Apple).features}
    assert by_name["height"].deviation == pytest.approx(2.0)
    assert by_name["length"].deviation == 0
    assert by_name["volume"].deviation == pytest.approx(12.8)  # 640 - 512 cm3


def test_an_individual_without_a_size_takes_its_class_size(kb: KnowledgeBase) -> None:
    add_detected(kb, "orange1", "Orange", None)
    assert similarity(kb, A.orange1, A.Apple).sum == 10


def test_individual_features_override_the_class(kb: KnowledgeBase) -> None:
    add_detected(kb, "cup1", "Cup", None)
    kb.add([(A.cup1, A.materialOfObject, A.Plastic)])
    by_name = {f.name: f for f in similarity(kb, A.cup1, A.WaterBottle).features}
    assert by_name["material"].score == 1


def test_an_untyped_individual_has_unknown_features(kb: KnowledgeBase) -> None:
    kb.add([(A.blob, A.trackingId, Literal("7"))])
    explanation = similarity(kb, A.blob, A.Apple)
    assert explanation.sum == 0
    assert explanation.features[0].value_a is None


def test_tuning_k_in_the_kb_changes_the_result(kb: KnowledgeBase) -> None:
    before = similarity_value(kb, A.Apple, A.Orange)
    replace_value(kb, A.defaultSimilarityModel, A.sigmoidSlope, 0.1)
    after = similarity(kb, A.Apple, A.Orange)
    assert after.k == pytest.approx(0.1)
    assert after.similarity == pytest.approx(sig(10, 0.1))
    assert after.similarity < before


def test_tuning_a_table_1_score_in_the_kb(kb: KnowledgeBase) -> None:
    replace_value(kb, A.shapeFeature, A.scoreSame, 0.0)
    assert similarity(kb, A.Apple, A.Orange).sum == 6


def test_tuning_a_table_2_band_in_the_kb(kb: KnowledgeBase) -> None:
    replace_value(kb, A.widthBand2, A.bandScore, 5.0)  # 1d < |x| <= 2d
    assert scores(kb, "Apple", "WaterBottle")["width"] == 5


def test_band_edges(kb: KnowledgeBase) -> None:
    model = load_model(kb)
    width = next(f for f in model.features if isinstance(f, SizeFeature) and f.name == "width")
    assert [b.upper for b in width.bands] == [1, 2, 3, 5, None]
    assert [b.score for b in width.bands] == [2, 0, -1, -2, -2]
    expected = {0.0: 2, 1.0: 2, 1.5: 0, 2.0: 0, 2.5: -1, 3.0: -1, 4.0: -2, 5.0: -2, 5.01: -2}
    for units, score in expected.items():
        assert width.band_score(units) == score, units
    # Float round-off just above an edge stays in the band below it ...
    assert width.band_score(width.deviation(0.0, 0.02 + 1e-12)) == 0
    assert width.deviation(0.1, 0.12) == 2.0  # 0.12 - 0.1 = 0.019999999999999997
    assert width.deviation(0.07, 0.05) == 2.0  # 0.020000000000000004
    assert width.band_score(width.deviation(0.07, 0.05)) == 0
    # ... but a real excess does not.
    assert width.band_score(width.deviation(0.0, 0.0201)) == -1


def test_band_edges_with_measured_sizes(kb: KnowledgeBase) -> None:
    # 0.08 + 0.02 = 0.1 exactly 2 width units from the apple's 8 cm; 0.07 + 0.03 differs
    # from 0.1 in floating point, still 2 units.
    for name, width in (("a", 0.1), ("b", 0.07 + 0.03), ("c", 0.06 - 0.0000000001)):
        kb.add([(A[name], RDF.type, A.Apple), (A[name], A.width, Literal(width))])
        assert scores(kb, name, "Apple")["width"] == 0, name


def test_the_fast_scorer_matches_the_explanation(kb: KnowledgeBase) -> None:
    model = load_model(kb)
    names = ["Apple", "Orange", "Cup", "Football", "WaterBottle", "Watermelon", "Box",
             "Plate", "Banana", "Table", "Drawer", "MilkBottle"]  # fmt: skip
    for index, width in enumerate([0.06, 0.07, 0.1, 0.07 + 0.03, 0.2, 0.3]):
        kb.add([(A[f"o{index}"], RDF.type, A.Apple), (A[f"o{index}"], A.width, Literal(width))])
        names.append(f"o{index}")
    for a in names:
        scorer = TargetScorer(model, object_features(kb, A[a]))
        for b in names:
            expected = similarity(kb, A[b], A[a]).similarity
            assert scorer(object_features(kb, A[b]).keys) == pytest.approx(expected, abs=1e-15)
            assert similarity_of_features(
                model, object_features(kb, A[b]), object_features(kb, A[a])
            ) == pytest.approx(expected, abs=1e-15)


def test_unknown_objects_raise_not_found(kb: KnowledgeBase) -> None:
    with pytest.raises(NotFound, match="Nonexistent"):
        similarity(kb, A.Nonexistent, A.Apple)
    with pytest.raises(NotFound, match="Nonexistent"):
        similarity_value(kb, A.Apple, A.Nonexistent)


def test_missing_model_is_invalid_input() -> None:
    empty = KnowledgeBase()
    empty.add([(A.Apple, RDF.type, A.Fruit)])
    with pytest.raises(InvalidInput, match=r"similarity\.ttl"):
        similarity(empty, A.Apple, A.Apple)


@pytest.mark.parametrize(
    ("subject", "prop", "value", "message"),
    [
        ("defaultSimilarityModel", "sigmoidSlope", Literal("steep"), "not a number"),
        ("defaultSimilarityModel", "sigmoidSlope", Literal(0.5), "2 values"),
        ("shapeFeature", "scoreSame", Literal(3.0), "2 values"),
        ("volumeFeature", "featureUnit", Literal(1.0), "2 values"),
        ("volumeFeature", "hasBand", A.extraOpenBand, "one open band"),
    ],
)
def test_broken_model_data_is_invalid_input(
    kb: KnowledgeBase, subject: str, prop: str, value, message: str
) -> None:
    if prop == "sigmoidSlope" and message == "not a number":
        kb.remove([(A[subject], A[prop], kb.value(A[subject], A[prop]))])
    if value == A.extraOpenBand:
        kb.add([(A.extraOpenBand, RDF.type, A.ScoreBand), (A.extraOpenBand, A.bandScore,
                 Literal(0.0))])  # fmt: skip
    kb.add([(A[subject], A[prop], value)])
    with pytest.raises(InvalidInput, match=message):
        similarity(kb, A.Apple, A.Orange)


def test_a_removed_parameter_is_named(kb: KnowledgeBase) -> None:
    kb.remove_matching((A.materialFeature, A.scoreDifferent, None))
    with pytest.raises(InvalidInput, match="scoreDifferent"):
        similarity(kb, A.Apple, A.Orange)
