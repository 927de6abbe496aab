"""The shipped ontology files: they load, declare what they use, and say what the paper says."""

from __future__ import annotations

import pytest
from rdflib import OWL, RDF, RDFS, SKOS, BNode, Literal, URIRef
from rdflib.collection import Collection
from rdflib.term import Node

from artprof_ontology import DIRECTORY
from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF

A = ARTPROF
NS = str(ARTPROF)
PROPERTY_TYPES = {OWL.ObjectProperty, OWL.DatatypeProperty, OWL.AnnotationProperty}
EXPECTED_FILES = {
    "artprof.owl",
    "objects.ttl",
    "operators.ttl",
    "tasks.ttl",
    "similarity.ttl",
    "robot.ttl",
}

# docs/contracts.md: names every package relies on, with the kind of property.
CONTRACT_DATATYPE = [
    "trackingId", "detectedLabel", "length", "width", "height", "timestamp",
    "positionX", "positionY", "positionZ", "orientationX", "orientationY", "orientationZ",
    "orientationW", "detectionScore", "frameId", "typicalLength", "typicalWidth",
    "typicalHeight", "serviceName", "serviceReq", "serviceRes", "serviceSrv", "yaw",
    "armReach", "isOpen",
]  # fmt: skip
CONTRACT_OBJECT = [
    "latestDetection", "detectionOf", "shapeOfObject", "materialOfObject",
    "operatorAction", "objectActedOn", "holds", "in", "on",
]  # fmt: skip
CONTRACT_CLASSES = ["Perception", "Shape", "Material", "Algorithm", "Robot", "Object"]

# Table 4 (cm converted to m): class -> (category, shape, material, L, W, H)
TABLE_4 = {
    "Orange": ("Orange", "Sphere", "FruitMaterial", 0.08, 0.08, 0.08),
    "Cup": ("Cup", "Cylinder", "Metal", 0.06, 0.06, 0.15),
    "Football": ("Football", "Sphere", "Leather", 0.20, 0.20, 0.20),
    "Apple": ("Apple", "Sphere", "FruitMaterial", 0.08, 0.08, 0.08),
    "WaterBottle": ("Bottle", "Cylinder", "Plastic", 0.06, 0.06, 0.20),
    "Watermelon": ("Watermelon", "Sphere", "FruitMaterial", 0.20, 0.20, 0.20),
}
SERVICE_NAMES = {
    "pickingUpOrange": "pick_top",
    "pickingUpCup": "pick_side",
    "pickingUpFootball": "pick_wide",
}


def artprof_iris(kb: KnowledgeBase) -> set[URIRef]:
    return {
        n
        for t in kb.triples(None, None, None)
        for n in t
        if isinstance(n, URIRef) and str(n).startswith(NS)
    }


def is_declared_class(kb: KnowledgeBase, node: Node) -> bool:
    return kb.contains(node, RDF.type, OWL.Class)


def restrictions(kb: KnowledgeBase, cls: Node) -> set[tuple[Node, Node, Node]]:
    found = set()
    for sup in kb.objects(cls, RDFS.subClassOf):
        if isinstance(sup, BNode):
            prop = kb.value(sup, OWL.onProperty)
            for kind in (OWL.someValuesFrom, OWL.hasValue, OWL.allValuesFrom):
                value = kb.value(sup, kind)
                if value is not None:
                    found.add((prop, kind, value))
    return found


def test_every_file_is_there_and_the_main_file_is_turtle() -> None:
    names = {p.name for p in DIRECTORY.iterdir() if p.suffix in (".owl", ".ttl")}
    assert names >= EXPECTED_FILES  # other packages may add files (planning.ttl)
    text = (DIRECTORY / "artprof.owl").read_text(encoding="utf-8")
    assert not text.lstrip().startswith("<")
    assert "@prefix artprof: <http://artprof.org/ontology#>" in text


def test_files_load_together(kb: KnowledgeBase) -> None:
    assert len(kb) > 900
    assert kb.contains(URIRef("http://artprof.org/ontology"), RDF.type, OWL.Ontology)


@pytest.mark.parametrize("name", sorted(EXPECTED_FILES))
def test_each_file_loads_on_its_own(name: str) -> None:
    kb = KnowledgeBase()
    assert kb.load_file(DIRECTORY / name).added > 0


def test_every_artprof_iri_is_declared_with_a_type(kb: KnowledgeBase) -> None:
    undeclared = sorted(str(n) for n in artprof_iris(kb) if kb.value(n, RDF.type) is None)
    assert undeclared == []


def test_every_predicate_is_a_declared_property(kb: KnowledgeBase) -> None:
    predicates = {p for _, p, _ in kb.triples(None, None, None) if str(p).startswith(NS)}
    for prop in (A.objectActedOn, A.subActionSequence, A.sigmoidSlope):
        assert prop in predicates
    bad = sorted(str(p) for p in predicates if not PROPERTY_TYPES & set(kb.direct_types(p)))
    assert bad == []


