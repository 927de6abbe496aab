"""SPARQL 1.1 over the knowledge base: the dataset view, query and update evaluation
within limits, result formats. Knows nothing of HTTP (``artprof_server.api.routes.sparql``
is the protocol's thin layer)."""

from artprof_server.sparql.dataset import DatasetView, PendingChanges
from artprof_server.sparql.engine import PARSE_LOCK, PreparedCache, SparqlEngine

__all__ = ["PARSE_LOCK", "DatasetView", "PendingChanges", "PreparedCache", "SparqlEngine"]
