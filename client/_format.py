"""Showing json_prolog values Prolog-style (used by the command line).

json_prolog encodes atoms and IRIs as strings, numbers as numbers, lists as arrays
and compounds as ``{"term": [functor, arg1, ...]}``. :func:`format_term` turns such a
value back into Prolog text, shortening IRIs to ``prefix:local`` with a prefix table
(the local name is left bare, ``artprof:Cup`` rather than ``artprof:'Cup'``, for
reading; blank nodes show as ``_:id``)::

    >>> xsd = "http://www.w3.org/2001/XMLSchema#"
    >>> format_term({"term": ["literal", {"term": ["type", xsd + "double", 0.08]}]},
    ...             {"xsd": xsd})
    'literal(type(xsd:double,0.08))'
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

_PLAIN_ATOM = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
_SYMBOL_ATOM = re.compile(r"[+\-*/\\^<>=~:.?@#&$]+\Z")
_SOLO_ATOMS = frozenset({"[]", "!", ";", ",", "{}", "|"})
_LOCAL_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")
_BLANK_NODE = re.compile(r"_:[A-Za-z0-9_.\-]+\Z")
_ESCAPES = {"\\": "\\\\", "'": "\\'", "\n": "\\n", "\t": "\\t"}


def shorten_iri(iri: str, prefixes: Mapping[str, str]) -> str | None:
    """``prefix:local`` for ``iri`` with the longest matching namespace, else ``None``."""
    best: tuple[str, str] | None = None
    for prefix, namespace in prefixes.items():
        if (
            namespace
            and iri.startswith(namespace)
            and (best is None or len(namespace) > len(best[1]))
        ):
            local = iri[len(namespace) :]
            if local == "" or _LOCAL_NAME.match(local):
                best = (prefix, namespace)
    if best is None:
        return None
    return f"{best[0]}:{iri[len(best[1]) :]}"


def quote_atom(text: str) -> str:
    """``text`` as a Prolog atom: bare when it may be, else single-quoted."""
    if _PLAIN_ATOM.match(text) or _SYMBOL_ATOM.match(text) or text in _SOLO_ATOMS:
        return text
    return "'" + "".join(_ESCAPES.get(ch, ch) for ch in text) + "'"


def format_term(value: Any, prefixes: Mapping[str, str] | None = None) -> str:
    """Prolog text for a json_prolog value; IRIs are shortened with ``prefixes``."""
    table = prefixes or {}
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        if _BLANK_NODE.match(value):
            return value
        if "://" in value or value.startswith("urn:"):
            short = shorten_iri(value, table)
            if short is not None:
                return short
        return quote_atom(value)
    if value is None:
        return "_"
    if isinstance(value, list):
        return "[" + ",".join(format_term(item, table) for item in value) + "]"
    if isinstance(value, dict):
        term = value.get("term")
        if isinstance(term, list) and term and isinstance(term[0], str):
            functor, args = term[0], term[1:]
            name = format_term(functor, table)
            if not args:
                return name
            return name + "(" + ",".join(format_term(arg, table) for arg in args) + ")"
        # Not json_prolog's encoding: show it as a Prolog dict-like term.
        inner = ",".join(f"{quote_atom(str(k))}:{format_term(v, table)}" for k, v in value.items())
        return "{" + inner + "}"
    return quote_atom(str(value))


def format_table(rows: list[dict[str, Any]], prefixes: Mapping[str, str] | None = None) -> str:
    """An aligned text table: one column per variable, one row per solution."""
    columns: list[str] = []
    for row in rows:
        for name in row:
            if name not in columns:
                columns.append(name)
    cells = [[format_term(row[c], prefixes) if c in row else "" for c in columns] for row in rows]
    widths = [max([len(c)] + [len(r[i]) for r in cells]) for i, c in enumerate(columns)]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True)).rstrip(),
        "  ".join("-" * w for w in widths),
    ]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in cells]
    return "\n".join(lines)
