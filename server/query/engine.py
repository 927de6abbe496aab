"""The solver: an iterative Prolog machine over the knowledge base.

Design (no Python recursion per Prolog call depth):

* A *continuation* is a linked list of frames ``(goal, cut_barrier, next)``; calling a
  clause pushes its body goals in front of the caller's continuation, so a tail call
  costs no memory and ``loop :- loop.`` runs in constant space until the time limit.
* A *choicepoint stack* (a Python list of small lists) records alternatives: remaining
  clauses, the other branch of ``;``, a suspended generator of a nondeterministic
  built-in, or a collector (``findall/3``, ``aggregate_all/3``, ...).
* The *trail* records variables bound while some choicepoint exists; backtracking
  resets them down to the choicepoint's mark. With no choicepoint there is nothing to
  undo, so nothing is trailed (a deterministic recursion does not grow the trail).
* Cut: each frame carries the choicepoint-stack height at the entry of its clause;
  ``!`` truncates the stack to it. ``\\+``, ``call/N``, ``findall/3`` and the condition
  of ``->`` get a fresh barrier, so a cut inside them is local.
* Clauses are stored *compiled*: variables become numbered slots, ground sub-terms are
  shared. A call unifies the head template directly against the goal (head variables
  simply alias the goal's arguments) and builds only the body. First-argument indexing
  picks candidate clauses by the first argument's atom / number / functor.
* The clause database is copy-on-write per predicate: a call takes the current tuple
  of clauses (the logical update view), so consults and ``assertz`` made meanwhile do
  not disturb a running call.
* Knowledge-base built-ins iterate snapshot lists, so graph writes under an open query
  never break it.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator
from itertools import count as _count
from pathlib import Path
from typing import Any

from artprof_server.errors import (
    ArtprofError,
    InstantiationError,
    InvalidInput,
    QueryError,
    QuerySyntaxError,
    QueryTimeout,
    QueryTypeError,
    ResourceLimitExceeded,
    UnknownPredicate,
)
from artprof_server.query import parser as _parser
from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import DET, NONDET, Builtins, CallContext
from artprof_server.query.terms import (
    LIST_FUNCTOR,
    NIL,
    Atom,
    CyclicTermError,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
    make_list,
    resolve,
)
from artprof_server.query.writer import term_to_text

__all__ = ["Engine", "Machine", "Query", "Solution"]

Solution = dict[str, Term]

_ATOMIC = (Atom, int, str, float)
_ATOMIC_TYPES = frozenset(_ATOMIC)  # for set tests over many values at C speed
_FAIL_ATOM = Atom("fail")
_TRUE_ATOM = Atom("true")
_CALL = "call"


# ------------------------------------------------------------------ templates


class Slot:
    """A clause variable in a compiled clause: index into the per-call environment."""

    __slots__ = ("index",)

    def __init__(self, index: int) -> None:
        self.index = index

    def __repr__(self) -> str:
        return f"Slot({self.index})"


class Tmpl:
    """A compound in a compiled clause that contains at least one :class:`Slot`."""

    __slots__ = ("args", "name")

    def __init__(self, name: str, args: tuple[Any, ...]) -> None:
        self.name = name
        self.args = args


def compile_term(term: Term, slots: dict[Var, Slot]) -> Any:
    """A template for ``term``: variables become slots (shared through ``slots``), ground
    parts stay terms. The last argument is walked iteratively (long lists are cheap)."""
    cells: list[tuple[str, list[Any]]] = []
    while True:
        term = deref(term)
        t = type(term)
        if t is Struct:
            args = term.args
            cells.append((term.name, [compile_term(a, slots) for a in args[:-1]]))
            term = args[-1]
            continue
        if t is Var:
            slot = slots.get(term)
            if slot is None:
                slot = slots[term] = Slot(len(slots))
            result: Any = slot
        else:
            result = term
        break
    for name, head in reversed(cells):
        head.append(result)
        if any(type(x) is Slot or type(x) is Tmpl for x in head):
            result = Tmpl(name, tuple(head))
        else:
            result = Struct(name, tuple(head))
    return result


def build(t: Any, env: list[Any]) -> Term:
    """Instantiate a template with the per-call environment (creating fresh variables)."""
    c = t.__class__
    if c is Slot:
        v = env[t.index]
        if v is None:
            v = env[t.index] = Var()
        return v
    if c is Tmpl:
        return Struct(t.name, tuple([build(a, env) for a in t.args]))
    return t


def _index_key(t: Any) -> Any:
    """First-argument index key of a term or template (None: a variable, matches all).
    Keys only need to over-approximate: 1 and 1.0 sharing a bucket is harmless."""
    c = type(t)
    if c is Slot or c is Var:
        return None
    if c is Struct or c is Tmpl:
        return (t.name, len(t.args))
    return t


def _template_depth(t: Any) -> int:
    depth = 0
    stack = [(t, 1)]
    while stack:
        x, d = stack.pop()
        if type(x) is Tmpl:
            depth = max(depth, d)
            stack.extend((a, d + 1) for a in x.args)
    return depth


def _slots_in(t: Any, out: set[int]) -> None:
    stack = [t]
    while stack:
        x = stack.pop()
        if type(x) is Slot:
            out.add(x.index)
        elif type(x) is Tmpl:
            stack.extend(x.args)


_MAX_CODEGEN_DEPTH = 40


def compile_body(
    body: tuple[Any, ...], head_slots: set[int]
) -> Callable[[list[Any], int, Any], Any] | None:
    """Generate a Python function ``f(env, barrier, cont)`` that builds the body goals in
    front of ``cont`` in one call: the hot path of every clause call. Head variables are
    read from ``env`` (head unification set them all); body-only variables are created
    fresh. Returns None for a fact, and falls back to the generic :func:`build` when a
    template is too deep for generated code."""
    if not body:
        return None
    if any(_template_depth(g) > _MAX_CODEGEN_DEPTH for g in body):

        def generic(env: list[Any], barrier: int, cont: Any) -> Any:
            for i in range(len(body) - 1, -1, -1):
                cont = (build(body[i], env), barrier, cont)
            return cont

        return generic
    consts: dict[str, Any] = {"S": Struct, "V": Var}
    body_slots: set[int] = set()
    for goal in body:
        _slots_in(goal, body_slots)
    local = sorted(body_slots - head_slots)

    def expr(t: Any) -> str:
        c = type(t)
        if c is Slot:
            return f"v{t.index}" if t.index not in head_slots else f"e[{t.index}]"
        if c is Tmpl:
            key = f"n{len(consts)}"
            consts[key] = t.name
            return f"S({key}, ({', '.join(expr(a) for a in t.args)},))"
        key = f"k{len(consts)}"
        consts[key] = t
        return key

    code = ["def body(e, B, cont):"]
    for i in local:
        code.append(f"    v{i} = V()")
    conts = "cont"
    for goal in reversed(body):
        conts = f"({expr(goal)}, B, {conts})"
    code.append(f"    return {conts}")
    namespace = dict(consts)
    exec("\n".join(code), namespace)
    return namespace["body"]


class Clause:
    """A compiled clause: head argument templates, body goal templates, variable count,
    and the generated body builder."""

    __slots__ = (
        "body", "body_fn", "head_args", "key", "line", "nvars", "source", "term",
    )  # fmt: skip

    def __init__(
        self,
        head_args: tuple[Any, ...],
        body: tuple[Any, ...],
        nvars: int,
        source: str,
        term: Term,
        line: int | None = None,
    ) -> None:
        self.head_args = head_args
        self.body = body
        self.nvars = nvars
        self.source = source
        self.term = term  # the clause as a term (for retract/1 and listing)
        self.line = line
        self.key = _index_key(head_args[0]) if head_args else None
        head_slots: set[int] = set()
        for arg in head_args:
            _slots_in(arg, head_slots)
        self.body_fn = compile_body(body, head_slots)


def _flatten_conjunction(body: Term, out: list[Term]) -> None:
    stack = [body]
    while stack:
        goal = deref(stack.pop())
        if type(goal) is Struct and goal.name == "," and len(goal.args) == 2:
            stack.append(goal.args[1])
            stack.append(goal.args[0])
        elif goal is _TRUE_ATOM and out:
            continue
        else:
            out.append(goal)


def clause_parts(term: Term) -> tuple[Term, Term]:
    """``Head :- Body`` split into head and body (``true`` for a fact)."""
    term = deref(term)
    if type(term) is Struct and term.name == ":-" and len(term.args) == 2:
        return deref(term.args[0]), deref(term.args[1])
    return term, _TRUE_ATOM


def compile_clause(term: Term, source: str, line: int | None = None) -> Clause:
    """Compile ``Head :- Body`` or a fact; raises InvalidInput for a non-callable head."""
    head, body = clause_parts(term)
    if type(head) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated (clause head)")
    if type(head) is not Atom and type(head) is not Struct:
        raise QueryTypeError(
            f"Type error: `callable' expected, found `{term_to_text(head, True)}' (clause head)"
        )
    slots: dict[Var, Slot] = {}
    head_args = tuple(compile_term(a, slots) for a in head.args) if type(head) is Struct else ()
    goals: list[Term] = []
    _flatten_conjunction(body, goals)
    if goals == [_TRUE_ATOM]:
        goals = []
    body_templates = []
    for goal in goals:
        if type(goal) is Var:
            goal = Struct(_CALL, (goal,))
        elif type(goal) not in (Atom, Struct):
            raise QueryTypeError(
                f"Type error: `callable' expected, found `{term_to_text(goal, True)}' (clause body)"
            )
        body_templates.append(compile_term(goal, slots))
    stored = resolve(term)
    return Clause(head_args, tuple(body_templates), len(slots), source, stored, line)


def indicator(key: tuple[str, int]) -> str:
    return f"{key[0]}/{key[1]}"


class Pred:
    """A user predicate: an immutable tuple of clauses plus flags. Replaced, never
    mutated (copy-on-write), so a running call keeps the clauses it started with."""

    __slots__ = ("_index", "_var_clauses", "clauses", "dynamic", "key", "library", "sources")

    def __init__(
        self,
        key: tuple[str, int],
        clauses: tuple[Clause, ...],
        dynamic: bool = False,
        library: bool = False,
        sources: frozenset[str] = frozenset(),
    ) -> None:
        self.key = key
        self.clauses = clauses
        self.dynamic = dynamic
        self.library = library
        self.sources = sources | frozenset(c.source for c in clauses)
        self._index: dict[Any, tuple[Clause, ...]] | None = None
        self._var_clauses: tuple[Clause, ...] = ()

    def with_clauses(self, clauses: tuple[Clause, ...], dynamic: bool | None = None) -> Pred:
        return Pred(
            self.key,
            clauses,
            self.dynamic if dynamic is None else dynamic,
            self.library,
            frozenset(c.source for c in clauses) | (self.sources if self.dynamic else frozenset()),
        )

    def select(self, args: tuple[Term, ...]) -> tuple[Clause, ...]:
        """Candidate clauses for a call (first-argument indexing)."""
        clauses = self.clauses
        if len(clauses) < 2:
            return clauses
        first = args[0]
        while type(first) is Var:
            ref = first.ref
            if ref is None:
                return clauses
            first = ref
        index = self._index
        if index is None:
            index = self._build_index()
        t = type(first)
        found = index.get((first.name, len(first.args)) if t is Struct else first)
        return found if found is not None else self._var_clauses

    def _build_index(self) -> dict[Any, tuple[Clause, ...]]:
        keys = {c.key for c in self.clauses if c.key is not None}
        index = {
            # 1 and 1.0 share a bucket (equal dict keys): a superset, unification decides
            k: tuple(c for c in self.clauses if c.key is None or c.key == k)
            for k in keys
        }
        self._var_clauses = tuple(c for c in self.clauses if c.key is None)
        self._index = index
        return index


class _DB:
    """Holder of the current predicate table; swapping ``preds`` publishes a consult."""

    __slots__ = ("preds",)

    def __init__(self, preds: dict[tuple[str, int], Pred]) -> None:
        self.preds = preds


# ------------------------------------------------------------ machine goals


class _CutTo:
    """Internal goal: cut the choicepoint stack back to ``height``."""

    __slots__ = ("height",)

    def __init__(self, height: int) -> None:
        self.height = height


class _SoftCut:
    """Internal goal of ``*->``: disable the else-branch choicepoint at ``height``."""

    __slots__ = ("cp",)

    def __init__(self, cp: list[Any]) -> None:
        self.cp = cp


class _Collect:
    """Internal goal: record one solution in the collector choicepoint ``cp``."""

    __slots__ = ("cp",)

    def __init__(self, cp: list[Any]) -> None:
        self.cp = cp


class _PopCatch:
    """Internal goal run when a catch/3 goal exits (marks the catcher as exited)."""

    __slots__ = ("cp",)

    def __init__(self, cp: list[Any]) -> None:
        self.cp = cp


# control opcodes
(
    OP_CONJ, OP_TRUE, OP_FAIL, OP_CUT, OP_OR, OP_ITE, OP_SOFT, OP_NOT, OP_CALL,
    OP_FINDALL, OP_FINDALL4, OP_FORALL, OP_AGGREGATE, OP_ONCE, OP_IGNORE, OP_MODULE,
    OP_CATCH, OP_THROW, OP_LAMBDA,
) = range(19)  # fmt: skip

# choicepoint kinds; every choicepoint is a list whose item 1 is its trail mark
CP_CLAUSES, CP_OR, CP_GEN, CP_COLLECT, CP_BARRIER, CP_BOTTOM, CP_CATCH = range(7)

# collector kinds
COL_FINDALL, COL_COUNT, COL_SUM, COL_MAX, COL_MIN, COL_BAG, COL_SET, COL_MAXW, COL_MINW = range(9)

_FAIL = object()  # "no continuation": the machine has no more solutions
_REDO = object()  # "backtrack first": resume after a returned solution

_CONTROL_TABLE: list[tuple[str, int, int]] = [
    (",", 2, OP_CONJ), ("true", 0, OP_TRUE), ("otherwise", 0, OP_TRUE),
    ("fail", 0, OP_FAIL), ("false", 0, OP_FAIL), ("!", 0, OP_CUT), (";", 2, OP_OR),
    ("|", 2, OP_OR), ("->", 2, OP_ITE), ("*->", 2, OP_SOFT), ("\\+", 1, OP_NOT),
    ("not", 1, OP_NOT), ("findall", 3, OP_FINDALL), ("findall", 4, OP_FINDALL4),
    ("forall", 2, OP_FORALL), ("aggregate_all", 3, OP_AGGREGATE), ("once", 1, OP_ONCE),
    ("ignore", 1, OP_IGNORE), (":", 2, OP_MODULE), ("catch", 3, OP_CATCH),
    ("throw", 1, OP_THROW),
] + [(_CALL, n, OP_CALL) for n in range(1, 9)] + [
    (">>", n, OP_LAMBDA) for n in range(2, 10)
]  # fmt: skip

# goal arguments that are themselves goals, for the static unknown-predicate check:
# key -> (indices of goal arguments, extra arity added to the goal)
_META_ARGS: dict[tuple[str, int], tuple[tuple[int, ...], int]] = {
    (",", 2): ((0, 1), 0), (";", 2): ((0, 1), 0), ("|", 2): ((0, 1), 0),
    ("->", 2): ((0, 1), 0), ("*->", 2): ((0, 1), 0), ("\\+", 1): ((0,), 0),
    ("not", 1): ((0,), 0), ("findall", 3): ((1,), 0), ("findall", 4): ((1,), 0),
    ("forall", 2): ((0, 1), 0), ("aggregate_all", 3): ((1,), 0), ("once", 1): ((0,), 0),
    ("ignore", 1): ((0,), 0), ("catch", 3): ((0, 2), 0), ("call", 1): ((0,), 0),
}  # fmt: skip

_gensym = _count()


class _Thrown(QueryError):
    """Carrier of a ``throw/1`` ball inside the machine (never escapes a query: an
    uncaught ball is reported as a plain QueryError)."""


def error_term(exc: ArtprofError) -> Term:
    """The ball a Prolog ``catch/3`` sees for a core error: ``error(Code, Message)``."""
    ball = exc.details.get("ball") if isinstance(exc, _Thrown) else None
    if ball is not None:
        return ball
    return Struct("error", (Atom(exc.code), Atom(exc.message)))


class Machine:
    """One resolution run: continuation, choicepoints, trail. Used by one thread at a
    time. ``sub`` machines (``CallContext.solve``) share their parent's trail and keep a
    bottom choicepoint so that every binding they make is trailed."""

    CHECK_EVERY = 512

    def __init__(
        self,
        engine: Engine,
        goal: Term,
        *,
        time_limit: float | None,
        max_trail: int,
        dbh: _DB | None = None,
        trail: list[Var] | None = None,
        parent: Machine | None = None,
    ) -> None:
        self.engine = engine
        self.builtins = engine.builtins
        self.dbh = dbh if dbh is not None else engine._dbh
        self.trail: list[Var] = trail if trail is not None else []
        self.cps: list[list[Any]] = []
        self.sub = parent is not None
        if self.sub:
            self.cps.append([CP_BOTTOM, len(self.trail)])
        self.cont: Any = (goal, len(self.cps), None)
        self.started = False
        self.time_limit = time_limit
        self.deadline: float | None = parent.deadline if parent is not None else None
        self.max_trail = max_trail
        self.ctx = CallContext(self)
        self.output: list[str] = parent.output if parent is not None else []
        self.parent = parent
        # id -> term for lists the engine built ground (atoms only): resolving a solution
        # can return them as they are instead of walking them
        self.ground: dict[int, Term] = parent.ground if parent is not None else {}
        # the consult source a directive runs for (dynamic/1 records it), else None
        self.source: str | None = parent.source if parent is not None else None

    # ----------------------------------------------------------- public

    def next(self) -> bool:
        """Find the next solution; False when there are no more."""
        if not self.started:
            self.started = True
            cont = self.cont
        else:
            cont = _REDO
        if cont is _FAIL:
            return False
        return self._run(cont)

    def check_limits(self) -> None:
        if self.deadline is not None and time.monotonic() > self.deadline:
            limit = self._limit_for_message()
            raise QueryTimeout(
                f"time limit exceeded: the query ran longer than {limit:g} s",
                time_limit=limit,
            )
        if len(self.trail) > self.max_trail:
            raise ResourceLimitExceeded(
                f"the query holds more than {self.max_trail} bindings (max_trail)",
                max_trail=self.max_trail,
            )

    def _limit_for_message(self) -> float:
        machine: Machine | None = self
        while machine is not None:
            if machine.time_limit is not None:
                return machine.time_limit
            machine = machine.parent
        return 0.0

    # -------------------------------------------------------- unification

    def unify(self, a: Term, b: Term) -> bool:
        """Unify, trailing bindings when a choicepoint could need them undone. Not atomic:
        on failure partial bindings stay until the caller backtracks."""
        trail = self.trail if self.cps else None
        stack: list[tuple[Term, Term]] | None = None
        budget = 100_000  # cyclic terms make unification endless: check limits now and then
        while True:
            budget -= 1
            if not budget:
                budget = 100_000
                self.check_limits()
            while type(a) is Var:
                r = a.ref
                if r is None:
                    break
                a = r
            while type(b) is Var:
                r = b.ref
                if r is None:
                    break
                b = r
            if a is not b:
                ta = type(a)
                if ta is Var:
                    a.ref = b
                    if trail is not None:
                        trail.append(a)
                elif type(b) is Var:
                    b.ref = a
                    if trail is not None:
                        trail.append(b)
                elif ta is Struct:
                    if type(b) is not Struct:
                        return False
                    aa = a.args
                    ba = b.args
                    if a.name != b.name or len(aa) != len(ba):
                        return False
                    n = len(aa) - 1
                    if n:
                        if stack is None:
                            stack = []
                        for i in range(n - 1, -1, -1):
                            stack.append((aa[i], ba[i]))
                    a = aa[n]
                    b = ba[n]
                    continue
                elif ta is not type(b) or ta is Atom or a != b:
                    return False
            if not stack:
                return True
            a, b = stack.pop()

    def unify_atomic(self, a: Term, b: Term) -> bool:
        """Unify leaving no bindings behind on failure (for built-ins)."""
        trail = self.trail
        mark = len(trail)
        had_cps = bool(self.cps)
        if not had_cps:
            # force trailing for the duration of this unification
            self.cps.append([CP_BARRIER, mark])
        try:
            ok = self.unify(a, b)
        finally:
            if not had_cps:
                self.cps.pop()
        if not ok:
            self.undo_to(mark)
        elif not had_cps:
            del trail[mark:]
        return ok

    def can_unify(self, a: Term, b: Term) -> bool:
        """Whether ``a`` and ``b`` unify, leaving no bindings either way (``\\=/2``)."""
        mark = len(self.trail)
        self.cps.append([CP_BARRIER, mark])
        try:
            return self.unify(a, b)
        finally:
            self.cps.pop()
            self.undo_to(mark)

    def undo_to(self, mark: int) -> None:
        trail = self.trail
        if len(trail) > mark:
            for v in trail[mark:]:
                v.ref = None
            del trail[mark:]

    # ------------------------------------------------------------- clauses

    def _try_clause(self, clause: Clause, args: tuple[Term, ...], nxt: Any, barrier: int) -> Any:
        """Unify the clause head with the call; the new continuation, or _FAIL."""
        env: list[Any] = [None] * clause.nvars
        unify = self.unify
        for tpl, arg in zip(clause.head_args, args, strict=False):
            c = tpl.__class__
            if c is Slot:
                i = tpl.index
                v = env[i]
                if v is None:
                    env[i] = arg
                elif not unify(v, arg):
                    return _FAIL
            elif c is Tmpl:
                if not self._unify_template(tpl, arg, env):
                    return _FAIL
            else:
                while type(arg) is Var:
                    r = arg.ref
                    if r is None:
                        break
                    arg = r
                if arg is tpl:
                    continue
                if type(arg) is Var:
                    arg.ref = tpl
                    if self.cps:
                        self.trail.append(arg)
                    continue
                if c is Atom or not unify(tpl, arg):
                    return _FAIL
        body_fn = clause.body_fn
        if body_fn is None:
            return nxt
        return body_fn(env, barrier, nxt)

    def _unify_template(self, tpl: Tmpl, term: Term, env: list[Any]) -> bool:
        while type(term) is Var:
            r = term.ref
            if r is None:
                term.ref = build(tpl, env)
                if self.cps:
                    self.trail.append(term)
                return True
            term = r
        if type(term) is not Struct or term.name != tpl.name or len(term.args) != len(tpl.args):
            return False
        for sub, arg in zip(tpl.args, term.args, strict=True):
            c = sub.__class__
            if c is Slot:
                v = env[sub.index]
                if v is None:
                    env[sub.index] = arg
                elif not self.unify(v, arg):
                    return False
            elif c is Tmpl:
                if not self._unify_template(sub, arg, env):
                    return False
            elif not self.unify(sub, arg):
                return False
        return True

    # ------------------------------------------------------------ backtrack

    def _backtrack(self) -> Any:
        """Resume the newest alternative; the continuation to run, or _FAIL."""
        cps = self.cps
        trail = self.trail
        while cps:
            cp = cps[-1]
            mark = cp[1]
            if len(trail) > mark:
                for v in trail[mark:]:
                    v.ref = None
                del trail[mark:]
            kind = cp[0]
            if kind == CP_CLAUSES:
                # [kind, mark, args, nxt, clauses, index, barrier]
                clauses = cp[4]
                i = cp[5]
                if i + 1 >= len(clauses):
                    cps.pop()
                else:
                    cp[5] = i + 1
                cont = self._try_clause(clauses[i], cp[2], cp[3], cp[6])
                if cont is not _FAIL:
                    return cont
                continue
            if kind == CP_GEN:
                # [kind, mark, generator, nxt]
                self.ctx._mark = mark
                try:
                    next(cp[2])
                except StopIteration:
                    if cps and cps[-1] is cp:
                        cps.pop()
                    continue
                except ArtprofError:
                    raise
                except Exception as exc:
                    raise _internal(exc, "a built-in") from exc
                return cp[3]
            if kind == CP_OR:
                # [kind, mark, alternative goal, barrier, nxt]
                cps.pop()
                return (cp[2], cp[3], cp[4])
            if kind == CP_COLLECT:
                cps.pop()
                result = self._finish_collect(cp)
                if result is not None and self.unify(cp[5], result):
                    return cp[2]
                continue
            if kind == CP_BOTTOM:
                return _FAIL
            cps.pop()  # barrier, disabled soft-cut branch, exited catch frame
        return _FAIL

    # ------------------------------------------------------------ collectors

    def _collect(self, cp: list[Any]) -> None:
        kind = cp[3]
        if kind == COL_COUNT:
            cp[6] += 1
        elif kind in (COL_FINDALL, COL_BAG, COL_SET):
            template = cp[4]
            while type(template) is Var:
                r = template.ref
                if r is None:
                    break
                template = r
            cp[6].append(
                template if type(template) in (Atom, int, str, float) else resolve(template)
            )
        elif kind in (COL_SUM, COL_MAX, COL_MIN):
            cp[6].append(evaluate(cp[4]))
        else:  # max/min with witness: template is Expr-Witness pair
            expr, witness = cp[4]
            cp[6].append((evaluate(expr), resolve(witness)))

    def _finish_collect(self, cp: list[Any]) -> Term | None:
        kind = cp[3]
        acc = cp[6]
        if kind == COL_COUNT:
            return acc
        if kind in (COL_FINDALL, COL_BAG):
            result = make_list(acc, cp[7])
            if cp[7] is NIL and len(acc) > 64 and _ATOMIC_TYPES.issuperset(map(type, acc)):
                self.ground[id(result)] = result
            return result
        if kind == COL_SET:
            return make_list(sort_unique(acc))
        if kind == COL_SUM:
            total: int | float = 0
            for v in acc:
                total += v
            return total
        if not acc:
            return None
        if kind in (COL_MAX, COL_MIN):
            best = acc[0]
            for v in acc[1:]:
                if (v > best) if kind == COL_MAX else (v < best):
                    best = v
            return best
        best_v, best_w = acc[0]
        for v, w in acc[1:]:
            if (v > best_v) if kind == COL_MAXW else (v < best_v):
                best_v, best_w = v, w
        return Struct("max" if kind == COL_MAXW else "min", (best_v, best_w))

    def _start_collect(
        self, kind: int, template: Any, goal: Term, result: Term, nxt: Any, tail: Term = NIL
    ) -> Any:
        """Begin a findall/aggregate: fast path via an enumerator, else a collector
        choicepoint below the goal. Returns the continuation."""
        fast = self._fast_collect(kind, template, goal, tail)
        if fast is not None:
            if fast is _FAIL or not self.unify(result, fast):
                return self._backtrack()
            return nxt
        acc: Any = 0 if kind == COL_COUNT else []
        cp = [CP_COLLECT, len(self.trail), nxt, kind, template, result, acc, tail]
        self.cps.append(cp)
        return (goal, len(self.cps), (_Collect(cp), 0, None))

    def _fast_collect(self, kind: int, template: Any, goal: Term, tail: Term) -> Any:
        if kind not in (COL_FINDALL, COL_COUNT, COL_BAG, COL_SET):
            return None
        goal = deref(goal)
        if type(goal) is not Struct:
            return None
        enum = self.builtins._enumerators.get((goal.name, len(goal.args)))
        if enum is None:
            return None
        args = tuple(deref(a) for a in goal.args)
        found = enum(self.ctx, *args)
        if found is None:
            return None
        position, items, convert = found
        if kind == COL_COUNT:
            return len(items)
        if deref(template) is not args[position]:
            return None
        values = items if convert is None else list(map(convert, items))
        if kind == COL_SET:
            values = sort_unique(values)
        result = make_list(values, tail)
        if tail is NIL and _ATOMIC_TYPES.issuperset(map(type, values)):
            self.ground[id(result)] = result
        return result

    # ------------------------------------------------------------ sub-solve

    def sub_solve(self, goal: Term) -> Iterator[None]:
        machine = Machine(
            self.engine,
            goal,
            time_limit=None,
            max_trail=self.max_trail,
            dbh=self.dbh,
            trail=self.trail,
            parent=self,
        )
        machine.deadline = self.deadline
        while machine.next():
            yield None

    # ---------------------------------------------------------------- run

    def _run(self, cont: Any) -> bool:
        cps = self.cps
        trail = self.trail
        table = self.builtins._table
        dbh = self.dbh
        ctx = self.ctx
        check_every = self.CHECK_EVERY
        steps = 0
        while True:
            try:
                while True:
                    if cont is None:
                        self.cont = None
                        if len(trail) > self.max_trail:
                            self.check_limits()
                        return True
                    if cont is _FAIL:
                        self.cont = _FAIL
                        return False
                    if cont is _REDO:
                        cont = self._backtrack()
                        continue
                    goal, cb, nxt = cont
                    steps += 1
                    if steps >= check_every:
                        steps = 0
                        self.check_limits()
                    t = type(goal)
                    if t is Struct:
                        args = goal.args
                        key = (goal.name, len(args))
                    elif t is Atom:
                        args = ()
                        key = (goal.name, 0)
                    elif t is _CutTo:
                        del cps[goal.height :]
                        if not cps and not self.sub:
                            trail.clear()
                        cont = nxt
                        continue
                    elif t is _Collect:
                        self._collect(goal.cp)
                        cont = self._backtrack()
                        continue
                    elif t is _SoftCut or t is _PopCatch:
                        goal.cp[0] = CP_BARRIER
                        cont = nxt
                        continue
                    elif t is Var:
                        target = deref(goal)
                        if type(target) is Var:
                            raise InstantiationError(
                                "Arguments are not sufficiently instantiated (goal)"
                            )
                        cont = (target, len(cps), nxt)
                        continue
                    else:
                        raise QueryTypeError(
                            f"Type error: `callable' expected, found `{term_to_text(goal, True)}'",
                            expected="callable",
                        )
                    entry = table.get(key)
                    if entry is not None:
                        kind = entry[0]
                        if kind == DET:
                            n = len(args)
                            if n == 2:
                                a0, a1 = args
                                if type(a0) is Var:
                                    a0 = deref(a0)
                                if type(a1) is Var:
                                    a1 = deref(a1)
                                ok = entry[1](ctx, a0, a1)
                            elif n == 0:
                                ok = entry[1](ctx)
                            else:
                                ok = entry[1](ctx, *[deref(a) for a in args])
                            cont = nxt if ok else self._backtrack()
                            continue
                        if kind == NONDET:
                            gen = entry[1](ctx, *[deref(a) for a in args])
                            if gen is True or gen is False:  # a plain function registered
                                cont = nxt if gen else self._backtrack()
                                continue
                            mark = len(trail)
                            cp = [CP_GEN, mark, gen, nxt]
                            cps.append(cp)
                            ctx._mark = mark
                            try:
                                next(gen)
                            except StopIteration:
                                if cps and cps[-1] is cp:
                                    cps.pop()
                                cont = self._backtrack()
                                continue
                            cont = nxt
                            continue
                        op = entry[1]
                        # the commonest control constructs inline, the rest in _control
                        if op == OP_CONJ:
                            cont = (args[0], cb, (args[1], cb, nxt))
                        elif op == OP_TRUE:
                            cont = nxt
                        else:
                            cont = self._control(op, goal, args, cb, nxt)
                        continue
                    pred = dbh.preds.get(key)
                    if pred is None:
                        raise UnknownPredicate(key[0], key[1])
                    clauses = pred.select(args)
                    if not clauses:
                        cont = self._backtrack()
                        continue
                    barrier = len(cps)
                    if len(clauses) > 1:
                        cps.append([CP_CLAUSES, len(trail), args, nxt, clauses, 1, barrier])
                    cont = self._try_clause(clauses[0], args, nxt, barrier)
                    if cont is _FAIL:
                        cont = self._backtrack()
            except ArtprofError as exc:
                cont = self._handle_error(exc)
                if cont is None:
                    raise
            except (RecursionError, CyclicTermError):
                exc2 = ResourceLimitExceeded("a term is cyclic or nested too deeply to process")
                cont = self._handle_error(exc2)
                if cont is None:
                    raise exc2 from None
            except Exception as exc:  # a bug in a built-in must not kill the server
                exc3 = _internal(exc, "a built-in")
                cont = self._handle_error(exc3)
                if cont is None:
                    raise exc3 from exc

    def _handle_error(self, exc: ArtprofError) -> Any:
        """Unwind to the newest catch/3 whose catcher unifies with the error's ball;
        the recovery continuation, or None (the error propagates)."""
        cps = self.cps
        ball = None
        while cps:
            cp = cps.pop()
            self.undo_to(cp[1])
            if cp[0] == CP_CATCH:
                if ball is None:
                    ball = resolve(error_term(exc))
                # [kind, mark, catcher, recovery, barrier, nxt]
                if self.unify(cp[2], ball):
                    return (cp[3], cp[4], cp[5])
                self.undo_to(cp[1])
            elif cp[0] == CP_BOTTOM:
                cps.append(cp)
                return None
        return None

    def _control(self, op: int, goal: Term, args: tuple[Term, ...], cb: int, nxt: Any) -> Any:
        cps = self.cps
        if op == OP_CONJ:
            return (args[0], cb, (args[1], cb, nxt))
        if op == OP_TRUE:
            return nxt
        if op == OP_FAIL:
            return self._backtrack()
        if op == OP_CUT:
            del cps[cb:]
            if not cps and not self.sub:
                self.trail.clear()
            return nxt
        if op == OP_OR:
            left = deref(args[0])
            if type(left) is Struct and len(left.args) == 2:
                if left.name == "->":
                    h = len(cps)
                    cps.append([CP_OR, len(self.trail), args[1], cb, nxt])
                    return (left.args[0], h + 1, (_CutTo(h), cb, (left.args[1], cb, nxt)))
                if left.name == "*->":
                    h = len(cps)
                    cp = [CP_OR, len(self.trail), args[1], cb, nxt]
                    cps.append(cp)
                    return (left.args[0], h + 1, (_SoftCut(cp), cb, (left.args[1], cb, nxt)))
            cps.append([CP_OR, len(self.trail), args[1], cb, nxt])
            return (left, cb, nxt)
        if op == OP_ITE:
            h = len(cps)
            cps.append([CP_BARRIER, len(self.trail)])
            return (args[0], h + 1, (_CutTo(h), cb, (args[1], cb, nxt)))
        if op == OP_SOFT:
            return (args[0], len(cps), (args[1], cb, nxt))
        if op == OP_NOT:
            h = len(cps)
            cps.append([CP_OR, len(self.trail), _TRUE_ATOM, cb, nxt])
            return (args[0], h + 1, (_CutTo(h), cb, (_FAIL_ATOM, cb, nxt)))
        if op == OP_CALL:
            target = deref(args[0])
            if len(args) > 1:
                target = add_args(target, args[1:])
            elif type(target) is Var:
                raise InstantiationError("Arguments are not sufficiently instantiated (call/1)")
            return (target, len(cps), nxt)
        if op == OP_ONCE:
            h = len(cps)
            cps.append([CP_BARRIER, len(self.trail)])
            return (args[0], h + 1, (_CutTo(h), cb, nxt))
        if op == OP_IGNORE:
            h = len(cps)
            cps.append([CP_OR, len(self.trail), _TRUE_ATOM, cb, nxt])
            return (args[0], h + 1, (_CutTo(h), cb, nxt))
        if op == OP_FINDALL:
            return self._start_collect(COL_FINDALL, args[0], args[1], args[2], nxt)
        if op == OP_FINDALL4:
            return self._start_collect(COL_FINDALL, args[0], args[1], args[2], nxt, args[3])
        if op == OP_FORALL:
            test = Struct("\\+", (Struct(",", (args[0], Struct("\\+", (args[1],)))),))
            return (test, cb, nxt)
        if op == OP_AGGREGATE:
            return self._aggregate(args, nxt)
        if op == OP_MODULE:
            # module-qualified goal: modules are not modelled, run the goal itself
            return (args[1], cb, nxt)
        if op == OP_CATCH:
            h = len(cps)
            cp = [CP_CATCH, len(self.trail), args[1], args[2], cb, nxt]
            cps.append(cp)
            return (args[0], h + 1, (_PopCatch(cp), cb, nxt))
        if op == OP_LAMBDA:
            goal_to_run = lambda_goal(args)
            return (goal_to_run, len(cps), nxt)
        if op == OP_THROW:
            ball = deref(args[0])
            if type(ball) is Var:
                raise InstantiationError("Arguments are not sufficiently instantiated (throw/1)")
            ball = resolve(ball)
            raise _Thrown(
                f"Unhandled exception: {term_to_text(ball, quoted=True, max_depth=10)}",
                ball=ball,
            )
        raise QueryError(f"unknown control construct {term_to_text(goal)}")

    def _aggregate(self, args: tuple[Term, ...], nxt: Any) -> Any:
        spec = deref(args[0])
        goal = args[1]
        result = args[2]
        if type(spec) is Atom and spec.name == "count":
            return self._start_collect(COL_COUNT, None, goal, result, nxt)
        if type(spec) is Struct and len(spec.args) == 1:
            name = spec.name
            kinds = {
                "count": COL_COUNT, "sum": COL_SUM, "max": COL_MAX, "min": COL_MIN,
                "bag": COL_BAG, "set": COL_SET,
            }  # fmt: skip
            if name in kinds:
                return self._start_collect(kinds[name], spec.args[0], goal, result, nxt)
        if type(spec) is Struct and len(spec.args) == 2 and spec.name in ("max", "min"):
            kind = COL_MAXW if spec.name == "max" else COL_MINW
            return self._start_collect(kind, spec.args, goal, result, nxt)
        if type(spec) is Var:
            raise InstantiationError(
                "Arguments are not sufficiently instantiated (aggregate_all/3)"
            )
        raise QueryTypeError(
            f"Domain error: `aggregate_spec' expected, found `{term_to_text(spec, True)}'",
            expected="aggregate_spec",
        )


def _internal(exc: Exception, where: str) -> QueryError:
    return QueryError(f"internal error in {where}: {type(exc).__name__}: {exc}")


def lambda_goal(args: tuple[Term, ...]) -> Term:
    """The goal a yall lambda ``Free/[X1,...]>>Body`` called with extra arguments runs.

    As in SWI's yall, the lambda is copied before the call except for the variables of
    ``Free``, so bindings made inside do not leak out through non-free variables.
    """
    params, body = deref(args[0]), args[1]
    extra = args[2:]
    free: Term | None = None
    if type(params) is Struct and params.name == "/" and len(params.args) == 2:
        free, params = params.args[0], deref(params.args[1])
    keep: dict[Var, Var] = {}
    if free is not None:
        from artprof_server.query.library import term_variables

        keep = {v: v for v in term_variables(free)}
    copied = resolve(Struct(">>", (params, body)), keep)
    params, body = deref(copied.args[0]), copied.args[1]
    items = list_to_python(params) if params is not NIL else []
    if items is None:
        raise QueryTypeError(
            f"Type error: `lambda_parameters' expected, found `{term_to_text(params, True)}'"
        )
    goals: list[Term] = []
    for param, value in zip(items, extra, strict=False):
        goals.append(Struct("=", (param, value)))
    target = body if len(extra) <= len(items) else add_args(body, extra[len(items) :])
    for goal in reversed(goals):
        target = Struct(",", (goal, target))
    return target


def add_args(goal: Term, extra: tuple[Term, ...]) -> Term:
    """``call/N``: the goal with ``extra`` arguments appended."""
    goal = deref(goal)
    if type(goal) is Atom:
        return Struct(goal.name, tuple(extra))
    if type(goal) is Struct:
        return Struct(goal.name, goal.args + tuple(extra))
    if type(goal) is Var:
        raise InstantiationError("Arguments are not sufficiently instantiated (call/N)")
    raise QueryTypeError(
        f"Type error: `callable' expected, found `{term_to_text(goal, True)}'",
        expected="callable",
    )


def sort_unique(items: list[Term]) -> list[Term]:
    """Standard order, duplicates (``==``) removed (``sort/2``)."""
    from functools import cmp_to_key

    from artprof_server.query.order import compare

    ordered = sorted(items, key=cmp_to_key(compare))
    out: list[Term] = []
    for item in ordered:
        if not out or compare(out[-1], item) != 0:
            out.append(item)
    return out


# ------------------------------------------------------------------- query


class Query:
    """An open query: solutions on demand. One thread at a time; close() is idempotent.

    ``next_solution`` returns a dict from variable names (except those starting with
    ``_``) to resolved terms (bindings substituted, remaining variables fresh), or None
    when there are no more solutions. An error closes the query and propagates.
    """

    def __init__(
        self,
        engine: Engine,
        goal: Term,
        variables: dict[str, Var],
        time_limit: float | None,
        text: str | None = None,
    ) -> None:
        self.engine = engine
        self.text = text
        self.goal = goal
        self.variables = {n: v for n, v in variables.items() if not n.startswith("_")}
        self.time_limit = time_limit
        self._machine: Machine | None = Machine(
            engine, goal, time_limit=time_limit, max_trail=engine.max_trail
        )
        self._exhausted = False
        self.solutions_returned = 0

    @property
    def closed(self) -> bool:
        return self._machine is None

    @property
    def output(self) -> list[str]:
        """Text written by ``format/1,2`` / ``write/1`` so far."""
        return self._machine.output if self._machine is not None else []

    def next_solution(self, time_limit: float | None = None) -> Solution | None:
        """The next solution, or None. ``time_limit`` (seconds) overrides the query's
        limit for this call; the limit counts from the start of this call."""
        machine = self._machine
        if machine is None or self._exhausted:
            return None
        limit = time_limit if time_limit is not None else self.time_limit
        machine.time_limit = limit
        machine.deadline = time.monotonic() + limit if limit is not None else None
        try:
            found = machine.next()
        except _Thrown as exc:
            self.close()
            raise QueryError(exc.message, ball=term_to_text(exc.details["ball"], True)) from None
        except BaseException:
            self.close()
            raise
        if not found:
            self._exhausted = True
            self.close()
            return None
        fresh: dict[Var, Var] = {}
        ground = machine.ground or None
        try:
            solution = {name: resolve(var, fresh, ground) for name, var in self.variables.items()}
        except (CyclicTermError, RecursionError):
            self.close()
            raise ResourceLimitExceeded(
                "a solution holds a cyclic or too deeply nested term"
            ) from None
        for var in fresh.values():
            if not var.name.startswith("_G"):
                var.name = f"_G{next(_gensym)}"
        self.solutions_returned += 1
        if not machine.cps:
            # nothing left to try: report exhaustion without another call
            self._exhausted = True
        return solution

    def has_more(self) -> bool:
        """False when the query is known to have no further solutions."""
        return not self._exhausted and self._machine is not None

    def __iter__(self) -> Iterator[Solution]:
        while True:
            solution = self.next_solution()
            if solution is None:
                return
            yield solution

    def close(self) -> None:
        machine = self._machine
        self._machine = None
        if machine is not None:
            for cp in machine.cps:
                if cp[0] == CP_GEN:
                    with contextlib.suppress(Exception):
                        cp[2].close()
            machine.cps.clear()

    def __enter__(self) -> Query:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------ engine


class Engine:
    """The query engine over one knowledge base.

    ``Engine(kb, time_limit=5.0, max_trail=5_000_000)``; ``engine.builtins`` accepts
    registrations at any time; ``engine.query(text)`` parses and checks at once.
    """

    def __init__(
        self,
        kb: Any,
        *,
        time_limit: float = 5.0,
        max_trail: int = 5_000_000,
    ) -> None:
        self.kb = kb
        self.time_limit = time_limit
        self.max_trail = max_trail
        self.builtins = Builtins()
        for name, arity, opcode in _CONTROL_TABLE:
            self.builtins._control(name, arity, opcode)
        self._dbh = _DB({})
        self._db_lock = threading.RLock()
        from artprof_server.query import library

        library.register_all(self.builtins)
        self._load_library(library.PRELUDE)

    # ------------------------------------------------------------ queries

    def parse(self, text: str, source: str | None = None) -> tuple[Term, dict[str, Var]]:
        """Parse a query text against the knowledge base's prefixes."""
        return _parser.parse_query(text, self.kb.prefixes, source)

    def query(self, text: str | Term, time_limit: float | None = None) -> Query:
        """Open a query. Raises QuerySyntaxError / UnknownPrefix / UnknownPredicate now."""
        if isinstance(text, str):
            goal, variables = self.parse(text)
        else:
            goal, variables = text, {}
        self.check(goal)
        limit = time_limit if time_limit is not None else self.time_limit
        return Query(self, goal, variables, limit, text if isinstance(text, str) else None)

    def solutions(
        self, text: str, limit: int | None = None, time_limit: float | None = None
    ) -> list[dict[str, Any]]:
        """All (or the first ``limit``) solutions, JSON-encoded (json_prolog shape)."""
        from artprof_server.query.encoding import encode_solution

        found: list[dict[str, Any]] = []
        with self.query(text, time_limit=time_limit) as q:
            while limit is None or len(found) < limit:
                solution = q.next_solution()
                if solution is None:
                    break
                found.append(encode_solution(solution))
        return found

    def run(self, text: str, time_limit: float | None = None) -> list[Solution]:
        """All solutions as term dictionaries (a convenience for tests and tools)."""
        with self.query(text, time_limit=time_limit) as q:
            return list(q)

    def once(self, text: str) -> Solution | None:
        with self.query(text) as q:
            return q.next_solution()

    # -------------------------------------------------------------- check

    def is_defined(self, name: str, arity: int) -> bool:
        key = (name, arity)
        return key in self.builtins._table or key in self._dbh.preds

    def check(self, goal: Term, preds: dict[tuple[str, int], Pred] | None = None) -> None:
        """Raise UnknownPredicate for a goal (looking through control constructs and
        meta-calls with a known goal argument) that is neither built-in nor defined."""
        table = self.builtins._table
        known: Any = preds if preds is not None else self._dbh.preds
        asserted = _asserted_keys(goal)
        if asserted:
            # a query may assert clauses and then call them
            known = {**known, **dict.fromkeys(asserted)}
        stack: list[tuple[Term, int]] = [(goal, 0)]
        while stack:
            g, extra = stack.pop()
            g = deref(g)
            t = type(g)
            if t is Atom:
                name, args = g.name, ()
            elif t is Struct:
                name, args = g.name, g.args
            else:
                continue
            key = (name, len(args) + extra)
            if key[0] == "call" and not extra and len(args) > 1:
                stack.append((args[0], len(args) - 1))
                continue
            if key == (":", 2):
                stack.append((args[1], 0))
                continue
            if key not in table and key not in known:
                raise UnknownPredicate(name, key[1])
            if extra:
                continue
            meta = _META_ARGS.get(key)
            if meta is not None:
                for i in meta[0]:
                    stack.append((args[i], 0))
            elif key in _LIST_META:
                stack.append((args[0], _LIST_META[key]))

    # ----------------------------------------------------------- database

    def predicates(self) -> list[dict[str, Any]]:
        """User predicates: indicator, sources, number of clauses, dynamic flag."""
        out = []
        for key, pred in sorted(self._dbh.preds.items()):
            if pred.library:
                continue
            out.append(
                {
                    "indicator": indicator(key),
                    "name": key[0],
                    "arity": key[1],
                    "sources": sorted(pred.sources),
                    "clauses": len(pred.clauses),
                    "dynamic": pred.dynamic,
                }
            )
        return out

    def _load_library(self, text: str) -> None:
        preds: dict[tuple[str, int], list[Clause]] = {}
        for parsed in _parser.parse_program(text, None, "<library>"):
            clause = compile_clause(parsed.term, "<library>", parsed.line)
            head, _ = clause_parts(parsed.term)
            key = (head.name, len(head.args) if type(head) is Struct else 0)
            preds.setdefault(key, []).append(clause)
        new = dict(self._dbh.preds)
        for key, clauses in preds.items():
            new[key] = Pred(key, tuple(clauses), library=True)
        self._dbh.preds = new

    def consult(self, text: str, source: str) -> list[str]:
        """Load a clause text as ``source``, atomically; returns the predicate indicators
        it defines (in order of first definition).

        The whole text is syntax-checked first. Then clauses are read one by one (so a
        directive such as ``:- rdf_register_prefix(...)`` affects the clauses after it)
        into a private copy of the database; directives run against that copy. Only when
        everything succeeded is the copy published. Consulting the same ``source`` again
        replaces what it defined; clauses of one predicate from different sources
        accumulate. Side effects of directives on the knowledge base (prefixes, triples)
        are not rolled back when a later part fails.
        """
        trees = _parser.parse_program_tree(text, source)
        with self._db_lock:
            new = self._without_source(source)
            dbh = _DB(new)
            defined: list[str] = []
            for tree in trees:
                parsed = _parser.build_clause(tree, self.kb.prefixes, source)
                term = deref(parsed.term)
                if type(term) is Struct and term.name == ":-" and len(term.args) == 1:
                    self._run_directive(term.args[0], dbh, source, parsed.line)
                    continue
                try:
                    clause = compile_clause(term, source, parsed.line)
                except ArtprofError as exc:
                    raise InvalidInput(
                        f"{exc.message} in {source} at line {parsed.line}",
                        source=source,
                        line=parsed.line,
                    ) from None
                head, _ = clause_parts(term)
                key = (head.name, len(head.args) if type(head) is Struct else 0)
                self._check_definable(key, new, source, parsed.line)
                pred = new.get(key)
                if pred is None:
                    new[key] = Pred(key, (clause,), sources=frozenset({source}))
                else:
                    new[key] = pred.with_clauses((*pred.clauses, clause))
                ind = indicator(key)
                if ind not in defined:
                    defined.append(ind)
            self._dbh.preds = new
        return defined

    def consult_file(self, path: str | Path) -> list[str]:
        """Consult a ``.pl`` file; the source name is the file's path."""
        p = Path(path)
        return self.consult(p.read_text(encoding="utf-8"), str(p))

    def unload(self, source: str) -> None:
        """Remove everything ``source`` defined."""
        with self._db_lock:
            self._dbh.preds = self._without_source(source)

    def _without_source(self, source: str) -> dict[tuple[str, int], Pred]:
        new: dict[tuple[str, int], Pred] = {}
        for key, pred in self._dbh.preds.items():
            if source in pred.sources and not pred.library:
                kept = tuple(c for c in pred.clauses if c.source != source)
                if kept or (pred.dynamic and pred.sources - {source}):
                    new[key] = Pred(key, kept, pred.dynamic, sources=pred.sources - {source})
                continue
            new[key] = pred
        return new

    def _check_definable(
        self,
        key: tuple[str, int],
        preds: dict[tuple[str, int], Pred],
        source: str | None,
        line: int | None,
    ) -> None:
        existing = preds.get(key)
        if key in self.builtins._table or (existing is not None and existing.library):
            where = f" in {source}" if source else ""
            at = f" at line {line}" if line is not None else ""
            raise InvalidInput(
                f"No permission to modify static procedure `{indicator(key)}' "
                f"(a built-in){where}{at}",
                predicate=indicator(key),
                source=source,
                line=line,
            )

    def _run_directive(self, goal: Term, dbh: _DB, source: str, line: int) -> None:
        try:
            self.check(goal, dbh.preds)
            machine = Machine(
                self, goal, time_limit=self.time_limit, max_trail=self.max_trail, dbh=dbh
            )
            machine.source = source
            machine.deadline = time.monotonic() + self.time_limit
            ok = machine.next()
        except (QuerySyntaxError, UnknownPredicate):
            raise
        except _Thrown as exc:
            raise QueryError(
                f"directive at line {line} of {source}: {exc.message}", source=source, line=line
            ) from None
        except ArtprofError as exc:
            raise type(exc)(
                f"directive at line {line} of {source}: {exc.message}", source=source, line=line
            ) from None
        if not ok:
            raise InvalidInput(
                f"directive at line {line} of {source} failed: {term_to_text(goal, True)}",
                source=source,
                line=line,
            )

    # ------------------------------------------------------ dynamic database

    def _db_for(self, ctx: CallContext) -> _DB:
        return ctx._machine.dbh

    def assert_clause(self, term: Term, dbh: _DB | None = None, front: bool = False) -> None:
        """``assertz/1`` (``front=True``: ``asserta/1``)."""
        dbh = dbh or self._dbh
        clause = compile_clause(term, "<assert>")
        head, _ = clause_parts(term)
        key = (head.name, len(head.args) if type(head) is Struct else 0)
        with self._db_lock:
            preds = dbh.preds
            self._check_definable(key, preds, None, None)
            pred = preds.get(key)
            if pred is None:
                preds[key] = Pred(key, (clause,), dynamic=True)
            else:
                clauses = (clause, *pred.clauses) if front else (*pred.clauses, clause)
                preds[key] = pred.with_clauses(clauses, dynamic=True)

    def declare_dynamic(
        self, key: tuple[str, int], dbh: _DB | None = None, source: str = "<dynamic>"
    ) -> None:
        dbh = dbh or self._dbh
        with self._db_lock:
            preds = dbh.preds
            self._check_definable(key, preds, None, None)
            pred = preds.get(key)
            if pred is None:
                preds[key] = Pred(key, (), dynamic=True, sources=frozenset({source}))
            elif not pred.dynamic:
                preds[key] = Pred(key, pred.clauses, True, sources=pred.sources | {source})

    def remove_clause(self, key: tuple[str, int], clause: Clause, dbh: _DB) -> bool:
        with self._db_lock:
            preds = dbh.preds
            pred = preds.get(key)
            if pred is None or clause not in pred.clauses:
                return False
            if pred.library or key in self.builtins._table:
                raise InvalidInput(f"No permission to modify static procedure `{indicator(key)}'")
            kept = tuple(c for c in pred.clauses if c is not clause)
            preds[key] = Pred(key, kept, True, sources=pred.sources)
            return True


