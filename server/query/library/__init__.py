"""The standard built-in predicates (terms, arithmetic, lists, atoms and strings,
formatted output, the clause database, solution sequences, type checks) and the
Prolog-defined library (``PRELUDE``).

Python built-ins here receive dereferenced arguments and follow SWI-Prolog semantics
and error wording where it matters. Predicates whose natural definition is Prolog
(``append/3``, ``member/2``, ``maplist/2..5``, ``foldl/4..6``, ``predsort/3``, ...) are
written in Prolog in :data:`PRELUDE`; they count as built-ins (users cannot redefine
them). The semweb predicates live in :mod:`artprof_server.query.library.rdf`.

One module per family; :func:`register_all` installs them all.
"""

from __future__ import annotations

from artprof_server.query.builtins import Builtins

# importing a family module registers its built-ins in the registry's table
from artprof_server.query.library import (  # noqa: F401
    allsolutions,
    arithmetic,
    atoms,
    database,
    flags,
    lists,
    output,
    rdf,
    solutions,
    system,
    terms,
    types,
)
from artprof_server.query.library.prelude import PRELUDE
from artprof_server.query.library.registry import install

__all__ = ["PRELUDE", "register_all"]


def register_all(b: Builtins) -> None:
    """Register every standard built-in into ``b``."""
    install(b)
