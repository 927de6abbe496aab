"""The standard built-in predicates (terms, arithmetic, lists, atoms and strings,
formatted output, the clause database) and the Prolog-defined library (``PRELUDE``).

Python built-ins here receive dereferenced arguments and follow SWI-Prolog semantics
and error wording where it matters. Predicates whose natural definition is Prolog
(``append/3``, ``member/2``, ``maplist/2..5``, ``foldl/4..6``, ``predsort/3``, ...) are
written in Prolog in :data:`PRELUDE`; they count as built-ins (users cannot redefine
them). The semweb predicates live in :mod:`artprof_server.query.library.rdf`.

One module per family; :func:`register_all` installs them all.
"""

from __future__ import annotations

from artprof_server.query.builtins import Builtins
from artprof_server.query.library.arithmetic import _register_arith
from artprof_server.query.library.atoms import _register_text
from artprof_server.query.library.database import _register_db
from artprof_server.query.library.lists import _register_lists
from artprof_server.query.library.output import _register_output
from artprof_server.query.library.prelude import PRELUDE
from artprof_server.query.library.system import _register_misc
from artprof_server.query.library.terms import _register_terms

__all__ = ["PRELUDE", "register_all"]


def register_all(b: Builtins) -> None:
    """Register every standard built-in into ``b``."""
    _register_terms(b)
    _register_arith(b)
    _register_lists(b)
    _register_text(b)
    _register_output(b)
    _register_db(b)
    _register_misc(b)
    from artprof_server.query.library import rdf as rdf_builtins

    rdf_builtins.register(b)