# maplist/N etc.: key -> arguments added to the goal (argument 0) when it is called
_LIST_META: dict[tuple[str, int], int] = {
    ("maplist", 2): 1, ("maplist", 3): 2, ("maplist", 4): 3, ("maplist", 5): 4,
    ("include", 3): 1, ("exclude", 3): 1, ("partition", 4): 1,
    ("foldl", 4): 3, ("foldl", 5): 4, ("foldl", 6): 5,
}  # fmt: skip


_ASSERTS = frozenset({("assert", 1), ("asserta", 1), ("assertz", 1), ("retract", 1)})


def _asserted_keys(goal: Term) -> set[tuple[str, int]]:
    """Predicates whose clauses ``goal`` asserts (anywhere inside it)."""
    found: set[tuple[str, int]] = set()
    stack = [goal]
    while stack:
        g = deref(stack.pop())
        if type(g) is not Struct:
            continue
        if (g.name, len(g.args)) in _ASSERTS:
            head, _ = clause_parts(g.args[0])
            key = goal_key(head)
            if key is not None:
                found.add(key)
            continue
        stack.extend(g.args)
    return found


def goal_key(goal: Term) -> tuple[str, int] | None:
    goal = deref(goal)
    if type(goal) is Atom:
        return (goal.name, 0)
    if type(goal) is Struct:
        return (goal.name, len(goal.args))
    return None


__all__ += ["LIST_FUNCTOR", "add_args", "compile_clause", "goal_key", "list_to_python"]
