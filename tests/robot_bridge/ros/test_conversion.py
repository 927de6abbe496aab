"""ROS 1 Detection3DArray → the server's JSON (no ROS needed: the conversion reads
attributes, so plain objects with the message's fields stand in for genpy's)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace as Msg

import pytest

from artprof_bridge.ros.conversion import LabelsError, detection_array_to_json, load_labels


def header(secs: int = 0, nsecs: int = 0, frame: str = "") -> Msg:
    return Msg(stamp=Msg(secs=secs, nsecs=nsecs), frame_id=frame)


def hypothesis(class_id: int, score: float) -> Msg:
    pose = Msg(position=Msg(x=0.0, y=0.0, z=0.0), orientation=Msg(x=0.0, y=0.0, z=0.0, w=0.0))
    return Msg(id=class_id, score=score, pose=Msg(pose=pose, covariance=(0.0,) * 36))


def detection(
    results: list[Msg], q: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0), **head: object
) -> Msg:
    return Msg(
        header=header(**head),  # type: ignore[arg-type]
        results=results,
        bbox=Msg(
            center=Msg(
                position=Msg(x=0.4, y=0.1, z=0.75), orientation=Msg(x=q[0], y=q[1], z=q[2], w=q[3])
            ),
            size=Msg(x=0.08, y=0.07, z=0.06),
        ),
        source_cloud=Msg(),
    )


def test_labels_file_lines_are_class_ids(tmp_path: Path) -> None:
    path = tmp_path / "labels.txt"
    path.write_text("apple\n\n  water bottle  \n")
    assert load_labels(path) == ["apple", "", "water bottle"]
    with pytest.raises(LabelsError, match="cannot read the labels file"):
        load_labels(tmp_path / "missing.txt")


def test_ids_become_labels_and_unknown_ids_are_left_out_and_reported() -> None:
    message = Msg(
        header=header(1_700_000_000, 250_000_000, "map"),
        detections=[
            detection([hypothesis(0, 0.9), hypothesis(1, 0.2), hypothesis(7, 0.5)]),
            detection([hypothesis(1, 0.8)]),  # id 1 has an empty line: no label
            detection([hypothesis(2, 0.7)], (0.0, 0.0, 0.7071068, 0.7071068), secs=5, frame="cam"),
        ],
    )
    converted = detection_array_to_json(message, ["apple", "", "plate"])
    assert converted.unknown_class_ids == [1, 7, 1]
    out = converted.message
    assert out["header"] == {
        "stamp": {"sec": 1_700_000_000, "nanosec": 250_000_000},
        "frame_id": "map",
    }
    first, second = out["detections"]
    assert [r["hypothesis"] for r in first["results"]] == [{"class_id": "apple", "score": 0.9}]
    assert len(first["results"][0]["pose"]["covariance"]) == 36
    assert "header" not in first  # an unset per-detection header is not sent
    assert first["bbox"]["size"] == {"x": 0.08, "y": 0.07, "z": 0.06}
    # genpy's all-zero default quaternion means "not set": the identity rotation.
    assert first["bbox"]["center"]["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    assert second["header"] == {"stamp": {"sec": 5, "nanosec": 0}, "frame_id": "cam"}
    assert second["bbox"]["center"]["orientation"]["z"] == pytest.approx(0.7071068)
    assert second["results"][0]["hypothesis"]["class_id"] == "plate"


def test_a_non_unit_quaternion_is_passed_on_for_the_server_to_refuse() -> None:
    message = Msg(
        header=header(), detections=[detection([hypothesis(0, 0.9)], (0.0, 0.0, 0.0, 2.0))]
    )
    out = detection_array_to_json(message, ["apple"]).message
    assert out["detections"][0]["bbox"]["center"]["orientation"]["w"] == 2.0
