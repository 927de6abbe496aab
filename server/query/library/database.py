"""The clause database: assert, retract, clause, dynamic, current_predicate."""

from __future__ import annotations

from artprof_server.query import iso
from artprof_server.query.builtins import CallContext
from artprof_server.query.compile import clause_parts
from artprof_server.query.database import indicator_term
from artprof_server.query.library.common import (
    Gen,
    inst_error,
    need_bound,
    need_int,
    type_error,
)
from artprof_server.query.library.registry import (
    define,
    deterministic,
    nondeterministic,
)
from artprof_server.query.terms import (
    Atom,
    CyclicTermError,
    Struct,
    Term,
    Var,
    deref,
    is_acyclic,
    list_to_python,
    resolve,
    term_variables,
)


def _pred_key(head: Term) -> tuple[str, int]:
    head = deref(head)
    if type(head) is Atom:
        return (head.name, 0)
    if type(head) is Struct:
        return (head.name, len(head.args))
    if type(head) is Var:
        raise inst_error()
    raise type_error("callable", head)


def _indicator_keys(spec: Term) -> list[tuple[str, int]]:
    spec = deref(spec)
    items = list_to_python(spec)
    if items is not None:
        return [k for item in items for k in _indicator_keys(item)]
    if type(spec) is Struct and spec.name == "," and len(spec.args) == 2:
        return _indicator_keys(spec.args[0]) + _indicator_keys(spec.args[1])
    if type(spec) is Struct and spec.name == "/" and len(spec.args) == 2:
        name, arity = deref(spec.args[0]), deref(spec.args[1])
        need_bound(name, arity)
        if type(name) is not Atom:
            raise type_error("atom", name)
        return [(name.name, need_int(arity))]
    need_bound(spec)
    raise type_error("predicate_indicator", spec)


def _accept(ctx: CallContext, *args: Term) -> bool:
    return True


@deterministic("assertz", 1)
def _assertz(ctx: CallContext, clause: Term) -> bool:
    return _asserted(ctx, clause, front=False)


def _asserted(ctx: CallContext, clause: Term, front: bool) -> bool:
    _check_asserted(clause)
    try:
        ctx.database.assert_clause(clause, front=front)
    except (CyclicTermError, RecursionError):
        # compiling walks the clause: a cycle is found where the walk grows long (as
        # SWI-Prolog, a cyclic clause is not stored); else it is nested too deeply
        if not is_acyclic(clause):
            raise iso.representation_error("cyclic_term") from None
        raise
    return True


def _check_asserted(clause: Term) -> None:
    # SWI-Prolog: assertz((foo :- X)) is an instantiation error, assertz((foo(X) :- X))
    # is call(X) (so is a consulted ``foo :- X.``)
    head, body = clause_parts(clause)
    if type(body) is Var and body not in term_variables(head):
        raise inst_error()


define("assert", 1, _assertz)


@deterministic("asserta", 1)
def _asserta(ctx: CallContext, clause: Term) -> bool:
    return _asserted(ctx, clause, front=True)


@nondeterministic("retract", 1)
def _retract(ctx: CallContext, clause: Term) -> Gen:
    head, body = clause_parts(clause)
    key = _pred_key(head)
    database = ctx.database
    database.check_modifiable(key)  # a static procedure: an error, not a silent failure
    pred = database.preds.get(key)
    if pred is None:
        return
    pattern = Struct(":-", (head, body))
    for stored in pred.clauses:
        copy = resolve(stored.term)
        shead, sbody = clause_parts(copy)
        if ctx.unify(pattern, Struct(":-", (shead, sbody))) and database.remove_clause(key, stored):
            yield
        ctx.undo()


@deterministic("retractall", 1)
def _retractall(ctx: CallContext, head: Term) -> bool:
    key = _pred_key(head)
    database = ctx.database
    database.check_modifiable(key)
    pred = database.preds.get(key)
    if pred is None:
        database.declare_dynamic(key)
        return True
    for stored in pred.clauses:
        shead, _ = clause_parts(resolve(stored.term))
        if ctx.can_unify(head, shead):
            database.remove_clause(key, stored)
    return True


def _private(ctx: CallContext, key: tuple[str, int]) -> bool:
    """Built-ins written in Python, and control constructs, have no clauses to show."""
    return key in ctx.database.builtin_keys


@nondeterministic("clause", 2)
def _clause(ctx: CallContext, head: Term, body: Term) -> Gen:
    key = _pred_key(head)
    if type(body) is not Var and type(body) is not Atom and type(body) is not Struct:
        raise type_error("callable", body)
    if _private(ctx, key):
        raise iso.permission_error("access", "private_procedure", indicator_term(key))
    pred = ctx.database.preds.get(key)
    if pred is None:
        return
    for stored in pred.clauses:
        shead, sbody = clause_parts(resolve(stored.term))
        if ctx.unify(head, shead) and ctx.unify(body, sbody):
            yield
        ctx.undo()


@deterministic("abolish", 1)
def _abolish(ctx: CallContext, spec: Term) -> bool:
    """Remove every clause of ``Name/Arity`` and its dynamic declaration."""
    if type(spec) is Var:
        raise inst_error()
    if type(spec) is not Struct or spec.name != "/" or len(spec.args) != 2:
        raise type_error("predicate_indicator", spec)
    name, arity = deref(spec.args[0]), deref(spec.args[1])
    if type(name) is Var or type(arity) is Var:
        raise inst_error()
    if type(name) is not Atom:
        raise type_error("atom", name)
    if type(arity) is not int:
        raise type_error("integer", arity)
    if arity < 0:
        raise iso.domain_error("not_less_than_zero", arity)
    ctx.database.abolish((name.name, arity))
    return True


@nondeterministic("repeat", 0)
def _repeat(ctx: CallContext) -> Gen:
    """Succeed again on every backtrack."""
    while True:
        yield
        ctx.check_time()


@deterministic("dynamic", 1)
def _dynamic(ctx: CallContext, spec: Term) -> bool:
    source = ctx.consult_source or "<dynamic>"
    for key in _indicator_keys(spec):
        ctx.database.declare_dynamic(key, source=source)
    return True


for name in (
    "discontiguous",
    "multifile",
    "table",
    "module",
    "use_module",
    "ensure_loaded",
    "style_check",
):
    arity = 2 if name in ("module", "use_module") else 1
    define(name, arity, _accept)
define("use_module", 1, _accept)


@deterministic("current_predicate", 1)
def _current_predicate(ctx: CallContext, spec: Term) -> bool:
    if type(spec) is Struct and spec.name == "/" and len(spec.args) == 2:
        name, arity = deref(spec.args[0]), deref(spec.args[1])
        if type(name) is Atom and type(arity) is int:
            pred = ctx.database.preds.get((name.name, arity))
            return pred is not None and not pred.library and bool(pred.clauses)
        for key, pred in ctx.database.preds.items():
            if pred.library or not pred.clauses:
                continue
            if ctx.unify(spec, Struct("/", (Atom(key[0]), key[1]))):
                return True
        return False
    raise type_error("predicate_indicator", spec)
