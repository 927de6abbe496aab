"""Detection3DArray validation: what is used is checked; the loc names index and field."""

from __future__ import annotations

import copy
import json

import pytest
from perception_support import detection, message

from artprof_server.perception import InvalidDetectionMessage, parse_message
from artprof_server.perception.messages import EXAMPLE_MESSAGE, Detection3DArray


def good() -> dict:
    return message([detection("apple", 0.0), detection("banana", 1.0), detection("plate", 2.0)])


def loc_of(data: dict | str) -> list[str]:
    with pytest.raises(InvalidDetectionMessage) as info:
        parse_message(data)
    return [".".join(str(p) for p in e["loc"]) for e in info.value.details["errors"]]


def test_a_full_ros_message_validates() -> None:
    msg = parse_message(json.dumps(good()))
    assert len(msg.detections) == 3 and msg.detections[0].results[0].pose is not None
    assert parse_message(EXAMPLE_MESSAGE).detections[1].best.class_id == "water bottle"
    assert Detection3DArray.model_json_schema()["examples"]


@pytest.mark.parametrize(
    ("path", "value", "where"),
    [
        (("bbox", "size", "x"), -0.1, "detections.2.bbox.size.x"),
        (("bbox", "size", "y"), 0.0, "detections.2.bbox.size.y"),
        (("bbox", "center", "position", "z"), float("nan"), "detections.2.bbox.center.position.z"),
        (("bbox", "center", "position", "x"), float("inf"), "detections.2.bbox.center.position.x"),
        (("bbox", "center", "orientation", "w"), 0.5, "detections.2.bbox.center.orientation"),
        (("bbox", "center", "position", "x"), "1.0", "detections.2.bbox.center.position.x"),
    ],
)
def test_bad_numbers_name_index_and_field(path: tuple[str, ...], value, where: str) -> None:
    data = good()
    node = data["detections"][2]
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    assert where in loc_of(data)


@pytest.mark.parametrize("score", [-0.01, 1.5])
def test_score_outside_unit_interval(score: float) -> None:
    data = good()
    data["detections"][1]["results"][0]["hypothesis"]["score"] = score
    assert loc_of(data) == ["detections.1.results.0.hypothesis.score"]


def test_missing_field_and_empty_results() -> None:
    data = good()
    del data["detections"][0]["bbox"]["size"]
    data["detections"][2]["results"] = []
    assert loc_of(data) == ["detections.0.bbox.size", "detections.2.results"]


def test_nan_in_json_text_and_covariance() -> None:
    text = json.dumps(good()).replace('"z": 0.06', '"z": NaN', 1)
    assert loc_of(text) == ["detections.0.bbox.size.z"]
    data = good()
    data["detections"][1]["results"][0]["pose"]["covariance"][5] = float("inf")
    assert loc_of(data) == ["detections.1.results.0.pose.covariance.5"]
    data = copy.deepcopy(good())
    data["detections"][1]["results"][0]["pose"]["covariance"] = [0.0] * 35
    assert loc_of(data) == ["detections.1.results.0.pose.covariance"]


def test_unknown_fields_are_rejected_but_ros_fields_accepted() -> None:
    data = good()
    data["detection"] = []
    assert loc_of(data) == ["detection"]
    data = good()
    data["detections"][0]["source_cloud"] = {"height": 0, "width": 0}
    parse_message(data)


def test_error_message_reads_like_a_path() -> None:
    data = good()
    data["detections"][2]["bbox"]["size"]["x"] = 0
    with pytest.raises(InvalidDetectionMessage) as info:
        parse_message(data)
    assert info.value.message.startswith("invalid Detection3DArray: detections.2.bbox.size.x:")
    assert info.value.code == "validation_error"
