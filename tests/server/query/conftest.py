"""Fixtures for the query-engine tests: a real KnowledgeBase with a small fruit ontology."""

from __future__ import annotations

import pytest
from query_support import fruit_kb

from artprof_server.kb.knowledge_base import KnowledgeBase
from artprof_server.query import Engine


@pytest.fixture
def kb() -> KnowledgeBase:
    return fruit_kb()


@pytest.fixture
def engine(kb: KnowledgeBase) -> Engine:
    return Engine(kb, time_limit=5.0)
