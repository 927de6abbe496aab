"""Fixtures for the live-subscription core: a real knowledge base and engine, a hub."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from rdflib import RDFS

from artprof_server.events import EventHub
from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF as A
from artprof_server.query import Engine


@pytest.fixture
def kb() -> KnowledgeBase:
    kb = KnowledgeBase()
    kb.add(
        [
            (A.Fruit, RDFS.subClassOf, A.Object),
            (A.Apple, RDFS.subClassOf, A.Fruit),
            (A.Cup, RDFS.subClassOf, A.Object),
        ],
        graph="tbox",
    )
    kb.mark_volatile([A.positionX, A.isOpen])
    return kb


@pytest.fixture
def engine(kb: KnowledgeBase) -> Engine:
    return Engine(kb, time_limit=5.0)


@pytest.fixture
def hub(kb: KnowledgeBase, engine: Engine) -> Iterator[EventHub]:
    hub = EventHub(kb, engine, max_subscriptions=50, max_per_owner=5, queue_size=4)
    yield hub
    hub.close()
