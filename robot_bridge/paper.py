"""What the paper reports (``scenes/paper_results.json``): the expected action sequence of
each Experiment 2 scene and Table 4's operator choices. Kept as data, next to the scenes
it refers to, so a new scene (or a corrected expectation) needs no code."""

from __future__ import annotations

import json
from functools import lru_cache
from typing import Any

from .sim import SCENES_DIR

PAPER_RESULTS = SCENES_DIR / "paper_results.json"


@lru_cache(maxsize=1)
def paper_results() -> dict[str, Any]:
    """The parsed ``paper_results.json``."""
    data: dict[str, Any] = json.loads(PAPER_RESULTS.read_text(encoding="utf-8"))
    return data


def expected_sequence(scene: str) -> list[str]:
    """The sequence (scene body ids, ``... failed`` for a failed step) the paper reports."""
    return list(paper_results()["scenes"][scene]["expected"])


def paper_sequence(scene: str) -> list[str]:
    """The same sequence in the paper's own words (``PickingUpAnObject(apple)``)."""
    return list(paper_results()["scenes"][scene]["paper"])


def paper_scenes() -> list[str]:
    return list(paper_results()["scenes"])
