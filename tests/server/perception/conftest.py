"""Fixtures of the perception tests: a fresh knowledge base with the real ontology and a
Perception over it (message builders: ``perception_support``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from artprof_server.config import Settings
from artprof_server.kb import KnowledgeBase
from artprof_server.perception import Perception


@pytest.fixture
def make_perception(kb: KnowledgeBase) -> Callable[..., Perception]:
    def make(**settings: Any) -> Perception:
        return Perception(kb, Settings(ontology=[], **settings))

    return make


@pytest.fixture
def perception(make_perception: Callable[..., Perception]) -> Perception:
    return make_perception()