def test_everything_used_as_a_class_is_a_declared_class(kb: KnowledgeBase) -> None:
    used: set[Node] = set()
    for s, _, o in kb.triples(None, RDFS.subClassOf, None):
        used |= {s, o}
    for prop in (OWL.someValuesFrom, OWL.allValuesFrom, RDFS.domain, RDFS.range):
        used |= {o for _, _, o in kb.triples(None, prop, None)}
    for _, _, o in kb.triples(None, RDF.type, None):
        used.add(o)
    for prop in (A.operatorAction, A.objectActedOn, A.categoryOfObject, A.openingAction):
        used |= {o for _, _, o in kb.triples(None, prop, None)}
    for cls in kb.triples(None, A.subActionSequence, None):
        used |= set(Collection(kb.store.union(), cls[2]))
    artprof_used = sorted(str(n) for n in used if str(n).startswith(NS))
    assert artprof_used, "nothing found"
    assert [n for n in artprof_used if not is_declared_class(kb, URIRef(n))] == []


def test_every_class_and_property_has_a_label(kb: KnowledgeBase) -> None:
    declared = {s for s, _, _ in kb.triples(None, RDF.type, OWL.Class) if str(s).startswith(NS)}
    for kind in PROPERTY_TYPES:
        declared |= {s for s, _, _ in kb.triples(None, RDF.type, kind) if str(s).startswith(NS)}
    assert [str(n) for n in declared if kb.value(n, RDFS.label) is None] == []
    props = {
        s
        for kind in PROPERTY_TYPES
        for s, _, _ in kb.triples(None, RDF.type, kind)
        if str(s).startswith(NS)
    }
    assert [str(p) for p in props if kb.value(p, RDFS.comment) is None] == []


def test_contract_vocabulary(kb: KnowledgeBase) -> None:
    for name in CONTRACT_DATATYPE:
        assert kb.contains(A[name], RDF.type, OWL.DatatypeProperty), name
    for name in CONTRACT_OBJECT:
        assert kb.contains(A[name], RDF.type, OWL.ObjectProperty), name
    for name in CONTRACT_CLASSES:
        assert is_declared_class(kb, A[name]), name


def test_fig2_tbox(kb: KnowledgeBase) -> None:
    for name in ("Object", "State", "Map", "Time", "Math", "User"):
        assert kb.is_subclass_of(A[name], A.Environment), name
    assert kb.is_subclass_of(A.Algorithm, A.Math)
    assert kb.is_subclass_of(A.Perception, A.Time)
    assert kb.is_subclass_of(A.Location, A.Place)
    for name in ("Environment", "Task", "Robot", "Capability", "Component"):
        assert is_declared_class(kb, A[name])
    assert set(kb.individuals_of(A.RobotStatus)) >= {A.Working, A.Shutdown, A.Charging}
    assert set(kb.individuals_of(A.RobotType)) >= {A.IndustrialRobot, A.ServiceRobot}


def test_action_properties_are_pre_and_post_actors(kb: KnowledgeBase) -> None:
    pre = kb.subproperties_of(A.preActors)
    post = kb.subproperties_of(A.postActors)
    assert {A.objectActedOn, A.performedBy, A.fromLocation, A.fromState} <= pre
    assert {A.outputs, A.toLocation, A.toState} <= post
    assert not pre & post


def test_fruit_material_is_not_the_fruit_class(kb: KnowledgeBase) -> None:
    assert kb.contains(A.FruitMaterial, RDF.type, A.Material)
    assert kb.value(A.FruitMaterial, RDFS.label) == Literal("fruit")
    assert is_declared_class(kb, A.Fruit)
    assert not kb.contains(A.Fruit, RDF.type, A.Material)
    shapes = set(kb.individuals_of(A.Shape))
    assert {A.Sphere, A.Cylinder, A.Cuboid} <= shapes
    materials = set(kb.individuals_of(A.Material))
    assert {A.Metal, A.Leather, A.Plastic, A.Glass, A.Wood, A.Ceramic, A.Cardboard} <= materials


def test_object_hierarchy(kb: KnowledgeBase) -> None:
    for sub, sup in [
        ("Apple", "Fruit"), ("Orange", "Fruit"), ("Banana", "Fruit"), ("Watermelon", "Fruit"),
        ("Fruit", "Food"), ("Food", "Object"), ("Box", "Container"), ("Drawer", "Container"),
        ("WaterBottle", "Bottle"), ("MilkBottle", "Bottle"), ("Football", "Ball"),
        ("Table", "Furniture"), ("Cabinet", "Furniture"), ("Cup", "Object"),
        ("Plate", "Object"), ("Plate", "Place"),
    ]:  # fmt: skip
        assert kb.is_subclass_of(A[sub], A[sup]), (sub, sup)


@pytest.mark.parametrize("name", sorted(TABLE_4))
def test_table_4_features(kb: KnowledgeBase, name: str) -> None:
    category, shape, material, length, width, height = TABLE_4[name]
    cls = A[name]
    assert kb.value(cls, A.shapeOfObject) == A[shape]
    assert kb.value(cls, A.materialOfObject) == A[material]
    assert (kb.value(cls, A.categoryOfObject) or cls) == A[category]
    for prop, expected in [
        (A.typicalLength, length), (A.typicalWidth, width), (A.typicalHeight, height)
    ]:  # fmt: skip
        value = kb.value(cls, prop)
        assert isinstance(value, Literal)
        assert value.toPython() == pytest.approx(expected)


