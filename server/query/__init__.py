"""The ARTProF query engine: Prolog-syntax queries and rules over the knowledge base.

Public API::

    engine = Engine(kb, time_limit=5.0, max_trail=5_000_000)
    q = engine.query("rdfs_individual_of(X, artprof:'Fruit')")  # parse + check now
    q.next_solution()          # {'X': Atom('http://...#apple1')} or None
    q.close()
    engine.consult(text, source="rules/foo.pl")   # -> ['foo/1', ...]
    engine.solutions(text, limit=10)               # encoded, json_prolog shape
    encode_solution(solution)

Built-ins are added through ``engine.builtins`` (:class:`Builtins`, see
:mod:`artprof_server.query.builtins`).
"""

from artprof_server.query.builtins import Builtins, CallContext
from artprof_server.query.encoding import encode_solution, encode_term
from artprof_server.query.engine import Engine, Query, Solution, with_error
from artprof_server.query.parser import parse_program, parse_query, parse_term
from artprof_server.query.terms import (
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
    make_list,
)
from artprof_server.query.writer import term_to_text

__all__ = [
    "NIL",
    "Atom",
    "Builtins",
    "CallContext",
    "Engine",
    "Query",
    "Solution",
    "Struct",
    "Term",
    "Var",
    "deref",
    "encode_solution",
    "encode_term",
    "list_to_python",
    "make_list",
    "parse_program",
    "parse_query",
    "parse_term",
    "term_to_text",
    "with_error",
]
