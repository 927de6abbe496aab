"""The built-in predicate registry and the context a built-in runs in.

How other packages add predicates (see also ``docs/contracts.md``)::

    from artprof_server.query import Builtins, CallContext, Term

    def register(builtins: Builtins) -> None:
        @builtins.deterministic("object_similarity", 3)
        def object_similarity(ctx: CallContext, a: Term, b: Term, s: Term) -> bool:
            node_a = ctx.to_node(a)           # rdflib node; InstantiationError if unbound
            ...
            return ctx.unify(s, 0.95)         # Python values convert to terms

        @builtins.nondeterministic("select_operator", 4)
        def select_operator(ctx, action, obj, op, score):
            for operator, value in ranking:
                if ctx.unify(op, ctx.from_node(operator)) and ctx.unify(score, value):
                    yield                     # one solution

Semantics:

* Arguments arrive dereferenced (``ctx.deref`` is still safe to call).
* A deterministic built-in returns a truth value; a true result keeps its bindings.
* A nondeterministic built-in is a generator function; each ``yield`` is one solution.
  Before resuming the generator for the next solution the engine undoes every binding
  made since the call (so ``ctx.undo()`` after ``yield`` is unnecessary but harmless).
  If the generator stops, the call fails. A bindings-then-``yield`` generator is fine.
* ``ctx.unify`` is atomic: when it fails it leaves no bindings behind. A candidate that
  needs several unifications and fails half-way keeps the earlier ones until the engine
  backtracks, so either unify one compound per candidate or call ``ctx.undo()`` before
  trying the next (as in the example above).
* Built-ins may raise any :mod:`artprof_server.errors` class; other exceptions are
  reported as :class:`~artprof_server.errors.QueryError` naming the predicate.
* Registering a name/arity twice raises ValueError unless ``replace=True``; the engine's
  control constructs (``,``/2, ``!``/0, ``findall/3``, ...) can never be replaced.
  Registrations made after the engine was built take effect for the next call.

Optional fast path: ``@builtins.enumerator(name, arity)`` attaches to an already
registered nondeterministic built-in a function ``fn(ctx, *args) -> (i, items, convert)
| None`` saying "all solutions bind argument ``i`` (an unbound variable) to
``convert(item)`` for each item, in order, and bind nothing else". ``findall/3``,
``aggregate_all/3`` (count, bag, set) use it to skip the per-solution machinery; return
None when the call's modes do not fit and the generator runs as usual.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, Protocol

from rdflib.term import Node

from artprof_server.query import rdf_terms
from artprof_server.query.cycles import occurs_in
from artprof_server.query.terms import (
    FALSE,
    NIL,
    TRUE,
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
    make_list,
    term_variables,
)

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase
    from artprof_server.query.database import Database
    from artprof_server.query.flags import PrologFlags

__all__ = ["CONTROL", "DET", "NONDET", "Builtins", "CallContext", "Solver"]

CONTROL = 0
DET = 1
NONDET = 2

DeterministicFn = Callable[..., bool]
NondeterministicFn = Callable[..., Iterator[Any]]
# An enumerator's answer: the open argument's position, its values, and the conversion
# of each value to a term (None: the values are terms already).
Enumeration = tuple[int, list[Any], Callable[[Any], Term] | None]
EnumeratorFn = Callable[..., Enumeration | None]


class Builtins:
    """Registry of built-in predicates, keyed by ``(name, arity)``.

    ``table`` maps a key to ``(kind, fn)``; the machine reads it on every call, so later
    registrations are visible at once (dict assignment is atomic). Change it only
    through the methods below.
    """

    def __init__(self) -> None:
        self.table: dict[tuple[str, int], tuple[int, Any]] = {}
        self._enumerators: dict[tuple[str, int], EnumeratorFn] = {}
        self._docs: dict[tuple[str, int], str] = {}

    # -------------------------------------------------------------- register

    def register(
        self,
        name: str,
        arity: int,
        fn: Callable[..., Any],
        *,
        nondeterministic: bool = False,
        replace: bool = False,
    ) -> None:
        """Register ``fn`` as ``name/arity`` (the decorators call this)."""
        key = (name, arity)
        existing = self.table.get(key)
        if existing is not None:
            if existing[0] == CONTROL:
                raise ValueError(f"{name}/{arity} is a control construct and cannot be replaced")
            if not replace:
                raise ValueError(f"built-in {name}/{arity} is already registered")
        self.table[key] = (NONDET if nondeterministic else DET, fn)
        self._enumerators.pop(key, None)
        if fn.__doc__:
            self._docs[key] = fn.__doc__.strip().splitlines()[0]

    def deterministic(
        self, name: str, arity: int, *, replace: bool = False
    ) -> Callable[[DeterministicFn], DeterministicFn]:
        """Decorator: ``fn(ctx, *args) -> bool``."""

        def decorate(fn: DeterministicFn) -> DeterministicFn:
            self.register(name, arity, fn, replace=replace)
            return fn

        return decorate

    def nondeterministic(
        self, name: str, arity: int, *, replace: bool = False
    ) -> Callable[[NondeterministicFn], NondeterministicFn]:
        """Decorator: a generator function ``fn(ctx, *args)`` yielding once per solution."""

        def decorate(fn: NondeterministicFn) -> NondeterministicFn:
            self.register(name, arity, fn, nondeterministic=True, replace=replace)
            return fn

        return decorate

    def enumerator(self, name: str, arity: int) -> Callable[[EnumeratorFn], EnumeratorFn]:
        """Decorator: attach the optional bulk fast path to ``name/arity`` (see module doc)."""

        def decorate(fn: EnumeratorFn) -> EnumeratorFn:
            if (name, arity) not in self.table:
                raise ValueError(f"register {name}/{arity} before its enumerator")
            self._enumerators[(name, arity)] = fn
            return fn

        return decorate

    def add_control(self, name: str, arity: int, opcode: int) -> None:
        """Register a control construct the machine runs itself (``opcode``)."""
        self.table[(name, arity)] = (CONTROL, opcode)

    def enumerator_for(self, key: tuple[str, int]) -> EnumeratorFn | None:
        """The bulk fast path attached to ``key``, if any."""
        return self._enumerators.get(key)

    # ---------------------------------------------------------------- lookup

    def __contains__(self, key: object) -> bool:
        return key in self.table

    def is_builtin(self, name: str, arity: int) -> bool:
        return (name, arity) in self.table

    def indicators(self) -> list[str]:
        """Every registered ``name/arity``, sorted."""
        return sorted(f"{n}/{a}" for n, a in self.table)

    def unregister(self, name: str, arity: int) -> None:
        """Remove a (non-control) built-in; unknown keys are ignored."""
        entry = self.table.get((name, arity))
        if entry is not None and entry[0] != CONTROL:
            del self.table[(name, arity)]
            self._enumerators.pop((name, arity), None)


class Solver(Protocol):
    """What a :class:`CallContext` needs of the machine that runs the query (implemented
    by :class:`artprof_server.query.machine.Machine`)."""

    trail: list[Var]
    output: list[str]
    database: Database
    flags: PrologFlags
    source: str | None
    global_variables: dict[str, Term]

    def unify(self, a: Term, b: Term) -> bool: ...
    def unify_atomic(self, a: Term, b: Term) -> bool: ...
    def can_unify(self, a: Term, b: Term) -> bool: ...
    def undo_to(self, mark: int) -> None: ...
    def sub_solve(self, goal: Term, *, lazy: bool = False) -> Iterator[None]: ...
    def check_limits(self) -> None: ...


class CallContext:
    """What a built-in sees: the knowledge base, the clause database, and term helpers
    bound to the running query's trail. One context per running query (not
    thread-shared)."""

    __slots__ = ("_solver", "can_unify", "kb", "mark", "unify_unguarded")

    def __init__(self, solver: Solver, kb: KnowledgeBase) -> None:
        self._solver = solver
        self.kb = kb
        # trail height when the running nondeterministic built-in was called or last
        # resumed; the machine sets it, undo() goes back to it
        self.mark = 0
        # bound methods stored once: these are on the hot path of =/2, \\=/2, rdf/3
        self.unify_unguarded = solver.unify
        self.can_unify = solver.can_unify

    # ----------------------------------------------------------------- terms

    @staticmethod
    def deref(term: Term) -> Term:
        """Follow bindings to the representative term."""
        return deref(term)

    def unify(self, a: Any, b: Any) -> bool:
        """Unify two terms (Python values are converted with :meth:`to_term`); atomic."""
        if not _is_term(a):
            a = self.to_term(a)
        if not _is_term(b):
            b = self.to_term(b)
        return self._solver.unify_atomic(a, b)

    # unify_unguarded(a, b): unify without undoing partial bindings when it fails; for a
    # built-in whose failure makes the engine backtrack anyway (it undoes them then).
    # can_unify(a, b): whether two terms unify, leaving no bindings.

    def unify_occurs_checked(self, a: Term, b: Term) -> bool:
        """Unify as unify_with_occurs_check/2: fails (its bindings left for the engine to
        undo, as unify_unguarded) when a variable would be bound to a term holding it,
        that is when the unification would close a cycle (terms cyclic before it
        unify as rational trees, as in SWI-Prolog)."""
        # every variable the unification can bind is one of theirs, unbound now
        candidates = [*term_variables(a), *term_variables(b)]
        if not self._solver.unify(a, b):
            return False
        return not any(v.ref is not None and occurs_in(v, v.ref) for v in candidates)

    def undo(self) -> None:
        """In a nondeterministic built-in: undo the bindings made since the call (or the
        last resumption). Deterministic built-ins should test with ``can_unify``."""
        self._solver.undo_to(self.mark)

    def bind(self, var: Var, value: Term) -> None:
        """Bind the unbound variable ``var`` to ``value`` (trailed, so backtracking
        undoes it): the cheapest way for a generator to hand out one candidate."""
        var.ref = value
        self._solver.trail.append(var)

    def to_node(self, term: Term, strict: bool = True) -> Node:
        """The rdflib node for a resource or literal term; InstantiationError if unbound,
        InvalidTerm if it is not one (``strict=False`` skips IRI validation)."""
        return rdf_terms.to_node(term, strict)

    @staticmethod
    def from_node(node: Node) -> Term:
        """The term for an rdflib node (``literal(...)`` for literals)."""
        return rdf_terms.from_node(node)

    def to_term(self, value: Any) -> Term:
        """A Python value as a term: bool -> true/false, int/float as is, str -> a Prolog
        string (wrap text in ``Atom`` for an atom),
        list/tuple -> list, dict -> list of ``Key-Value``, rdflib node -> its term, None ->
        a fresh variable; terms pass through."""
        return to_term(value)

    @staticmethod
    def to_python(term: Term) -> Any:
        """A term as a Python value: atom -> str, number/string as is, list -> list,
        compound -> ``(name, *args)`` tuple, unbound variable -> None."""
        return to_python(term)

    # ------------------------------------------------------------- callbacks

    def solve(self, goal: Term) -> Iterator[None]:
        """Run ``goal`` as a sub-query; yields once per solution with its bindings in place
        (they are undone by backtracking, like any binding). Cut inside is local. For a
        built-in that takes what it needs of every solution before it yields (bagof/3);
        one that yields once per solution of the goal uses :meth:`solutions`."""
        return self._solver.sub_solve(goal)

    def solutions(self, goal: Term) -> Iterator[None]:
        """As :meth:`solve`, for a nondeterministic built-in that yields at each solution
        of ``goal`` (``limit/2``, ``V^Goal``): when the engine backtracks into the
        built-in it keeps the solution's bindings, which the sub-query, resumed, undoes
        itself (with :meth:`solve` a binding made before the sub-query's last choice,
        ``X = 1`` in ``X = 1, member(Y, [a, b])``, was lost at the second solution).
        Bindings the built-in makes after a solution are undone as usual."""
        return self._solver.sub_solve(goal, lazy=True)

    def check_time(self) -> None:
        """Raise QueryTimeout if the running query is past its time limit."""
        self._solver.check_limits()

    @property
    def output(self) -> list[str]:
        """Text written by ``format/1,2`` and ``write/1`` in this query."""
        return self._solver.output

    @property
    def database(self) -> Database:
        """The clause database this query runs against (a consult's private copy while
        its directives run)."""
        return self._solver.database

    @property
    def flags(self) -> PrologFlags:
        """The engine's Prolog flags."""
        return self._solver.flags

    @property
    def global_variables(self) -> dict[str, Term]:
        """nb_setval/2's variables: the running query's own, gone when it ends."""
        return self._solver.global_variables

    @property
    def consult_source(self) -> str | None:
        """The source being consulted while a directive runs, else None."""
        return self._solver.source


