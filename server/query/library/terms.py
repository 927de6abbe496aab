"""Type checking, unification, comparison, term construction and inspection."""

from __future__ import annotations

from collections.abc import Callable

from artprof_server.errors import QueryError
from artprof_server.query import iso
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import (
    Gen,
    need_bound,
    need_int,
    need_list,
    type_error,
)
from artprof_server.query.library.registry import (
    define,
    deterministic,
    nondeterministic,
)
from artprof_server.query.order import compare, is_variant, subsumes
from artprof_server.query.terms import (
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    is_acyclic,
    is_ground,
    list_to_python,
    make_list,
    resolve,
    term_variables,
)


def _type_check(check: Callable[[Term], bool]) -> Callable[[CallContext, Term], bool]:
    def fn(ctx: CallContext, x: Term) -> bool:
        return check(x)

    return fn


def _order_check(test: Callable[[int], bool]) -> Callable[[CallContext, Term, Term], bool]:
    def fn(ctx: CallContext, a: Term, c: Term) -> bool:
        return test(compare(a, c))

    return fn


checks: dict[str, Callable[[Term], bool]] = {
    "var": lambda x: type(x) is Var,
    "nonvar": lambda x: type(x) is not Var,
    "atom": lambda x: type(x) is Atom,
    "number": lambda x: type(x) is int or type(x) is float,
    "integer": lambda x: type(x) is int,
    "float": lambda x: type(x) is float,
    "atomic": lambda x: type(x) in (Atom, int, float, str),
    "compound": lambda x: type(x) is Struct,
    "callable": lambda x: type(x) is Atom or type(x) is Struct,
    "is_list": lambda x: list_to_python(x) is not None,
    "ground": is_ground,
    "acyclic_term": lambda x: is_acyclic(x),
    "cyclic_term": lambda x: not is_acyclic(x),
    "is_dict": lambda x: False,
    "is_assoc": lambda x: False,
}
for name, check in checks.items():
    define(name, 1, _type_check(check))


@deterministic("=", 2)
def _unify(ctx: CallContext, a: Term, c: Term) -> bool:
    return ctx.unify_unguarded(a, c)


@deterministic("unify_with_occurs_check", 2)
def _unify_oc(ctx: CallContext, a: Term, c: Term) -> bool:
    return ctx.unify_occurs_checked(a, c)


@deterministic("\\=", 2)
def _not_unify(ctx: CallContext, a: Term, c: Term) -> bool:
    return not ctx.can_unify(a, c)


@deterministic("==", 2)
def _eq(ctx: CallContext, a: Term, c: Term) -> bool:
    return a is c or compare(a, c) == 0


@deterministic("\\==", 2)
def _neq(ctx: CallContext, a: Term, c: Term) -> bool:
    return a is not c and compare(a, c) != 0


for name, test in (
    ("@<", lambda r: r < 0),
    ("@>", lambda r: r > 0),
    ("@=<", lambda r: r <= 0),
    ("@>=", lambda r: r >= 0),
):
    define(name, 2, _order_check(test))


@deterministic("=@=", 2)
def _variant(ctx: CallContext, a: Term, c: Term) -> bool:
    return is_variant(a, c)


@deterministic("\\=@=", 2)
def _not_variant(ctx: CallContext, a: Term, c: Term) -> bool:
    return not is_variant(a, c)


@deterministic("subsumes_term", 2)
def _subsumes_term(ctx: CallContext, general: Term, specific: Term) -> bool:
    return subsumes(general, specific)


@deterministic("numbervars", 3)
def _numbervars(ctx: CallContext, term: Term, start: Term, end: Term) -> bool:
    """Bind each variable of ``term``, in order, to ``'$VAR'(N)`` from ``start`` on; ``end``
    is the next number (what write/1 and print/1 write as ``A``, ``B`` ...)."""
    number = need_int(start)
    for var in term_variables(term):
        ctx.bind(var, Struct("$VAR", (number,)))
        number += 1
    return ctx.unify(end, number)


@deterministic("compare", 3)
def _compare(ctx: CallContext, order: Term, a: Term, c: Term) -> bool:
    r = compare(a, c)
    return ctx.unify(order, Atom("<" if r < 0 else ">" if r > 0 else "="))


