"""ROS 1 ``vision_msgs/Detection3DArray`` (a genpy message) → the server's JSON.

The server takes the message as ROS 2 publishes it (``class_id`` strings, ``sec`` /
``nanosec`` stamps; see ``POST /detections``). ROS 1's vision_msgs carries a numeric
class ``id`` per hypothesis instead: the node maps it to a label with the ``--labels``
file (one label per line; line 0 is id 0). Works on any object with the message's
attributes, so it needs no ROS import.

Two ROS 1 details are translated rather than refused:

* a hypothesis whose class id has no label is left out of the message and counted (the
  node warns); a detection left with no hypothesis is left out too;
* an all-zero box orientation — genpy's default for a ``Quaternion`` nobody set — is sent
  as the identity rotation. Any other non-unit quaternion goes to the server, which
  refuses the message with a 422 naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any


class LabelsError(ValueError):
    """The labels file cannot be read."""


def load_labels(path: Path) -> list[str]:
    """The labels file: line ``i`` (from 0) is the label of class id ``i``; an empty line
    means that id has no label."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LabelsError(f"cannot read the labels file {path}: {exc}") from exc
    return [line.strip() for line in text.splitlines()]


@dataclass(frozen=True)
class Converted:
    """The JSON for ``POST /detections`` and what had to be left out of it."""

    message: dict[str, Any]
    unknown_class_ids: list[int]


def _stamp(stamp: Any) -> dict[str, int]:
    return {"sec": int(stamp.secs), "nanosec": int(stamp.nsecs)}


def _header(header: Any) -> dict[str, Any]:
    return {"stamp": _stamp(header.stamp), "frame_id": str(header.frame_id)}


def _point(point: Any) -> dict[str, float]:
    return {"x": float(point.x), "y": float(point.y), "z": float(point.z)}


def _quaternion(q: Any, *, zero_is_identity: bool) -> dict[str, float]:
    values = {"x": float(q.x), "y": float(q.y), "z": float(q.z), "w": float(q.w)}
    if zero_is_identity and not any(values.values()):
        values["w"] = 1.0
    return values


def _pose(pose: Any, *, zero_is_identity: bool) -> dict[str, Any]:
    return {
        "position": _point(pose.position),
        "orientation": _quaternion(pose.orientation, zero_is_identity=zero_is_identity),
    }


def detection_array_to_json(message: Any, labels: list[str]) -> Converted:
    """The server's JSON for one ROS 1 Detection3DArray."""
    unknown: list[int] = []
    detections: list[dict[str, Any]] = []
    for detection in message.detections:
        results: list[dict[str, Any]] = []
        for hypothesis in detection.results:
            class_id = int(hypothesis.id)
            label = labels[class_id] if 0 <= class_id < len(labels) else ""
            if not label:
                unknown.append(class_id)
                continue
            results.append(
                {
                    "hypothesis": {"class_id": label, "score": float(hypothesis.score)},
                    "pose": {
                        "pose": _pose(hypothesis.pose.pose, zero_is_identity=False),
                        "covariance": [float(c) for c in hypothesis.pose.covariance],
                    },
                }
            )
        if not results:
            continue
        item: dict[str, Any] = {
            "results": results,
            "bbox": {
                "center": _pose(detection.bbox.center, zero_is_identity=True),
                "size": _point(detection.bbox.size),
            },
        }
        header = detection.header
        if header.stamp.secs or header.stamp.nsecs or header.frame_id:
            item["header"] = _header(header)
        detections.append(item)
    return Converted({"header": _header(message.header), "detections": detections}, unknown)
