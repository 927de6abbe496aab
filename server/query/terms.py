"""Prolog terms, represented for speed.

* :class:`Atom` -- interned: ``Atom("foo") is Atom("foo")``, so atoms compare by identity.
  An IRI is the atom whose name is the full IRI; a blank node is the atom ``'_:' + id``.
* :class:`Var` -- a mutable binding cell. ``ref`` is ``None`` while unbound; binding sets
  it to another term (the engine trails it so backtracking can reset it).
* :class:`Struct` -- a compound term ``name(args...)``; ``args`` is a non-empty tuple.
* Python ``int`` and ``float`` are Prolog numbers (``bool`` is never a term).
* Python ``str`` is a Prolog string (SWI-7 ``"double quoted"`` text).

Lists use the traditional functor ``'.'/2`` (not SWI-7's ``'[|]'``) and end in the atom
``[]`` (:data:`NIL`); ``'.'`` keeps ``=..`` and ``functor/3`` portable and is never an
operator in the supported syntax, so nothing is ambiguous.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable
from typing import TypeGuard, Union, cast, overload

from artprof_server.query import memory
from artprof_server.query.memory import WALK_MASK

__all__ = [
    "EMPTY_CURLY",
    "FALSE",
    "LIST_FUNCTOR",
    "NIL",
    "TRUE",
    "Atom",
    "Struct",
    "Term",
    "Var",
    "cycle_entries",
    "deref",
    "factorize",
    "is_acyclic",
    "is_callable",
    "is_ground",
    "list_end",
    "list_to_python",
    "make_list",
    "resolve",
    "spine",
    "term_variables",
]


class Atom:
    """An interned Prolog atom; identity is equality."""

    __slots__ = ("__weakref__", "name")
    _table: dict[str, Atom] = {}  # noqa: RUF012 - the intern table is deliberately shared
    _lock = threading.Lock()
    name: str

    def __new__(cls, name: str) -> Atom:
        found = cls._table.get(name)
        if found is not None:
            return found
        # str subclasses (rdflib URIRef) would be stored as keys that compare unequal to
        # plain str; normalise so every lookup hits the same entry.
        key = str.__str__(name) if type(name) is not str else name
        with cls._lock:
            found = cls._table.get(key)
            if found is None:
                found = object.__new__(cls)
                found.name = key
                cls._table[key] = found
            return found

    def __reduce__(self) -> tuple[type[Atom], tuple[str]]:
        return (Atom, (self.name,))

    def __repr__(self) -> str:
        return f"Atom({self.name!r})"

    def __str__(self) -> str:
        return self.name


class Var:
    """A logic variable. ``ref is None`` means unbound; ``name`` is only for reporting."""

    __slots__ = ("name", "ref")

    def __init__(self, name: str = "_") -> None:
        self.ref: Term | None = None
        self.name = name

    def __repr__(self) -> str:
        if self.ref is not None:
            return f"Var({self.name}={self.ref!r})"
        return f"Var({self.name})"


class Struct:
    """A compound term. Equality is structural (after dereferencing), for tests and
    dictionaries of ground terms; the engine itself unifies instead."""

    __slots__ = ("args", "name")

    def __init__(self, name: str, args: tuple[Term, ...]) -> None:
        self.name = name
        self.args = args

    def __repr__(self) -> str:
        return f"Struct({self.name!r}, {self.args!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Struct):
            return NotImplemented
        return _structurally_equal(self, other)

    def __hash__(self) -> int:
        return hash((self.name, len(self.args)))

    @property
    def arity(self) -> int:
        return len(self.args)


Term = Union[Atom, Var, Struct, int, float, str]  # noqa: UP007 - a runtime alias

LIST_FUNCTOR = "."
NIL = Atom("[]")
EMPTY_CURLY = Atom("{}")
TRUE = Atom("true")
FALSE = Atom("false")


def deref(term: Term) -> Term:
    """Follow variable bindings to the representative term."""
    while type(term) is Var:
        ref = term.ref
        if ref is None:
            return term
        term = ref
    return term


def _structurally_equal(a: Term, b: Term) -> bool:
    stack = [(a, b)]
    steps = 0
    seen: set[tuple[int, int]] | None = None  # as in order.compare: a cycle closes there
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
            if seen is None:
                seen = set()
        x, y = stack.pop()
        bound = type(x) is Var or type(y) is Var  # as in order.compare
        x = deref(x)
        y = deref(y)
        if x is y:
            continue
        tx = type(x)
        if tx is not type(y):
            return False
        if type(x) is Struct and type(y) is Struct:
            if x.name != y.name or len(x.args) != len(y.args):
                return False
            if seen is not None and bound:
                pair = (id(x), id(y))
                if pair in seen:
                    continue
                seen.add(pair)
            stack.extend(zip(x.args, y.args, strict=True))
        elif tx is Var or x != y:
            return False
    return True


def make_list(items: Iterable[Term], tail: Term = NIL) -> Term:
    """A Prolog list of ``items`` ending in ``tail``."""
    seq = items if isinstance(items, list | tuple | range) else list(items)
    memory.charge(len(seq))  # refused before a cell is built when it passes a bound
    result = tail
    # Long lists (findall over thousands of individuals) are built here: skip the
    # Python-level __init__ call per cell.
    new = object.__new__
    for item in reversed(seq):
        cell = new(Struct)
        cell.name = LIST_FUNCTOR
        cell.args = (item, result)
        result = cell
    return result


def list_to_python(term: Term) -> list[Term] | None:
    """The elements of a proper list (dereferenced), or None if ``term`` is not one (a
    cyclic list, ``L = [a|L]``, is not: SWI-Prolog's ``is_list/1`` fails on it)."""
    items: list[Term] = []
    term = deref(term)
    steps = 0
    tortoise: Term | None = None  # Brent's cycle detection: one identity test per cell
    power = lap = 1
    while True:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
        if term is NIL:
            return items
        if type(term) is not Struct or term.name != LIST_FUNCTOR or len(term.args) != 2:
            return None
        if term is tortoise:
            return None
        if lap == power:
            tortoise, power, lap = term, power * 2, 0
        lap += 1
        items.append(deref(term.args[0]))
        term = deref(term.args[1])


def list_end(term: Term) -> Term | None:
    """Where the spine of list cells from ``term`` ends, dereferenced: ``[]`` for a
    proper list, a variable for a partial one, any other term for an improper one;
    None when the spine is cyclic (``L = [a|L]``)."""
    return spine(term)[1]


def spine(term: Term) -> tuple[int, Term | None]:
    """How many list cells lead from ``term`` and where they end (as :func:`list_end`:
    None for a cyclic spine, whose count is then the cells walked until the cycle was
    seen)."""
    term = deref(term)
    steps = 0
    tortoise: Term | None = None  # Brent's cycle detection, as in list_to_python
    power = lap = 1
    while type(term) is Struct and term.name == LIST_FUNCTOR and len(term.args) == 2:
        if term is tortoise:
            return steps, None
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
        if lap == power:
            tortoise, power, lap = term, power * 2, 0
        lap += 1
        term = deref(term.args[1])
    return steps, term


def is_ground(t: Term) -> bool:
    """Whether ``t`` holds no unbound variable (``ground/1``); ends on cyclic terms."""
    stack = [t]
    steps = 0
    walked: set[int] | None = None  # compounds walked, once a walk is long (a cycle)
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
            if walked is None:
                walked = set()
        x = stack.pop()
        bound = type(x) is Var  # a cycle runs through a binding: only those remembered
        x = deref(x)
        if type(x) is Var:
            return False
        if type(x) is Struct:
            if walked is not None and bound:
                if id(x) in walked:
                    continue
                walked.add(id(x))
            stack.extend(x.args)
    return True


def is_callable(term: Term) -> TypeGuard[Atom | Struct]:
    return type(term) is Atom or type(term) is Struct


_ATOMIC = (Atom, int, str, float)


class CyclicTermError(ValueError):
    """Raised by :func:`resolve` for a cyclic term (the engine reports it as a resource
    limit: such terms come from unification without occurs check, ``X = f(X)``)."""


def known_ground(term: Term, ground: dict[int, Term] | None) -> bool:
    return ground is not None and ground.get(id(term)) is term


@overload
def resolve(
    term: Struct,
    fresh: dict[Var, Var] | None = None,
    ground: dict[int, Term] | None = None,
    *,
    cyclic: bool = True,
) -> Struct: ...
@overload
def resolve(
    term: Term,
    fresh: dict[Var, Var] | None = None,
    ground: dict[int, Term] | None = None,
    *,
    cyclic: bool = True,
) -> Term: ...
def resolve(
    term: Term,
    fresh: dict[Var, Var] | None = None,
    ground: dict[int, Term] | None = None,
    *,
    cyclic: bool = True,
) -> Term:
    """A copy of ``term`` with every binding substituted.

    Unbound variables are replaced by fresh ones (consistently, through ``fresh``), so
    the copy stays valid after the engine backtracks. Sub-terms that contain no
    variables are shared, not copied (a collected list of atoms costs one walk and no
    allocation). Long lists are walked in a loop over the tail: no Python stack.

    A cyclic term is copied as a cyclic term (as SWI-Prolog's ``copy_term/2`` and
    ``findall/3`` do); ``cyclic=False`` raises :class:`CyclicTermError` for it instead
    (an answer, which JSON cannot hold). A term too deep to copy raises RecursionError.
    """
    if fresh is None:
        fresh = {}
    try:
        return _resolve(term, fresh, ground)
    except (CyclicTermError, RecursionError):
        if not cyclic or is_acyclic(term):
            raise
    # Copy the finite form, then close its cycles again: each cycle's variable is bound
    # to its copied value (fresh variables of the copy, so no trail is needed).
    skeleton, bindings = factorize(term)
    copy = _resolve(skeleton, fresh, ground)
    closed = [(_resolve(v, fresh, None), _resolve(value, fresh, ground)) for v, value in bindings]
    for var, value in closed:
        cast(Var, var).ref = value
    return deref(copy)  # the skeleton may be one of those variables


def _resolve(term: Term, fresh: dict[Var, Var], ground: dict[int, Term] | None) -> Term:
    term = deref(term)
    t = type(term)
    if t is not Struct and t is not Var:
        return term  # atomic: the most frequent case, one type() call
    if type(term) is Var:
        copy = fresh.get(term)
        if copy is None:
            copy = fresh[term] = Var(term.name)
        return copy
    term = cast(Struct, term)  # neither atomic nor a variable (tested above)
    if ground is not None and ground.get(id(term)) is term:
        return term  # built ground by the engine (a collected list of atoms)
    spine: list[tuple[Struct, list[Term] | None]] = []
    cur: Struct = term
    tortoise: Term = term
    steps = 0
    power = 2
    while True:
        args = cur.args
        last = len(args) - 1
        prefix: list[Term] | None = None
        for i in range(last):
            a = args[i]
            ta = type(a)
            if ta is Atom or ta is int or ta is str or ta is float:
                continue
            r = _resolve(a, fresh, ground)
            if r is not a:
                if prefix is None:
                    prefix = list(args[:last])
                prefix[i] = r
        spine.append((cur, prefix))
        nxt = args[last]
        while type(nxt) is Var:
            ref = nxt.ref
            if ref is None:
                break
            nxt = ref
        if type(nxt) is Struct:
            if ground is not None and ground.get(id(nxt)) is nxt:
                break
            if nxt is tortoise:
                raise CyclicTermError("cannot copy a cyclic term")
            steps += 1
            if steps == power:  # Brent's cycle detection: one identity test per cell
                tortoise = nxt
                power *= 2
                steps = 0
            cur = nxt
            continue
        if type(nxt) is Var:
            copy = fresh.get(nxt)
            if copy is None:
                copy = fresh[nxt] = Var(nxt.name)
            nxt = copy
        break
    result: Term = nxt
    for cell, prefix in reversed(spine):
        raw_last = cell.args[-1]
        if prefix is None and result is raw_last:
            result = cell
        else:
            head = prefix if prefix is not None else cell.args[:-1]
            result = Struct(cell.name, (*head, result))
    return result


def term_variables(t: Term) -> list[Var]:
    """The unbound variables of ``t``, depth-first left to right, each once (a cyclic
    term's too: a compound met again is not walked again)."""
    seen: dict[Var, None] = {}
    stack = [t]
    steps = 0
    walked: set[int] | None = None  # compounds walked, once a walk is long
    while stack:
        steps += 1
        if not steps & WALK_MASK:  # held to the step's limits
            memory.check_limits()
            if walked is None:
                # Long enough to be a cycle: start again, remembering each compound, so
                # the order is the one a walk that remembered from the start gives.
                walked, seen, stack = set(), {}, [t]
                continue
        x = deref(stack.pop())
        if type(x) is Var:
            seen.setdefault(x, None)
        elif type(x) is Struct:
            # every compound, not only those reached through a binding (as compare
            # does): a shared one walked twice could find a variable out of order
            if walked is not None:
                if id(x) in walked:
                    continue
                walked.add(id(x))
            stack.extend(reversed(x.args))
    return list(seen)


# ------------------------------------------------------------ cyclic terms

_LEAVE = object()  # cycle_entries: the compound below it on the stack is left


def cycle_entries(term: Term) -> dict[int, Struct]:
    """The compounds of ``term`` that a depth-first walk reaches again while still
    inside them (the targets of its back edges), by identity; empty when ``term`` is
    acyclic. Replacing each of them by a variable leaves a finite term: every cycle
    holds a back edge."""
    entries: dict[int, Struct] = {}
    term = deref(term)
    if type(term) is not Struct:
        return entries
    done: set[int] = set()
    inside: set[int] = set()
    # a compound to enter, or _LEAVE above the compound being left: no frame objects
    stack: list[Term | object] = [term]
    steps = 0
    while stack:
        steps += 1
        if not steps & WALK_MASK:
            memory.check_limits()
        node = stack.pop()
        if node is _LEAVE:
            key = id(stack.pop())
            inside.discard(key)
            done.add(key)
            continue
        node = cast(Struct, node)
        if id(node) in done:
            continue  # pushed twice (shared), and walked since
        inside.add(id(node))
        stack.append(node)
        stack.append(_LEAVE)
        for arg in reversed(node.args):
            while type(arg) is Var:
                ref = arg.ref
                if ref is None:
                    break
                arg = ref
            if type(arg) is Struct:
                key = id(arg)
                if key in inside:
                    entries[key] = arg
                elif key not in done:
                    stack.append(arg)
    return entries


def is_acyclic(term: Term) -> bool:
    """Whether ``term`` is a finite tree (``acyclic_term/1``)."""
    return not cycle_entries(term)


def factorize(term: Term) -> tuple[Term, list[tuple[Var, Term]]]:
    """``term`` as a finite skeleton and the bindings that make it ``term`` again: each
    compound where a cycle closes becomes a fresh variable ``V``, and ``V = Value`` is
    that compound with the same replacement inside. An acyclic term is its own
    skeleton, with no bindings. Shared sub-terms are copied once."""
    entries = cycle_entries(term)
    if not entries:
        return term, []
    names = {key: Var("_S") for key in entries}
    copies: dict[int, Term] = {}
    skeleton = _rebuild(term, names, copies)
    bindings: list[tuple[Var, Term]] = []
    for key, node in entries.items():
        value = Struct(node.name, tuple(_rebuild(arg, names, copies) for arg in node.args))
        bindings.append((names[key], value))
    return skeleton, bindings


def _rebuild(term: Term, names: dict[int, Var], copies: dict[int, Term]) -> Term:
    """A copy of ``term`` with each cycle entry replaced by its variable. Iterative
    over the last argument; other arguments recurse (as the writer does)."""
    spine: list[Struct] = []
    current = deref(term)
    while type(current) is Struct:
        key = id(current)
        if key in names:
            current = names[key]
            break
        if key in copies:
            current = copies[key]
            break
        spine.append(current)
        current = deref(current.args[-1])
    result: Term = current
    for node in reversed(spine):
        head = tuple(_rebuild(arg, names, copies) for arg in node.args[:-1])
        result = Struct(node.name, (*head, result))
        copies[id(node)] = result
    return result