@deterministic("functor", 3)
def _functor(ctx: CallContext, t: Term, name: Term, arity: Term) -> bool:
    if type(t) is Struct:
        return ctx.unify(name, Atom(t.name)) and ctx.unify(arity, len(t.args))
    if type(t) is not Var:
        return ctx.unify(name, t) and ctx.unify(arity, 0)
    need_bound(name)
    n = need_int(arity)
    if n < 0:
        raise iso.domain_error("not_less_than_zero", n)
    if n == 0:
        if type(name) is Struct:
            raise type_error("atomic", name)
        return ctx.unify(t, name)
    if type(name) is Struct:
        raise type_error("atomic", name)
    if type(name) is not Atom:
        raise type_error("atom", name)
    if n > MAX_ARITY:
        raise iso.resource_error("stack")
    return ctx.unify(t, Struct(name.name, tuple(Var() for _ in range(n))))


# a compound with more arguments is refused before it is built (memory)
MAX_ARITY = 1_000_000


@deterministic("compound_name_arity", 3)
def _compound_name_arity(ctx: CallContext, t: Term, name: Term, arity: Term) -> bool:
    """SWI-Prolog 7's functor/3 for compounds only (no atom is one)."""
    if type(t) is Struct:
        return ctx.unify(name, Atom(t.name)) and ctx.unify(arity, len(t.args))
    if type(t) is not Var:
        raise type_error("compound", t)
    need_bound(name, arity)
    n = need_int(arity)
    if n < 0:
        raise iso.domain_error("not_less_than_zero", n)
    return ctx.unify(t, _compound(name, [Var() for _ in range(n)]))


@deterministic("compound_name_arguments", 3)
def _compound_name_arguments(ctx: CallContext, t: Term, name: Term, args: Term) -> bool:
    """SWI-Prolog 7's ``=..`` for compounds only."""
    if type(t) is Struct:
        return ctx.unify(name, Atom(t.name)) and ctx.unify(args, make_list(list(t.args)))
    if type(t) is not Var:
        raise type_error("compound", t)
    need_bound(name)
    return ctx.unify(t, _compound(name, need_list(args)))


def _compound(name: Term, args: list[Term]) -> Struct:
    if type(name) is not Atom:
        raise type_error("atom", name)
    if not args:
        # SWI-Prolog 7 has foo(), a compound without arguments; this engine does not
        raise iso.representation_error("compound_without_arguments")
    if len(args) > MAX_ARITY:
        raise iso.resource_error("stack")
    return Struct(name.name, tuple(args))


@nondeterministic("arg", 3)
def _arg(ctx: CallContext, n: Term, t: Term, a: Term) -> Gen:
    if type(t) is not Struct:
        need_bound(t)
        raise type_error("compound", t)
    if type(n) is int:
        if n < 0:
            raise iso.domain_error("not_less_than_zero", n)
        if 1 <= n <= len(t.args) and ctx.unify(a, t.args[n - 1]):
            yield
        return
    if type(n) is not Var:
        raise type_error("integer", n)
    for i, value in enumerate(t.args, 1):
        if ctx.unify(n, i) and ctx.unify(a, value):
            yield


@deterministic("=..", 2)
def _univ(ctx: CallContext, t: Term, lst: Term) -> bool:
    if type(t) is Struct:
        return ctx.unify(lst, make_list([Atom(t.name), *t.args]))
    if type(t) is not Var:
        return ctx.unify(lst, make_list([t]))
    items = need_list(lst)
    if not items:
        raise iso.domain_error("non_empty_list", NIL)
    head = items[0]
    need_bound(head)
    if len(items) == 1:
        return ctx.unify(t, head)
    if type(head) is not Atom:
        raise type_error("atom", head)
    return ctx.unify(t, Struct(head.name, tuple(items[1:])))


@deterministic("copy_term", 2)
def _copy_term(ctx: CallContext, t: Term, c: Term) -> bool:
    return ctx.unify(c, resolve(t))


@deterministic("term_variables", 2)
def _term_variables(ctx: CallContext, t: Term, vs: Term) -> bool:
    return ctx.unify(vs, make_list(term_variables(t)))


@deterministic("setarg", 3)
def _setarg(ctx: CallContext, n: Term, t: Term, a: Term) -> bool:
    raise QueryError("setarg/3 is not supported (terms are immutable here)")
