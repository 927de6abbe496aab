"""Literals that remember their hash, for the triples a detection stream writes.

rdflib's ``Literal.__hash__`` is Python code (the lexical form's hash combined with the
datatype's and the language's) and runs on every dictionary operation that touches the
literal: the knowledge base's index hashes a triple's object about eight times to add it
and ten to remove it, the lifespans and the event hub a few more. A sighting writes ten
literals and, once an object's history is full, removes ten, so on a detection stream
those calls were about a sixth of the ingest's time. :class:`HashedLiteral` is a
``Literal`` in every respect (equal to, and hashing like, the plain literal of the same
value: a dictionary finds one by the other) that computes the hash once.

:func:`_self_test` checks that at import against rdflib's own literals; if a future
rdflib differs, :func:`hashed_double` and :func:`hashed` return plain literals.
"""

from __future__ import annotations

from rdflib import XSD, Literal, URIRef
from rdflib import term as rdflib_term

_DOUBLE = XSD.double


class HashedLiteral(Literal):
    """A ``Literal`` whose hash is computed once, when it is made."""

    __slots__ = ("_hash",)
    _hash: int

    def __hash__(self) -> int:
        try:
            return self._hash
        except AttributeError:  # made by rdflib's own constructor (``self.__class__(...)``)
            self._hash = Literal.__hash__(self)
            return self._hash

    def __repr__(self) -> str:
        # as the plain literal prints: what a log or an error message shows is a Literal
        return Literal.__repr__(_plain(self))


# rdflib orders nodes of different types by a table keyed by the exact type (a
# defaultdict: an unknown type would sort before blank nodes); give ours a literal's place.
rdflib_term._ORDERING[HashedLiteral] = rdflib_term._ORDERING[Literal]


def _plain(lit: Literal) -> Literal:
    return Literal(str(lit), lang=lit.language, datatype=lit.datatype)


def _hashed_double(value: float) -> Literal:
    # Built field by field as perception.vocabulary.double builds a plain one (the
    # constructor's type dispatch costs ~7 µs); _self_test compares the two.
    lit = str.__new__(HashedLiteral, repr(value))
    lit._value = value
    lit._datatype = _DOUBLE
    lit._language = None
    lit._ill_typed = None
    lit._hash = Literal.__hash__(lit)
    return lit


def _hashed_copy(lit: Literal) -> Literal:
    copy = str.__new__(HashedLiteral, str(lit))
    copy._value = lit._value
    copy._datatype = lit._datatype
    copy._language = lit._language
    copy._ill_typed = lit._ill_typed
    copy._hash = Literal.__hash__(lit)
    return copy


def _same(made: Literal, plain: Literal) -> bool:
    probe = URIRef("urn:artprof:probe")
    return (
        made == plain
        and plain == made
        and hash(made) == hash(plain)
        and {plain: 1}.get(made) == 1
        and {made: 1}.get(plain) == 1
        and str(made) == str(plain)
        and made.value == plain.value
        and made.datatype == plain.datatype
        and made.language == plain.language
        and made.ill_typed == plain.ill_typed
        and made.n3() == plain.n3()
        and repr(made) == repr(plain)
        and (made > probe) == (plain > probe)
        and (probe < made) == (probe < plain)
        and sorted([made, probe]) == sorted([plain, probe])
    )


def _self_test() -> bool:
    try:
        for sample in (0.0, -0.0, 0.1, 1.0, -2.5, 1e20, 1e-7, 1700000000.123456, 5e-324):
            if not _same(_hashed_double(sample), Literal(sample, datatype=_DOUBLE)):
                return False
        for plain in (Literal("map"), Literal("cup", lang="en"), Literal(3)):
            if not _same(_hashed_copy(plain), plain):
                return False
    except Exception:  # any incompatibility in rdflib's internals: plain literals
        return False
    return True


_WORKS = _self_test()


def hashed_double(value: float) -> Literal:
    """An xsd:double literal of a finite float, with its hash computed once."""
    if _WORKS:
        return _hashed_double(value)
    return Literal(value, datatype=_DOUBLE)


def hashed(lit: Literal) -> Literal:
    """The same literal, with its hash computed once."""
    return _hashed_copy(lit) if _WORKS else lit