def test_detector_labels(kb: KnowledgeBase) -> None:
    def classes_named(text: str) -> set[Node]:
        return {
            s
            for prop in (RDFS.label, SKOS.altLabel)
            for s, _, o in kb.triples(None, prop, None)
            if str(o).lower() == text and is_declared_class(kb, s)
        }

    for text, cls in [
        ("water bottle", A.WaterBottle), ("waterbottle", A.WaterBottle),
        ("bottle of water", A.WaterBottle), ("sports ball", A.Ball),
        ("dining table", A.Table), ("apple", A.Apple), ("cup", A.Cup),
        ("football", A.Football), ("watermelon", A.Watermelon),
    ]:  # fmt: skip
        assert classes_named(text) == {cls}, text


def test_object_class_labels_are_unambiguous(kb: KnowledgeBase) -> None:
    owners: dict[str, set[Node]] = {}
    for cls in kb.subclasses_of(A.Object):
        for prop in (RDFS.label, SKOS.altLabel):
            for label in kb.objects(cls, prop):
                owners.setdefault(str(label).lower(), set()).add(cls)
    assert {k: v for k, v in owners.items() if len(v) > 1} == {}


def test_operators(kb: KnowledgeBase) -> None:
    picks = {
        op
        for op in kb.individuals_of(A.Algorithm)
        if kb.contains(op, A.operatorAction, A.PickingUpAnObject)
    }
    assert picks == {A[name] for name in SERVICE_NAMES}
    for name, service in SERVICE_NAMES.items():
        assert kb.value(A[name], A.serviceName) == Literal(service)
        for prop in (A.serviceReq, A.serviceRes, A.serviceSrv):
            assert isinstance(kb.value(A[name], prop), Literal)
    acted_on = {kb.value(op, A.objectActedOn) for op in kb.individuals_of(A.Algorithm)}
    assert not {A.Apple, A.WaterBottle, A.Watermelon} & acted_on
    services = {
        str(kb.value(op, A.operatorAction)).removeprefix(NS): (
            str(kb.value(op, A.objectActedOn)).removeprefix(NS),
            str(kb.value(op, A.serviceName)),
        )
        for op in kb.individuals_of(A.Algorithm)
        if not kb.contains(op, A.operatorAction, A.PickingUpAnObject)
    }
    assert services == {
        "PuttingDownAnObject": ("Object", "put_down"),
        "NavigatingTo": ("Object", "navigate"),
        "OpeningABox": ("Box", "open_box_lid"),
        "OpeningADrawer": ("Drawer", "open_drawer"),
        "ClosingADrawer": ("Drawer", "close_drawer"),
    }


def test_tasks_of_section_5_1(kb: KnowledgeBase) -> None:
    some = OWL.someValuesFrom
    assert kb.is_subclass_of(A.TakeAnAppleToPlate, A.PuttingSomethingSomewhere)
    assert kb.is_subclass_of(A.PuttingSomethingSomewhere, A.Action)
    assert restrictions(kb, A.TakeAnAppleToPlate) == {
        (A.objectActedOn, some, A.Apple),
        (A.toLocation, some, A.Plate),
    }
    assert restrictions(kb, A.PuttingSomethingSomewhere) == {
        (A.subAction, some, A.PickingUpAnObject),
        (A.subAction, some, A.PuttingDownAnObject),
    }
    assert restrictions(kb, A.PickingUpAnObject) == {(A.objectActedOn, some, A.Object)}
    assert restrictions(kb, A.PuttingDownAnObject) == {
        (A.objectActedOn, some, A.Object),
        (A.toLocation, some, A.Place),
    }
    for name in ("PickingUpAnObject", "PuttingDownAnObject", "NavigatingTo", "OpeningABox",
                 "OpeningADrawer"):  # fmt: skip
        assert kb.is_subclass_of(A[name], A.PrimitiveAction), name
        assert kb.is_subclass_of(A[name], A.Action), name
    assert kb.is_subclass_of(A.Action, A.Task)


def test_sub_action_order_is_data(kb: KnowledgeBase) -> None:
    head = kb.value(A.PuttingSomethingSomewhere, A.subActionSequence)
    assert head is not None
    assert list(Collection(kb.store.union(), head)) == [
        A.PickingUpAnObject,
        A.PuttingDownAnObject,
    ]
    assert kb.value(A.TakeAnAppleToPlate, A.subActionSequence) is None  # inherited


def test_containers_name_their_opening_action(kb: KnowledgeBase) -> None:
    assert kb.value(A.Box, A.openingAction) == A.OpeningABox
    assert kb.value(A.Drawer, A.openingAction) == A.OpeningADrawer
    assert kb.is_subclass_of(A.OpeningABox, A.OpeningAContainer)
    assert kb.is_subclass_of(A.OpeningADrawer, A.OpeningAContainer)
