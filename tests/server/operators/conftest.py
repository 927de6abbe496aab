"""A fresh knowledge base per test, loaded from the real ontology files (parsed once)."""

from __future__ import annotations

import pytest
from artprof_ontology import DIRECTORY
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.knowledge_base import RDF_FORMATS_BY_SUFFIX, Triple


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
