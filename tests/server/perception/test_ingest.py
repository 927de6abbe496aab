"""Ingest: label → class, association, tracking ids, bounded history, atomicity."""

from __future__ import annotations

import pytest
from perception_support import detection, message
from rdflib import RDF, RDFS, SKOS, Literal, URIRef

from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF as A
from artprof_server.perception import Perception
from artprof_server.perception import vocabulary as v
from artprof_server.perception.messages import MAX_DETECTIONS_PER_MESSAGE

XSD_DOUBLE = URIRef("http://www.w3.org/2001/XMLSchema#double")


def perceptions_of(kb: KnowledgeBase, obj: URIRef) -> list:
    return kb.subjects(v.DETECTION_OF, obj)


def number(kb: KnowledgeBase, s, p) -> float:
    node = kb.value(s, p)
    assert isinstance(node, Literal) and node.datatype == XSD_DOUBLE, node
    return float(node.value)


@pytest.mark.parametrize("label", ["apple", "Apple", "APPLE", " apple ", "apples"])
def test_labels_match_local_name_label_and_alt_label(perception: Perception, label: str) -> None:
    assert perception.lookup_class(label) == A.Apple


@pytest.mark.parametrize("label", ["water bottle", "water_bottle", "WaterBottle", "Water-Bottle"])
def test_labels_ignore_case_spaces_and_underscores(perception: Perception, label: str) -> None:
    assert perception.lookup_class(label) == A.WaterBottle


def test_a_new_object_gets_class_size_label_and_a_perception(
    kb: KnowledgeBase, perception: Perception
) -> None:
    result = perception.ingest(
        message(
            [detection("apple", 0.4, -0.1, 0.8, size=(0.08, 0.07, 0.06), score=0.93)], 1700000000.5
        )
    )
    [out] = result.objects
    assert out.status == "new" and out.cls == A.Apple and not out.unknown_label
    assert str(out.object).startswith("http://artprof.org/kb/object/Apple_")
    obj = out.object
    assert kb.contains(obj, RDF.type, A.Apple)
    assert (number(kb, obj, v.LENGTH), number(kb, obj, v.WIDTH), number(kb, obj, v.HEIGHT)) == (
        0.08,
        0.07,
        0.06,
    )
    assert str(kb.value(obj, v.DETECTED_LABEL)) == "apple"
    # shape and material stay on the class
    assert kb.value(obj, A.shapeOfObject) is None and kb.value(obj, A.materialOfObject) is None
    d = kb.value(obj, v.LATEST_DETECTION)
    assert d == out.perception and str(d).startswith("http://artprof.org/kb/perception/")
    assert kb.contains(d, RDF.type, A.Perception)
    assert kb.value(d, v.DETECTION_OF) == obj
    assert number(kb, d, v.TIMESTAMP) == 1700000000.5
    assert [number(kb, d, p) for p in v.POSE_PREDICATES] == [0.4, -0.1, 0.8, 0.0, 0.0, 0.0, 1.0]
    assert number(kb, d, v.DETECTION_SCORE) == 0.93
    assert str(kb.value(d, v.FRAME_ID)) == "map"
    assert result.perceptions == 1


def test_best_scoring_hypothesis_is_taken(perception: Perception) -> None:
    det = detection("banana", score=0.3)
    det["results"].append({"hypothesis": {"class_id": "apple", "score": 0.8}})
    [out] = perception.ingest(message([det])).objects
    assert out.cls == A.Apple and out.label == "apple"


def test_unknown_label_is_kept_and_reported(kb: KnowledgeBase, perception: Perception) -> None:
    [out] = perception.ingest(message([detection("flux capacitor", 1.0)])).objects
    assert out.unknown_label and out.cls == A.Object and out.status == "new"
    assert kb.contains(out.object, RDF.type, A.Object)
    assert str(kb.value(out.object, v.DETECTED_LABEL)) == "flux capacitor"
    # seen again nearby: the same unknown object; a different unknown label is another one
    again = perception.ingest(message([detection("flux capacitor", 1.01)], 1001)).objects[0]
    other = perception.ingest(message([detection("spoon", 1.0)], 1002)).objects[0]
    assert again.object == out.object and again.status == "updated"
    assert other.object != out.object


