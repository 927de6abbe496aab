"""Schemathesis hooks of the OpenAPI fuzz test (loaded by ``SCHEMATHESIS_HOOKS``).

Some request bodies are a document's raw text: POST /sparql reads a query or an update as
``application/sparql-query`` / ``application/sparql-update`` (SPARQL 1.1 Protocol
§2.1.3), and the ontology and graph-store routes read RDF/XML as ``application/rdf+xml``,
``application/xml``, ``text/xml`` and ``application/owl+xml``. Schemathesis has no
serializer for the first two, and for the XML types it would wrap a generated string in
an element of its own (``<data>…</data>``), which turns an empty (refused) body into a
well-formed (accepted) one. Each is sent here as what the schema says it is: the string's
text. (The documented examples are real queries and documents; fuzzing sends any text.)
"""

from __future__ import annotations

from typing import Any

import schemathesis

RAW_TEXT_MEDIA_TYPES = (
    "application/sparql-query",
    "application/sparql-update",
    "application/rdf+xml",
    "application/xml",
    "text/xml",
    "application/owl+xml",
)


@schemathesis.serializer(*RAW_TEXT_MEDIA_TYPES)
def raw_text(ctx: Any, value: Any) -> bytes:
    """The body as sent: the generated string itself, UTF-8."""
    if isinstance(value, bytes):
        return value
    return value.encode("utf-8", "surrogatepass") if isinstance(value, str) else str(value).encode()
