"""Fixtures of the perception tests: a fresh knowledge base with the real ontology,
a Perception over it, and builders of Detection3DArray JSON."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from artprof_ontology import DIRECTORY
from artprof_server.config import Settings
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.knowledge_base import RDF_FORMATS_BY_SUFFIX, Triple
from artprof_server.perception import Perception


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


@pytest.fixture(scope="session")
def ontology_triples() -> list[Triple]:
    loader = KnowledgeBase()
    for path in sorted(DIRECTORY.iterdir()):
        if path.suffix.lower() in RDF_FORMATS_BY_SUFFIX:
            loader.load_file(path)
    return loader.graph_triples("tbox")


@pytest.fixture
def kb(ontology_triples: list[Triple]) -> KnowledgeBase:
    fresh = KnowledgeBase()
    fresh.add(ontology_triples, graph="tbox")
    return fresh


@pytest.fixture
def make_perception(kb: KnowledgeBase) -> Callable[..., Perception]:
    def make(**settings: Any) -> Perception:
        return Perception(kb, Settings(ontology=[], **settings))

    return make


@pytest.fixture
def perception(make_perception: Callable[..., Perception]) -> Perception:
    return make_perception()