def test_fifty_sightings_of_an_untracked_moving_apple_are_one_object(
    kb: KnowledgeBase, make_perception
) -> None:
    perception = make_perception(detection_history=50, association_radius=0.15)
    objects = set()
    last = None
    for i in range(50):
        # drifts 5 mm per frame: 25 cm in all, far beyond the radius from the start
        result = perception.ingest(message([detection("apple", 0.005 * i, 0.0, 0.8)], 1000 + i))
        objects.add(result.objects[0].object)
        last = result.objects[0].perception
    [apple] = objects
    assert len(kb.individuals_of(A.Apple)) == 1
    assert len(perceptions_of(kb, apple)) == 50
    assert kb.value(apple, v.LATEST_DETECTION) == last
    assert number(kb, last, v.POSITION_X) == pytest.approx(0.245)


def test_two_apples_in_one_message_stay_two_even_close(kb: KnowledgeBase, perception) -> None:
    first = perception.ingest(message([detection("apple", 0.0), detection("apple", 1.0)]))
    assert [o.status for o in first.objects] == ["new", "new"]
    close = perception.ingest(message([detection("apple", 2.0), detection("apple", 2.05)], 1001))
    assert len({o.object for o in close.objects}) == 2
    # next frame: each is associated with its own object
    again = perception.ingest(
        message([detection("apple", 1.01), detection("apple", 0.01)], 1002)
    ).objects
    assert [o.object for o in again] == [first.objects[1].object, first.objects[0].object]
    assert all(o.status == "updated" for o in again)
    assert len(kb.individuals_of(A.Apple)) == 4


def test_association_needs_same_class_and_radius(perception: Perception) -> None:
    apple = perception.ingest(message([detection("apple", 0.0)])).objects[0].object
    orange = perception.ingest(message([detection("orange", 0.01)], 1001)).objects[0]
    far = perception.ingest(message([detection("apple", 0.5)], 1002)).objects[0]
    assert orange.status == "new" and far.status == "new" and far.object != apple


def test_tracking_ids_decide_identity(kb: KnowledgeBase, perception: Perception) -> None:
    a = perception.ingest(message([detection("apple", 0.0, tracking_id="apple_1")])).objects[0]
    assert a.object == URIRef("http://artprof.org/kb/object/apple_1")
    assert str(kb.value(a.object, v.TRACKING_ID)) == "apple_1"
    # far away but the same id: the same object; close but another id: another object
    moved = perception.ingest(
        message([detection("apple", 3.0, tracking_id="apple_1")], 1001)
    ).objects[0]
    other = perception.ingest(
        message([detection("apple", 3.0, tracking_id="apple 2/x")], 1002)
    ).objects[0]
    assert moved.object == a.object and moved.status == "updated"
    assert other.object == URIRef("http://artprof.org/kb/object/apple_2_x")
    # a sanitised id that collides gets its own IRI
    clash = perception.ingest(
        message([detection("apple", 9.0, tracking_id="apple_2/x")], 1003)
    ).objects[0]
    assert clash.object not in (other.object, a.object) and clash.status == "new"


def test_history_is_bounded_and_leaves_no_orphans(kb: KnowledgeBase, make_perception) -> None:
    perception = make_perception(detection_history=5)
    before = len(kb)
    seen = []
    for i in range(20):
        out = perception.ingest(message([detection("apple", 0.001 * i)], 1000 + i)).objects[0]
        seen.append(out.perception)
    apple = out.object
    kept = perceptions_of(kb, apple)
    assert sorted(kept, key=str) == sorted(seen[-5:], key=str)
    for gone in seen[:-5]:
        assert kb.triples(gone, None, None) == [] and kb.triples(None, None, gone) == []
    assert len(kb.individuals_of(A.Perception)) == 5
    # object triples: type, label, size x3, latest; 12 per perception
    assert len(kb) - before == 6 + 5 * 12
    assert kb.value(apple, v.LATEST_DETECTION) == seen[-1]


def test_a_late_older_sighting_does_not_move_latest_back(kb: KnowledgeBase, perception) -> None:
    first = perception.ingest(message([detection("apple", 0.0, size=(0.1, 0.1, 0.1))], 2000))
    apple, newest = first.objects[0].object, first.objects[0].perception
    late = perception.ingest(message([detection("apple", 0.01, size=(0.2, 0.2, 0.2))], 1990))
    assert late.objects[0].object == apple and late.objects[0].status == "updated"
    assert kb.value(apple, v.LATEST_DETECTION) == newest
    assert number(kb, apple, v.LENGTH) == 0.1
    assert len(perceptions_of(kb, apple)) == 2