def _is_term(value: Any) -> bool:
    t = type(value)
    return t is Atom or t is Var or t is Struct or t is int or t is float or t is str


def to_term(value: Any) -> Term:
    """See :meth:`CallContext.to_term`."""
    t = type(value)
    if t is Atom or t is Var or t is Struct or t is int or t is float or t is str:
        term: Term = value
        return term
    if t is bool:
        return TRUE if value else FALSE
    if isinstance(value, Node):
        return rdf_terms.from_node(value)
    if isinstance(value, str):
        return str.__str__(value)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value)
    if value is None:
        return Var()
    if isinstance(value, list | tuple):
        return make_list([to_term(v) for v in value])
    if isinstance(value, dict):
        return make_list([Struct("-", (to_term(k), to_term(v))) for k, v in value.items()])
    raise TypeError(f"cannot convert {type(value).__name__} to a term")


def to_python(term: Term) -> Any:
    """See :meth:`CallContext.to_python`."""
    term = deref(term)
    if type(term) is Atom:
        return "[]" if term is NIL else term.name
    if type(term) is int or type(term) is float or type(term) is str:
        return term
    if type(term) is Var:
        return None
    if type(term) is Struct:
        items = list_to_python(term)
        if items is not None:
            return [to_python(x) for x in items]
        return (term.name, *(to_python(a) for a in term.args))
    return term
