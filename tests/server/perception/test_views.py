"""Negative evidence: a frame's declared view records the known objects it should have
seen and did not (``artprof:unseenAt``); the rules then call them absent."""

from __future__ import annotations

from typing import Any

import pytest
from perception_support import detection, message
from rdflib import Literal

from artprof_server.config import Settings
from artprof_server.kb import KnowledgeBase
from artprof_server.perception import Perception
from artprof_server.perception import vocabulary as v
from artprof_server.perception.messages import InvalidDetectionMessage, parse_message
from artprof_server.perception.views import ViewGeometry
from artprof_server.query import encode_solution
from artprof_server.services import build_services


def view(depth: list[float] | None = None, rows: int = 2, cols: int = 2, **extra: Any) -> dict:
    """A camera at the origin, 1 m up, looking along +x: 90° vertical, aspect 1."""
    spec: dict[str, Any] = {
        "origin": {"x": 0.0, "y": 0.0, "z": 1.0},
        "forward": {"x": 1.0, "y": 0.0, "z": 0.0},
        "up": {"x": 0.0, "y": 0.0, "z": 1.0},
        "fov_deg": 90.0,
        "aspect": 1.0,
        "far": 3.0,
        **extra,
    }
    if depth is not None:
        spec["depth"] = {"rows": rows, "cols": cols, "ranges": depth}
    return spec


def framed(detections: list[dict], stamp: float, spec: dict | None) -> dict:
    msg = message(detections, stamp)
    msg["view"] = spec
    return msg


def unseen_at(kb: KnowledgeBase, obj) -> float | None:
    node = kb.value(obj, v.UNSEEN_AT)
    return float(node.value) if isinstance(node, Literal) else None


def test_an_object_in_plain_sight_not_detected_is_recorded_unseen(
    kb: KnowledgeBase, perception: Perception
) -> None:
    [cup, far_cup] = perception.ingest(
        message([detection("cup", 1.5, 0.0, 1.0), detection("cup", 5.0, 0.0, 1.0)], 100.0)
    ).objects
    behind = perception.ingest(message([detection("apple", -1.0, 0.0, 1.0)], 100.0)).objects[0]
    perception.ingest(framed([], 101.0, view()))
    assert unseen_at(kb, cup.object) == 101.0
    assert unseen_at(kb, far_cup.object) is None  # beyond the trusted range
    assert unseen_at(kb, behind.object) is None  # behind the camera
    # seen again: the sighting is newer than the miss; the next miss replaces the value
    perception.ingest(framed([detection("cup", 1.5, 0.0, 1.0)], 102.0, view()))
    assert unseen_at(kb, cup.object) == 101.0
    perception.ingest(framed([], 103.0, view()))
    assert kb.objects(cup.object, v.UNSEEN_AT) == [Literal(103.0)]


def test_a_detected_object_is_never_recorded_unseen(
    kb: KnowledgeBase, perception: Perception
) -> None:
    [cup] = perception.ingest(message([detection("cup", 1.5, 0.0, 1.0)], 100.0)).objects
    perception.ingest(framed([detection("cup", 1.52, 0.01, 1.0)], 101.0, view()))
    assert unseen_at(kb, cup.object) is None


def test_an_object_behind_a_nearer_surface_is_not_recorded_unseen(
    kb: KnowledgeBase, perception: Perception
) -> None:
    [cup] = perception.ingest(message([detection("cup", 1.5, 0.0, 1.0)], 100.0)).objects
    # something 0.5 m in front of the camera fills every cell: the cup may be behind it
    perception.ingest(framed([], 101.0, view([0.5, 0.5, 0.5, 0.5])))
    assert unseen_at(kb, cup.object) is None
    # the cells show the floor far behind the cup: it would have been seen
    perception.ingest(framed([], 102.0, view([2.5, 2.5, 2.5, 2.5])))
    assert unseen_at(kb, cup.object) == 102.0


def test_the_border_of_the_image_does_not_count() -> None:
    geometry = ViewGeometry.of(parse_message(framed([], 1.0, view())).view)  # type: ignore[arg-type]
    assert geometry.should_see(1.0, 0.0, 1.0, 0.05)
    assert geometry.should_see(1.0, 0.85, 1.0, 0.05)
    assert not geometry.should_see(1.0, 0.95, 1.0, 0.05)  # 45° is the edge; 0.9 of it counts
    assert not geometry.should_see(1.0, 0.0, 2.0, 0.05)  # straight up at the top edge


def test_the_rules_call_an_unseen_object_absent_until_it_is_seen_again() -> None:
    services = build_services(Settings(query_time_limit=2.0))
    perception = services.perception

    def absent(obj) -> bool:
        return list(services.engine.run(f"absent('{obj}')")) != []

    def located() -> list:
        goal = "rdfs_individual_of(O, artprof:'Cup'), located_detection(O, _)"
        return [encode_solution(s)["O"] for s in services.engine.run(goal)]

    cup_seen = detection("cup", 1.5, 0.0, 1.0, tracking_id="cup-7")
    [cup] = perception.ingest(message([cup_seen], 100.0)).objects
    assert not absent(cup.object) and located() == [str(cup.object)]
    perception.ingest(framed([], 101.0, view()))
    assert absent(cup.object) and located() == []
    moved = detection("cup", 2.0, 0.0, 1.0, tracking_id="cup-7")
    perception.ingest(message([moved], 102.0))  # seen again, elsewhere
    assert not absent(cup.object) and located() == [str(cup.object)]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"forward": {"x": 0.0, "y": 0.0, "z": 0.0}}, "forward must not be the zero vector"),
        ({"up": {"x": 2.0, "y": 0.0, "z": 0.0}}, "up must not be zero or along forward"),
        ({"far": 0.0}, "far"),
        ({"fov_deg": 180.0}, "fov_deg"),
        ({"depth": {"rows": 2, "cols": 2, "ranges": [1.0]}}, "ranges must hold"),
    ],
)
def test_an_invalid_view_is_refused_naming_the_problem_and_nothing_is_applied(
    kb: KnowledgeBase, perception: Perception, change: dict, field: str
) -> None:
    before = len(kb)
    with pytest.raises(InvalidDetectionMessage) as caught:
        perception.ingest(framed([detection("cup", 1.0, 0.0, 1.0)], 1.0, {**view(), **change}))
    assert field in str(caught.value)
    assert any(e["loc"][0] == "view" for e in caught.value.details["errors"])
    assert len(kb) == before
