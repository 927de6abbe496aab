"""Which writes can change a goal's answer: keys of reads and keys of changes.

A live subscription records the triple pattern of every read its goal made while it was
evaluated (:meth:`KnowledgeBase.recording_reads`). The goal's answer is a function of
the answers to those reads, so a write can change it only when a triple it adds or
removes matches one of the patterns. Each pattern is reduced to one *key*, and each
changed triple yields the keys of every pattern it can match; a subscription is
affected by a write exactly when the two sets meet::

    read pattern          key               a changed triple (s, p, o) yields
    (s, p, _) / (s, p, o) ("sp", s, p)      ("sp", s, p)
    (_, p, o)             ("po", p, o)      ("po", p, o)
    (_, p, _)             ("p", p)          ("p", p)
    (s, _, _) / (s, _, o) ("s", s)          ("s", s)
    (_, _, o)             ("o", o)          ("o", o)
    (_, _, _)             ANY               -

The clause database is the other thing a goal reads: every user predicate an evaluation
calls is recorded too (:meth:`Database.recording_calls`), with the key
``("pred", name, arity)``, and ``assertz``/``asserta``/``retract``/``retractall``/
``abolish`` of a predicate yield that key (:func:`predicate_key`): a query that asserts
``seen(apple_1)`` re-evaluates the subscriptions whose goal called ``seen/1``, and no
other.

So a detection of a cup (``rdf:type artprof:Cup``, its pose ...) does not meet a goal
about apples (``rdfs_individual_of(X, artprof:'Apple')`` read ``(_, rdf:type, Apple)``
and the poses of the apples it found). Reads answered from a cache are not recorded;
the caches that could hide one are either bypassed while recording (individual-level
caches) or dropped only by schema-level writes, which affect every subscription.
"""

from __future__ import annotations

from collections.abc import Iterable

from artprof_server.kb import Pattern, Triple

Key = tuple[object, ...]

ANY: Key = ("any",)
"""The key of a read that any write can change (a pattern with no constant)."""


def pattern_key(pattern: Pattern) -> Key:
    s, p, o = pattern
    if p is not None:
        if s is not None:
            return ("sp", s, p)
        if o is not None:
            return ("po", p, o)
        return ("p", p)
    if s is not None:
        return ("s", s)
    if o is not None:
        return ("o", o)
    return ANY


def read_keys(patterns: Iterable[Pattern]) -> frozenset[Key]:
    """The keys of the recorded read patterns (``ANY`` among them when some read could
    be changed by any write)."""
    return frozenset(pattern_key(pattern) for pattern in patterns)


def change_keys(triples: Iterable[Triple]) -> set[Key]:
    """The keys of every read pattern one of the triples matches."""
    keys: set[Key] = set()
    add = keys.add
    for s, p, o in triples:
        add(("sp", s, p))
        add(("po", p, o))
        add(("p", p))
        add(("s", s))
        add(("o", o))
    return keys


def predicate_key(key: tuple[str, int]) -> Key:
    """The key of a call to, and of a change to the clauses of, predicate name/arity."""
    return ("pred", key[0], key[1])


def meets(keys: frozenset[Key], triples: Iterable[Triple]) -> bool:
    """Whether one of the triples matches a read whose key is in ``keys`` (the same
    relation as ``change_keys(triples) & keys``, stopping at the first match)."""
    if ANY in keys:
        return True
    for s, p, o in triples:
        if (
            ("sp", s, p) in keys
            or ("p", p) in keys
            or ("s", s) in keys
            or ("po", p, o) in keys
            or ("o", o) in keys
        ):
            return True
    return False
