"""A fresh knowledge base per test, loaded from the real ontology files (parsed once)."""

from __future__ import annotations
