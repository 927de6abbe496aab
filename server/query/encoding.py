"""Terms to JSON in json_prolog's shape (what ``POST /queries`` returns).

* atoms (IRIs included) -> JSON strings (the full IRI); the empty list ``[]`` -> ``[]``
* integers and floats -> JSON numbers; non-finite floats -> the strings ``"inf"``,
  ``"-inf"``, ``"nan"`` (JSON has no literal for them)
* Prolog strings -> JSON strings
* proper lists -> JSON arrays (a partial list is encoded as the compound ``'.'/2``)
* other compounds -> ``{"term": [functor, arg1, ...]}``
* unbound variables -> ``"_G<n>"`` strings; a solution names each fresh variable once,
  so two answers sharing a variable encode to the same ``"_G<n>"``.
"""

from __future__ import annotations

import math
from typing import Any

from artprof_server.query.terms import LIST_FUNCTOR, NIL, Atom, Struct, Term, Var, deref

__all__ = ["encode_solution", "encode_term"]


def encode_term(term: Term) -> Any:
    """The JSON value (dict/list/str/number) for a term."""
    term = deref(term)
    if type(term) is Atom:
        return [] if term is NIL else term.name
    # the kinds are disjoint, so the order of the tests is only the order of frequency
    if type(term) is Struct:
        if term.name == LIST_FUNCTOR and len(term.args) == 2:
            items: list[Any] = []
            cur: Term = term
            while type(cur) is Struct and cur.name == LIST_FUNCTOR and len(cur.args) == 2:
                items.append(encode_term(cur.args[0]))
                cur = deref(cur.args[1])
            if cur is NIL:
                return items
            # partial or improper list: fall back to nested '.'/2 compounds
            return {"term": [LIST_FUNCTOR, encode_term(term.args[0]), encode_term(term.args[1])]}
        return {"term": [term.name, *(encode_term(a) for a in term.args)]}
    if type(term) is int:
        return term
    if type(term) is float:
        if math.isfinite(term):
            return term
        return "nan" if math.isnan(term) else ("inf" if term > 0 else "-inf")
    if type(term) is str:
        return term
    if type(term) is Var:
        return _var_name(term)
    raise TypeError(f"not a term: {term!r}")


def _var_name(var: Var) -> str:
    if var.name.startswith("_G"):
        return var.name
    return f"_G{id(var) % 1_000_000}"


def encode_solution(solution: dict[str, Term]) -> dict[str, Any]:
    """A solution (variable name -> term) as a JSON object."""
    return {name: encode_term(value) for name, value in solution.items()}
