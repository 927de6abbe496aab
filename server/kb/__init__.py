"""Knowledge base: named graphs in a store, reasoning caches, serialised writes."""

from artprof_server.kb.knowledge_base import (
    Batch,
    ChangeSummary,
    KnowledgeBase,
    Pattern,
    Triple,
    literal_value,
)
from artprof_server.kb.store import GRAPH_IRIS, GRAPH_NAMES, STORES, MemoryStore, Store, open_store

__all__ = [
    "GRAPH_IRIS",
    "GRAPH_NAMES",
    "STORES",
    "Batch",
    "ChangeSummary",
    "KnowledgeBase",
    "MemoryStore",
    "Pattern",
    "Store",
    "Triple",
    "literal_value",
    "open_store",
]