def test_newer_sighting_replaces_size(kb: KnowledgeBase, perception: Perception) -> None:
    apple = perception.ingest(message([detection("apple", size=(0.1, 0.1, 0.1))])).objects[0].object
    perception.ingest(message([detection("apple", 0.01, size=(0.09, 0.08, 0.07))], 1001))
    assert kb.objects(apple, v.LENGTH) == [v.double(0.09)]
    assert kb.objects(apple, v.HEIGHT) == [v.double(0.07)]
    assert len(kb.objects(apple, v.LATEST_DETECTION)) == 1


def test_one_message_is_one_atomic_write(kb: KnowledgeBase, perception: Perception) -> None:
    writes = []
    kb.add_listener(writes.append)
    perception.ingest(message([detection("apple", float(i)) for i in range(10)]))
    assert len(writes) == 1 and writes[0].added == 10 * 18


def test_a_retracted_object_is_not_resurrected(kb: KnowledgeBase, perception: Perception) -> None:
    apple = perception.ingest(message([detection("apple", 0.0)])).objects[0].object
    kb.remove_matching((apple, None, None))
    again = perception.ingest(message([detection("apple", 0.01)], 1001)).objects[0]
    assert again.status == "new" and again.object != apple
    assert kb.triples(apple, None, None) == []


def test_a_retracted_tracked_object_gets_a_fresh_start(kb: KnowledgeBase, perception) -> None:
    a = perception.ingest(message([detection("apple", tracking_id="t1")])).objects[0].object
    kb.remove_matching((a, None, None))
    b = perception.ingest(message([detection("apple", tracking_id="t1")], 1001)).objects[0]
    assert b.status == "new"
    assert kb.contains(b.object, RDF.type, A.Apple)


def test_a_new_label_in_the_ontology_is_picked_up(kb: KnowledgeBase, perception) -> None:
    assert perception.ingest(message([detection("pomme")])).objects[0].unknown_label
    kb.add([(A.Apple, SKOS.altLabel, Literal("pomme", lang="fr"))], graph="tbox")
    out = perception.ingest(message([detection("pomme", 5.0)], 1001)).objects[0]
    assert out.cls == A.Apple and not out.unknown_label
    kb.add([(A.Kiwi, RDFS.subClassOf, A.Fruit), (A.Kiwi, RDFS.label, Literal("kiwi"))], "tbox")
    assert perception.lookup_class("kiwi") == A.Kiwi


def test_tracked_object_is_retyped_when_the_detector_changes_its_mind(kb, perception) -> None:
    a = perception.ingest(message([detection("orange", tracking_id="7")])).objects[0].object
    out = perception.ingest(message([detection("apple", tracking_id="7")], 1001)).objects[0]
    assert out.object == a and out.cls == A.Apple
    assert kb.direct_types(a) == [A.Apple]


def test_indexes_are_rebuilt_from_an_existing_abox(kb: KnowledgeBase, make_perception) -> None:
    first = make_perception()
    apple = first.ingest(message([detection("apple", 0.5, tracking_id="")])).objects[0].object
    tracked = first.ingest(message([detection("cup", 2.0, tracking_id="c9")], 1001)).objects[0]
    second = make_perception()  # e.g. after a restart over a persisted ABox
    out = second.ingest(
        message([detection("apple", 0.51), detection("cup", 7.0, tracking_id="c9")], 1002)
    ).objects
    assert [o.object for o in out] == [apple, tracked.object]
    assert all(o.status == "updated" for o in out)
    # the new sighting did not reuse an existing perception IRI
    assert len(kb.individuals_of(A.Perception)) == 4
    assert len(kb.triples(out[0].perception, None, None)) == 12


def test_per_detection_header_overrides_stamp_and_frame(kb: KnowledgeBase, perception) -> None:
    det = detection("apple")
    det["header"] = {"stamp": {"sec": 42, "nanosec": 250000000}, "frame_id": "camera"}
    d = perception.ingest(message([det], 1000)).objects[0].perception
    assert number(kb, d, v.TIMESTAMP) == 42.25 and str(kb.value(d, v.FRAME_ID)) == "camera"


