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

import time
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from artprof_server.errors import ArtprofError, QueryError, QueryTimeout, ResourceLimitExceeded
from artprof_server.query import iso, memory
from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import DET, NONDET, Builtins, CallContext
from artprof_server.query.compile import Clause, Slot, Tmpl, build
from artprof_server.query.cycles import unify_rational
from artprof_server.query.database import Database
from artprof_server.query.order import sort_unique
from artprof_server.query.terms import (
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
    term_variables,
)
from artprof_server.query.writer import term_to_text

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase
    from artprof_server.query.flags import PrologFlags

__all__ = [
    "CONTROL_TABLE",
    "CP_GEN",
    "Machine",
    "add_args",
    "check_callable_body",
    "lambda_goal",
]

_ATOMIC = (Atom, int, str, float)
_ATOMIC_TYPES = frozenset(_ATOMIC)  # for set tests over many values at C speed
_FAIL_ATOM = Atom("fail")
_TRUE_ATOM = Atom("true")
_CALL = "call"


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
CP_CLAUSES, CP_OR, CP_GEN, CP_COLLECT, CP_BARRIER, CP_BOTTOM, CP_CATCH, CP_REACTIVATE = range(8)

# collector kinds
COL_FINDALL, COL_COUNT, COL_SUM, COL_MAX, COL_MIN, COL_BAG, COL_SET, COL_MAXW, COL_MINW = range(9)

_FAIL = object()  # "no continuation": the machine has no more solutions
_REDO = object()  # "backtrack first": resume after a returned solution

