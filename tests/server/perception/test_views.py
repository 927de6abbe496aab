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


def view(
    depth: list[float] | None = None,
    rows: int = 2,
    cols: int = 2,
    own: list[int] | None = None,
    **extra: Any,
) -> dict:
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
        if own is not None:
            spec["depth"]["own"] = own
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


def test_cells_of_the_observers_own_body_are_never_negative_evidence(
    kb: KnowledgeBase, perception: Perception
) -> None:
    """The robot's arm in front of the cup: the cells behind it read far (the arm is no
    nearer than the cup by the margin), but the camera declares them its own body."""
    [cup] = perception.ingest(message([detection("cup", 1.5, 0.0, 1.0)], 100.0)).objects
    perception.ingest(framed([], 101.0, view([2.5, 2.5, 2.5, 2.5], own=[0, 1, 2, 3])))
    assert unseen_at(kb, cup.object) is None
    perception.ingest(framed([], 102.0, view([2.5, 2.5, 2.5, 2.5], own=[])))
    assert unseen_at(kb, cup.object) == 102.0


def _band_view() -> dict:
    """16 x 16 cells, all showing something 0.5 m away except the rows just above and
    below the image's middle (w = ±0.19), which show the floor far behind."""
    ranges = [0.5] * 256
    for row in (6, 9):
        ranges[row * 16 : row * 16 + 16] = [2.5] * 16
    return view(ranges, rows=16, cols=16)


def test_only_cells_inside_the_objects_silhouette_count() -> None:
    """Regression: a wide, flat object (0.6 m across, 2 cm high) hidden in the middle
    rows was taken as in plain sight because the square around its largest extent
    reaches the clear rows above and below it — where it could not show."""
    geometry = ViewGeometry.of(parse_message(framed([], 1.0, _band_view())).view)  # type: ignore[arg-type]
    assert geometry.should_see(1.5, 0.0, 1.0, 0.3)  # the square around it reaches the band
    assert not geometry.should_see(1.5, 0.0, 1.0, 0.3, (0.02, 0.6, 0.02))
    # a ball of the same size fills the rows the band is in
    assert geometry.should_see(1.5, 0.0, 1.0, 0.3, (0.6, 0.6, 0.6))


def test_ingest_judges_an_object_by_its_measured_box(
    kb: KnowledgeBase, perception: Perception
) -> None:
    flat = detection("cup", 1.5, 0.0, 1.0, size=(0.02, 0.6, 0.02))
    [cup] = perception.ingest(message([flat], 100.0)).objects
    perception.ingest(framed([], 101.0, _band_view()))
    assert unseen_at(kb, cup.object) is None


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
        (
            {"depth": {"rows": 2, "cols": 2, "ranges": [1.0] * 4, "own": [4]}},
            "own cells [4] are outside the 4 cells",
        ),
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
