"""A knowledge base loaded from the real ontology files."""

from __future__ import annotations

import pytest

from artprof_ontology import DIRECTORY
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.knowledge_base import RDF_FORMATS_BY_SUFFIX


def ontology_kb() -> KnowledgeBase:
    kb = KnowledgeBase()
    for path in sorted(DIRECTORY.iterdir()):
        if path.suffix.lower() in RDF_FORMATS_BY_SUFFIX:
            kb.load_file(path)
    return kb


@pytest.fixture(scope="module")
def kb() -> KnowledgeBase:
    return ontology_kb()