def test_association_finds_the_nearest_among_many_known_objects(
    kb: KnowledgeBase, perception
) -> None:
    # Speed with many objects known is measured in bench/bench_perception.py.
    grid = [detection("apple", 0.5 * (i % 100), 0.5 * (i // 100)) for i in range(5000)]
    step = MAX_DETECTIONS_PER_MESSAGE  # the longest a message may be
    known = [
        o.object
        for start in range(0, len(grid), step)
        for o in perception.ingest(message(grid[start : start + step])).objects
    ]
    out = perception.ingest(message([detection("apple", 10.01, 10.0)], 1001)).objects[0]
    assert out.status == "updated"
    assert out.object == known[20 * 100 + 20]


def test_one_new_tracking_id_twice_in_a_message_is_one_object(
    kb: KnowledgeBase, make_perception
) -> None:
    perception = make_perception(detection_history=1)
    out = perception.ingest(
        message([detection("cup", 0.0, tracking_id="c1"), detection("cup", 0.1, tracking_id="c1")])
    ).objects
    assert out[0].object == out[1].object and [o.status for o in out] == ["new", "updated"]
    # history bound 1: the first sighting, planned in this very batch, is never written
    assert out[0].perception is None
    assert kb.subjects(v.DETECTION_OF, out[0].object) == [out[1].perception]


@pytest.mark.parametrize(("graph", "replans"), [("plans", 0), ("abox", 1)])
def test_only_a_write_outside_the_plans_graph_fails_the_optimistic_check(
    kb: KnowledgeBase, graph: str, replans: int
) -> None:
    """A write lands while a batch is being planned (outside the lock): the planner's
    bookkeeping in the plans graph does not make the batch be planned again; a write
    to the ABox does."""
    from artprof_server.config import Settings

    class WrittenMeanwhile(Perception):
        def _plan(self, message):  # type: ignore[no-untyped-def]
            planned = super()._plan(message)
            if self.replans == 0 and not getattr(self, "wrote", False):
                self.wrote = True
                kb.add([(URIRef("http://x/meanwhile"), RDF.type, A.Task)], graph=graph)
            return planned

    perception = WrittenMeanwhile(kb, Settings(ontology=[]))
    result = perception.ingest(message([detection("apple", 0.4, -0.1, 0.8)]))
    assert perception.replans == replans
    [out] = result.objects
    assert out.status == "new" and kb.contains(out.object, RDF.type, A.Apple)


def test_sightings_crowding_one_spot_stay_bounded(perception: Perception) -> None:
    """Regression (found by schemathesis): two messages of the longest length, every
    sighting on one point, paired each sighting with every object there (10**8 pairs and
    10 GB for 10,000 of them). A message is now at most 256 long, and each sighting keeps
    only its message-length nearest."""
    import time

    import psutil

    crowd = [detection("thing-0", 0.0, 0.0, 0.0)] * MAX_DETECTIONS_PER_MESSAGE
    first = perception.ingest(message(crowd, 1000.0))
    assert {o.status for o in first.objects} == {"new"}
    rss_before = psutil.Process().memory_info().rss
    started = time.perf_counter()
    second = perception.ingest(message(crowd, 1001.0))
    took = time.perf_counter() - started
    grown = psutil.Process().memory_info().rss - rss_before
    # every sighting found one of the first message's objects, each object once
    assert {o.status for o in second.objects} == {"updated"}
    assert len({o.object for o in second.objects}) == MAX_DETECTIONS_PER_MESSAGE
    assert {o.object for o in second.objects} == {o.object for o in first.objects}
    assert grown < 400 * 1024 * 1024, f"RSS grew {grown / 2**20:.0f} MiB"
    assert took < 20, f"{took:.1f} s"


def test_a_message_longer_than_the_bound_is_refused(perception: Perception) -> None:
    from artprof_server.perception.messages import InvalidDetectionMessage

    crowd = [detection("apple", 0.0, 0.0, 0.0)] * (MAX_DETECTIONS_PER_MESSAGE + 1)
    with pytest.raises(InvalidDetectionMessage) as raised:
        perception.ingest(message(crowd))
    assert raised.value.details["errors"][0]["loc"] == ["detections"]


@pytest.mark.parametrize("coordinate", [1e308, -1e308, 5e-324])
def test_extreme_coordinates_are_recorded_or_refused_cleanly(
    perception: Perception, coordinate: float
) -> None:
    """A position far out must not overflow the association grid (float → int)."""
    result = perception.ingest(message([detection("apple", coordinate, 0.0, 0.0)]))
    assert [o.status for o in result.objects] == ["new"]
    again = perception.ingest(message([detection("apple", coordinate, 0.0, 0.0)], 1001.0))
    assert [o.status for o in again.objects] == ["updated"]
