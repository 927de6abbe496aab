"""The clause compiler: clauses become templates (numbered slots, shared ground
parts) with a generated body builder; see :mod:`artprof_server.query.machine`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from artprof_server.query import iso
from artprof_server.query.terms import (
    Atom,
    CyclicTermError,
    Struct,
    Term,
    Var,
    deref,
    is_acyclic,
    resolve,
)

# A walk this long over one chain of arguments is checked once for a cycle (which would
# make it endless): a clause that long is rare, the check is a walk of its own.
_LONG_WALK = 10_000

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
    start = term
    while True:
        term = deref(term)
        if type(term) is Struct:
            if len(cells) == _LONG_WALK and not is_acyclic(start):
                raise CyclicTermError("cannot compile a cyclic term")
            args = term.args
            cells.append((term.name, [compile_term(a, slots) for a in args[:-1]]))
            term = args[-1]
            continue
        if type(term) is Var:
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
        v: Term | None = env[t.index]
        if v is None:
            v = env[t.index] = Var()
        return v
    if c is Tmpl:
        return Struct(t.name, tuple([build(a, env) for a in t.args]))
    ground: Term = t  # neither slot nor template: a term kept as it is
    return ground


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
    body_fn: Callable[[list[Any], int, Any], Any] = namespace["body"]
    return body_fn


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
    steps = 0
    while stack:
        steps += 1
        if steps == _LONG_WALK and not is_acyclic(body):
            raise CyclicTermError("cannot compile a cyclic clause body")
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


def head_key(head: Term) -> tuple[str, int]:
    """The ``(name, arity)`` a clause head is stored under (``clause_parts``' head of a
    clause :func:`compile_clause` accepted)."""
    if type(head) is Struct:
        return head.name, len(head.args)
    if type(head) is Atom:
        return head.name, 0
    raise iso.type_error("callable", resolve(head))


def compile_clause(term: Term, source: str, line: int | None = None) -> Clause:
    """Compile ``Head :- Body`` or a fact; raises InvalidInput for a non-callable head."""
    head, body = clause_parts(term)
    if type(head) is Var:
        raise iso.instantiation_error("clause head")
    if type(head) is not Atom and type(head) is not Struct:
        raise iso.type_error("callable", resolve(head))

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
            # as SWI-Prolog: the culprit is the whole body, (a, 1) for foo :- a, 1
            raise iso.type_error("callable", resolve(body))
        body_templates.append(compile_term(goal, slots))
    if body is _TRUE_ATOM:
        stored = resolve(term)
    else:
        # as SWI-Prolog stores it: a variable goal in the body is call(Var)
        stored = resolve(Struct(":-", (head, _wrap_variable_goals(body))))
    return Clause(head_args, tuple(body_templates), len(slots), source, stored, line)


_CONTROL = frozenset({(",", 2), (";", 2), ("->", 2), ("*->", 2), ("|", 2)})


def _wrap_variable_goals(body: Term) -> Term:
    body = deref(body)
    if type(body) is Var:
        return Struct(_CALL, (body,))
    if type(body) is Struct and (body.name, len(body.args)) in _CONTROL:
        return Struct(body.name, tuple(_wrap_variable_goals(a) for a in body.args))
    return body
