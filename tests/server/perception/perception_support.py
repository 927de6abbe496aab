"""Builders of Detection3DArray JSON for the perception tests (a module of its own: the
test folders' ``conftest`` modules share one name, so tests must not import them)."""

from __future__ import annotations

from typing import Any


def detection(
    label: str,
    x: float = 0.0,
    y: float = 0.0,
    z: float = 0.0,
    *,
    tracking_id: str = "",
    size: tuple[float, float, float] = (0.08, 0.07, 0.06),
    score: float = 0.9,
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
) -> dict[str, Any]:
    """One vision_msgs/Detection3D as ROS 2 sends it (with the hypothesis pose)."""
    qx, qy, qz, qw = orientation
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "id": tracking_id,
        "results": [
            {
                "hypothesis": {"class_id": label, "score": score},
                "pose": {
                    "pose": {
                        "position": {"x": x, "y": y, "z": z},
                        "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
                    },
                    "covariance": [0.0] * 36,
                },
            }
        ],
        "bbox": {
            "center": {
                "position": {"x": x, "y": y, "z": z},
                "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
            },
            "size": {"x": size[0], "y": size[1], "z": size[2]},
        },
    }


def message(detections: list[dict[str, Any]], stamp: float = 1000.0, frame: str = "map") -> dict:
    sec = int(stamp)
    return {
        "header": {
            "stamp": {"sec": sec, "nanosec": round((stamp - sec) * 1e9)},
            "frame_id": frame,
        },
        "detections": detections,
    }