CONTROL_TABLE: list[tuple[str, int, int]] = [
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


class Machine:
    """One resolution run: continuation, choicepoints, trail. Used by one thread at a
    time. ``sub`` machines (``CallContext.solve``) share their parent's trail and keep a
    bottom choicepoint so that every binding they make is trailed."""

    CHECK_EVERY = 512
    account: memory.MemoryAccount | None

    def __init__(
        self,
        kb: KnowledgeBase,
        builtins: Builtins,
        database: Database,
        flags: PrologFlags,
        goal: Term,
        *,
        time_limit: float | None,
        max_trail: int,
        trail: list[Var] | None = None,
        parent: Machine | None = None,
        account: memory.MemoryAccount | None = None,
    ) -> None:
        self.kb = kb
        self.builtins = builtins
        self.database = database
        self.flags = flags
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
        # the cells this query holds (artprof_server.query.memory); a sub-machine shares
        # its parent's, as it shares its trail
        self.account = account if parent is None else parent.account
        self.ctx = CallContext(self, kb)
        self.output: list[str] = parent.output if parent is not None else []
        self.parent = parent
        # id -> term for lists the engine built ground (atoms only): resolving a solution
        # can return them as they are instead of walking them
        self.ground: dict[int, Term] = parent.ground if parent is not None else {}
        # the consult source a directive runs for (dynamic/1 records it), else None
        self.source: str | None = parent.source if parent is not None else None
        # nb_setval/2 values: the running query's own (never shared between queries)
        self.global_variables: dict[str, Term] = (
            parent.global_variables if parent is not None else {}
        )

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
        previous = memory.enter(self.account, self.check_limits)
        try:
            return self._run(cont)
        finally:
            memory.leave(previous)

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
        if self.account is not None:
            self.account.check()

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
        budget = 100_000  # past it, a long walk (maybe a cycle): cycles.unify_rational
        while True:
            budget -= 1
            if not budget:
                return unify_rational(a, b, stack if stack is not None else [], trail)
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
                if type(a) is Var:  # type() inline: the checker narrows on it, 3.11 inlines it
                    a.ref = b
                    if trail is not None:
                        trail.append(a)
                elif type(b) is Var:
                    b.ref = a
                    if trail is not None:
                        trail.append(b)
                elif type(a) is Struct:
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
                elif type(a) is not type(b) or type(a) is Atom or a != b:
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
                self.ctx.mark = mark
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
            if kind == CP_REACTIVATE:
                cp[2][0] = CP_CATCH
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
        if kind == COL_COUNT:
            count: int = cp[6]
            return count
        acc: list[Any] = cp[6]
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
            best: int | float = acc[0]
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
        enum = self.builtins.enumerator_for((goal.name, len(goal.args)))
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

    def sub_solve(self, goal: Term, *, lazy: bool = False) -> Iterator[None]:
        """``goal``'s solutions, bindings in place; ``lazy``: the calling generator yields
        each (CallContext.solutions), so backtracking into it must keep them."""
        machine = Machine(
            self.kb,
            self.builtins,
            self.database,
            self.flags,
            goal,
            time_limit=None,
            max_trail=self.max_trail,
            trail=self.trail,
            parent=self,
        )
        machine.deadline = self.deadline
        found = 0
        while machine.next():
            found += 1
            if not found & 15:
                # a solution may take fewer steps than the machine's own check interval
                # (bagof(X, G^member(X, G), L) never would reach it): check here too
                machine.check_limits()
            if lazy:  # the sub-query undoes its own bindings when it is resumed
                cp = self.cps[-1]  # the calling generator's: the newest while it runs
                assert cp[0] == CP_GEN, "CallContext.solutions outside a generator"
                cp[1] = self.ctx.mark = len(self.trail)
            yield None

    # ---------------------------------------------------------------- run

    def _run(self, cont: Any) -> bool:
        cps = self.cps
        trail = self.trail
        table = self.builtins.table
        database = self.database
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
                    elif t is _SoftCut:
                        goal.cp[0] = CP_BARRIER
                        cont = nxt
                        continue
                    elif t is _PopCatch:
                        catch_cp = goal.cp
                        catch_cp[0] = CP_BARRIER
                        if cps[-1] is not catch_cp:
                            # the goal left choicepoints: backtracking into it makes the
                            # catcher active again (ISO), so leave a marker above them
                            cps.append([CP_REACTIVATE, len(trail), catch_cp])
                        cont = nxt
                        continue
                    elif t is Var:
                        target = deref(goal)
                        if type(target) is Var:
                            raise iso.instantiation_error("goal")
                        cont = (target, len(cps), nxt)
                        continue
                    else:
                        raise iso.type_error("callable", goal)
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
                            ctx.mark = mark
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
                    if database.recorders:  # a live subscription's evaluation
                        database.record(key)
                    pred = database.preds.get(key)
                    if pred is None:
                        if self.flags.unknown == "fail":
                            cont = self._backtrack()
                            continue
                        raise iso.unknown_procedure(key[0], key[1])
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
                    ball = resolve(iso.error_term(exc))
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
                if self.account is not None:
                    self.account.commit()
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
                raise iso.instantiation_error("call/1")
            check_callable_body(target)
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
                raise iso.instantiation_error("throw/1")
            ball = resolve(ball)
            raise iso.Thrown(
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
            raise iso.instantiation_error("aggregate_all/3")
        raise iso.domain_error("aggregate_template", spec)


def _internal(exc: Exception, where: str) -> QueryError:
    return iso.system_error(f"{type(exc).__name__} in {where}: {exc}")


_BODY_CONTROL = frozenset({(",", 2), (";", 2), ("->", 2), ("*->", 2), ("|", 2)})


def check_callable_body(goal: Term) -> None:
    """ISO body conversion before a meta-call: every part of a control structure must be
    callable or a variable, else ``type_error(callable, Goal)`` for the whole goal (as
    SWI-Prolog raises for ``call((fail, 1))``)."""
    stack = [goal]
    while stack:
        g = deref(stack.pop())
        if type(g) is Struct:
            if (g.name, len(g.args)) in _BODY_CONTROL:
                stack.extend(g.args)
        elif type(g) is not Atom and type(g) is not Var:
            raise iso.type_error("callable", resolve(goal))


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
        keep = {v: v for v in term_variables(free)}
    copied = resolve(Struct(">>", (params, body)), keep)
    params, body = deref(copied.args[0]), copied.args[1]
    items = list_to_python(params) if params is not NIL else []
    if items is None:
        raise iso.type_error("lambda_parameters", params)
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
        raise iso.instantiation_error("call/N")
    raise iso.type_error("callable", goal)
