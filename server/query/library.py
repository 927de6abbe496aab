"""The standard built-in predicates (terms, arithmetic, lists, atoms and strings,
formatted output, the clause database) and the Prolog-defined library (``PRELUDE``).

Python built-ins here receive dereferenced arguments and follow SWI-Prolog semantics
and error wording where it matters. Predicates whose natural definition is Prolog
(``append/3``, ``member/2``, ``maplist/2..5``, ``foldl/4..6``, ``predsort/3``, ...) are
written in Prolog in :data:`PRELUDE`; they count as built-ins (users cannot redefine
them). The semweb predicates live in :mod:`artprof_server.query.rdf_builtins`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Any

from artprof_server.errors import InstantiationError, QueryError, QuerySyntaxError, QueryTypeError
from artprof_server.query import parser as _parser
from artprof_server.query.arith import describe_type, evaluate
from artprof_server.query.builtins import Builtins, CallContext
from artprof_server.query.order import compare, sort_key
from artprof_server.query.terms import (
    LIST_FUNCTOR,
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
    make_list,
    resolve,
)
from artprof_server.query.writer import format_float, term_to_text

__all__ = ["PRELUDE", "register_all"]

Gen = Iterator[None]


# ----------------------------------------------------------------- errors


_describe = describe_type


def type_error(expected: str, culprit: Term) -> QueryTypeError:
    return QueryTypeError(
        f"Type error: `{expected}' expected, found `{term_to_text(culprit, True, 6)}' "
        f"({_describe(culprit)})",
        expected=expected,
    )


def inst_error() -> InstantiationError:
    return InstantiationError("Arguments are not sufficiently instantiated")


def _need_bound(*terms: Term) -> None:
    for term in terms:
        if type(term) is Var:
            raise inst_error()


def _need_int(term: Term) -> int:
    if type(term) is Var:
        raise inst_error()
    if type(term) is not int:
        raise type_error("integer", term)
    return term


def _need_list(term: Term) -> list[Term]:
    items = list_to_python(term)
    if items is None:
        if type(deref(term)) is Var:
            raise inst_error()
        raise type_error("list", term)
    return items


def text_of(term: Term, what: str = "atomic") -> str:
    """The text of an atomic term (atom, string, number); errors otherwise."""
    t = type(term)
    if t is Atom:
        return term.name
    if t is str:
        return term
    if t is int:
        return str(term)
    if t is float:
        return format_float(term)
    if t is Var:
        raise inst_error()
    chars = list_to_python(term)
    if chars is not None and all(type(c) is Atom and len(c.name) == 1 for c in chars):
        return "".join(c.name for c in chars)
    if chars is not None and all(type(c) is int for c in chars):
        return "".join(chr(c) for c in chars)
    raise type_error(what, term)


def _parse_number(text: str) -> int | float | None:
    stripped = text.strip()
    if not stripped:
        return None
    try:
        value = _parser.parse_term(stripped)
    except QuerySyntaxError:
        return None
    if type(value) is Struct and value.name in ("-", "+") and len(value.args) == 1:
        inner = deref(value.args[0])
        if type(inner) in (int, float):
            return -inner if value.name == "-" else inner
    return value if type(value) in (int, float) else None


# ------------------------------------------------------------ registration


def register_all(b: Builtins) -> None:
    """Register every standard built-in into ``b``."""
    _register_terms(b)
    _register_arith(b)
    _register_lists(b)
    _register_text(b)
    _register_output(b)
    _register_db(b)
    _register_misc(b)
    from artprof_server.query import rdf_builtins

    rdf_builtins.register(b)


def _register_terms(b: Builtins) -> None:
    det = b.deterministic
    nondet = b.nondeterministic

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
        "string": lambda x: type(x) is str,
        "ground": lambda x: _is_ground(x),
        "is_dict": lambda x: False,
        "is_assoc": lambda x: False,
    }
    for name, check in checks.items():
        b.register(name, 1, _type_check(check))

    @det("=", 2)
    def _unify(ctx: CallContext, a: Term, c: Term) -> bool:
        return ctx._machine.unify(a, c)

    @det("unify_with_occurs_check", 2)
    def _unify_oc(ctx: CallContext, a: Term, c: Term) -> bool:
        return ctx._machine.unify(a, c)

    @det("\\=", 2)
    def _not_unify(ctx: CallContext, a: Term, c: Term) -> bool:
        return not ctx._machine.can_unify(a, c)

    @det("==", 2)
    def _eq(ctx: CallContext, a: Term, c: Term) -> bool:
        return a is c or compare(a, c) == 0

    @det("\\==", 2)
    def _neq(ctx: CallContext, a: Term, c: Term) -> bool:
        return a is not c and compare(a, c) != 0

    for name, test in (
        ("@<", lambda r: r < 0),
        ("@>", lambda r: r > 0),
        ("@=<", lambda r: r <= 0),
        ("@>=", lambda r: r >= 0),
    ):
        b.register(name, 2, _order_check(test))

    @det("compare", 3)
    def _compare(ctx: CallContext, order: Term, a: Term, c: Term) -> bool:
        r = compare(a, c)
        return ctx.unify(order, Atom("<" if r < 0 else ">" if r > 0 else "="))

    @det("functor", 3)
    def _functor(ctx: CallContext, t: Term, name: Term, arity: Term) -> bool:
        if type(t) is Struct:
            return ctx.unify(name, Atom(t.name)) and ctx.unify(arity, len(t.args))
        if type(t) is not Var:
            return ctx.unify(name, t) and ctx.unify(arity, 0)
        n = _need_int(arity)
        _need_bound(name)
        if n == 0:
            return ctx.unify(t, name)
        if type(name) is not Atom:
            raise type_error("atom", name)
        return ctx.unify(t, Struct(name.name, tuple(Var() for _ in range(n))))

    @nondet("arg", 3)
    def _arg(ctx: CallContext, n: Term, t: Term, a: Term) -> Gen:
        if type(t) is not Struct:
            _need_bound(t)
            raise type_error("compound", t)
        if type(n) is int:
            if 1 <= n <= len(t.args) and ctx.unify(a, t.args[n - 1]):
                yield
            return
        if type(n) is not Var:
            raise type_error("integer", n)
        for i, value in enumerate(t.args, 1):
            if ctx.unify(n, i) and ctx.unify(a, value):
                yield

    @det("=..", 2)
    def _univ(ctx: CallContext, t: Term, lst: Term) -> bool:
        if type(t) is Struct:
            return ctx.unify(lst, make_list([Atom(t.name), *t.args]))
        if type(t) is not Var:
            return ctx.unify(lst, make_list([t]))
        items = _need_list(lst)
        if not items:
            raise QueryTypeError("Domain error: `non_empty_list' expected, found `[]'")
        head = items[0]
        _need_bound(head)
        if len(items) == 1:
            return ctx.unify(t, head)
        if type(head) is not Atom:
            raise type_error("atom", head)
        return ctx.unify(t, Struct(head.name, tuple(items[1:])))

    @det("copy_term", 2)
    def _copy_term(ctx: CallContext, t: Term, c: Term) -> bool:
        return ctx.unify(c, resolve(t))

    @det("term_variables", 2)
    def _term_variables(ctx: CallContext, t: Term, vs: Term) -> bool:
        return ctx.unify(vs, make_list(term_variables(t)))

    @det("setarg", 3)
    def _setarg(ctx: CallContext, n: Term, t: Term, a: Term) -> bool:
        raise QueryError("setarg/3 is not supported (terms are immutable here)")


def _is_ground(t: Term) -> bool:
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            return False
        if type(x) is Struct:
            stack.extend(x.args)
    return True


def term_variables(t: Term) -> list[Var]:
    """The unbound variables of ``t``, depth-first left to right, each once."""
    seen: dict[Var, None] = {}
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            seen.setdefault(x, None)
        elif type(x) is Struct:
            stack.extend(reversed(x.args))
    return list(seen)


def _type_check(check: Callable[[Term], bool]) -> Callable[[CallContext, Term], bool]:
    def fn(ctx: CallContext, x: Term) -> bool:
        return check(x)

    return fn


def _order_check(test: Callable[[int], bool]) -> Callable[[CallContext, Term, Term], bool]:
    def fn(ctx: CallContext, a: Term, c: Term) -> bool:
        return test(compare(a, c))

    return fn


def _register_arith(b: Builtins) -> None:
    det = b.deterministic

    @det("is", 2)
    def _is(ctx: CallContext, result: Term, expr: Term) -> bool:
        value = evaluate(expr)
        if type(result) is Var:
            return ctx._machine.unify(result, value)
        return type(result) is type(value) and result == value

    for name, test in (
        ("=:=", lambda x, y: x == y),
        ("=\\=", lambda x, y: x != y),
        ("<", lambda x, y: x < y),
        (">", lambda x, y: x > y),
        ("=<", lambda x, y: x <= y),
        (">=", lambda x, y: x >= y),
    ):
        b.register(name, 2, _arith_compare(test))

    @det("succ", 2)
    def _succ(ctx: CallContext, x: Term, y: Term) -> bool:
        if type(x) is int:
            if x < 0:
                raise type_error("not_less_than_zero", x)
            return ctx.unify(y, x + 1)
        if type(x) is not Var:
            raise type_error("integer", x)
        n = _need_int(y)
        if n < 0:
            raise type_error("not_less_than_zero", y)
        return n > 0 and ctx.unify(x, n - 1)

    @det("plus", 3)
    def _plus(ctx: CallContext, x: Term, y: Term, z: Term) -> bool:
        if type(x) is not Var and type(y) is not Var:
            return ctx.unify(z, evaluate(x) + evaluate(y))
        if type(x) is not Var and type(z) is not Var:
            return ctx.unify(y, evaluate(z) - evaluate(x))
        if type(y) is not Var and type(z) is not Var:
            return ctx.unify(x, evaluate(z) - evaluate(y))
        raise inst_error()

    @b.nondeterministic("between", 3)
    def _between(ctx: CallContext, low: Term, high: Term, x: Term) -> Gen:
        lo = _need_int(low)
        _need_bound(high)
        if type(high) is Atom and high.name in ("inf", "infinite"):
            hi: float | int = math.inf
        else:
            hi = _need_int(high)
        if type(x) is int:
            if lo <= x <= hi:
                yield
            return
        if type(x) is not Var:
            raise type_error("integer", x)
        i = lo
        machine = ctx._machine
        while i <= hi:
            if machine.unify(x, i):
                yield
            i += 1


def _arith_compare(test: Callable[[Any, Any], bool]) -> Callable[[CallContext, Term, Term], bool]:
    def fn(ctx: CallContext, a: Term, c: Term) -> bool:
        return test(evaluate(a), evaluate(c))

    return fn


# ------------------------------------------------------------------- lists


def _register_lists(b: Builtins) -> None:
    det = b.deterministic
    nondet = b.nondeterministic

    @nondet("length", 2)
    def _length(ctx: CallContext, lst: Term, n: Term) -> Gen:
        count = 0
        t = lst
        while True:
            t = deref(t)
            if type(t) is Struct and t.name == LIST_FUNCTOR and len(t.args) == 2:
                count += 1
                t = t.args[1]
                continue
            break
        if t is NIL:
            if ctx.unify(n, count):
                yield
            return
        if type(t) is not Var:
            return
        if type(n) is int:
            if n >= count:
                ctx._machine.unify(t, make_list([Var() for _ in range(n - count)]))
                yield
            return
        if type(n) is not Var:
            raise type_error("integer", n)
        k = count
        while True:
            if ctx.unify(t, make_list([Var() for _ in range(k - count)])) and ctx.unify(n, k):
                yield
            ctx.undo()
            k += 1

    @det("memberchk", 2)
    def _memberchk(ctx: CallContext, x: Term, lst: Term) -> bool:
        t = lst
        while True:
            t = deref(t)
            if type(t) is Struct and t.name == LIST_FUNCTOR and len(t.args) == 2:
                if ctx.unify(x, t.args[0]):
                    return True
                t = t.args[1]
                continue
            if type(t) is Var:
                return ctx.unify(t, Struct(LIST_FUNCTOR, (x, Var())))
            return False

    def _nth(base: int) -> Callable[[CallContext, Term, Term, Term], Gen]:
        def fn(ctx: CallContext, index: Term, lst: Term, elem: Term) -> Gen:
            if type(index) is int:
                i = index - base
                if i < 0:
                    return
                t = deref(lst)
                while i > 0 and type(t) is Struct and t.name == LIST_FUNCTOR:
                    t = deref(t.args[1])
                    i -= 1
                found = i == 0 and type(t) is Struct and t.name == LIST_FUNCTOR
                if found and ctx.unify(elem, t.args[0]):
                    yield
                return
            if type(index) is not Var:
                raise type_error("integer", index)
            t = deref(lst)
            i = base
            while type(t) is Struct and t.name == LIST_FUNCTOR:
                if ctx.unify(elem, t.args[0]) and ctx.unify(index, i):
                    yield
                t = deref(t.args[1])
                i += 1

        return fn

    b.register("nth0", 3, _nth(0), nondeterministic=True)
    b.register("nth1", 3, _nth(1), nondeterministic=True)

    @det("reverse", 2)
    def _reverse(ctx: CallContext, lst: Term, rev: Term) -> bool:
        return ctx.unify(rev, make_list(list(reversed(_need_list(lst)))))

    @det("msort", 2)
    def _msort(ctx: CallContext, lst: Term, out: Term) -> bool:
        return ctx.unify(out, make_list(sorted(_need_list(lst), key=sort_key)))

    @det("sort", 2)
    def _sort(ctx: CallContext, lst: Term, out: Term) -> bool:
        from artprof_server.query.engine import sort_unique

        return ctx.unify(out, make_list(sort_unique(_need_list(lst))))

    @det("sort", 4)
    def _sort4(ctx: CallContext, key: Term, order: Term, lst: Term, out: Term) -> bool:
        k = _need_int(key)
        _need_bound(order)
        if type(order) is not Atom or order.name not in ("@<", "@>", "@=<", "@>="):
            raise QueryTypeError(
                f"Domain error: `order' expected, found `{term_to_text(order, True)}'"
            )
        items = _need_list(lst)

        def key_of(item: Term) -> Term:
            if k == 0:
                return item
            item = deref(item)
            if type(item) is not Struct or k > len(item.args):
                raise type_error("compound", item)
            return item.args[k - 1]

        keyed = [(key_of(item), item) for item in items]
        descending = order.name in ("@>", "@>=")
        keyed.sort(key=lambda p: sort_key(p[0]), reverse=descending)
        if order.name in ("@<", "@>"):
            deduped: list[tuple[Term, Term]] = []
            for pair in keyed:
                if not deduped or compare(deduped[-1][0], pair[0]) != 0:
                    deduped.append(pair)
            keyed = deduped
        return ctx.unify(out, make_list([item for _, item in keyed]))

    @det("keysort", 2)
    def _keysort(ctx: CallContext, lst: Term, out: Term) -> bool:
        items = _need_list(lst)
        pairs = []
        for item in items:
            if type(item) is not Struct or item.name != "-" or len(item.args) != 2:
                _need_bound(item)
                raise type_error("pair", item)
            pairs.append(item)
        pairs.sort(key=lambda p: sort_key(p.args[0]))
        return ctx.unify(out, make_list(pairs))

    @det("list_to_set", 2)
    def _list_to_set(ctx: CallContext, lst: Term, out: Term) -> bool:
        result: list[Term] = []
        seen: set[Any] = set()
        for item in _need_list(lst):
            t = type(item)
            if t in (Atom, int, str, float):
                key = (t, item if t is not Atom else id(item))
                if key in seen:
                    continue
                seen.add(key)
                result.append(item)
            elif not any(compare(item, r) == 0 for r in result):
                result.append(item)
        return ctx.unify(out, make_list(result))

    def _numbers(lst: Term) -> list[int | float]:
        return [evaluate(x) for x in _need_list(lst)]

    @det("sum_list", 2)
    def _sum_list(ctx: CallContext, lst: Term, s: Term) -> bool:
        total: int | float = 0
        for v in _numbers(lst):
            total += v
        return ctx.unify(s, total)

    b.register("sumlist", 2, _sum_list)

    @det("max_list", 2)
    def _max_list(ctx: CallContext, lst: Term, m: Term) -> bool:
        values = _numbers(lst)
        return bool(values) and ctx.unify(m, _extreme(values, True))

    @det("min_list", 2)
    def _min_list(ctx: CallContext, lst: Term, m: Term) -> bool:
        values = _numbers(lst)
        return bool(values) and ctx.unify(m, _extreme(values, False))

    @det("max_member", 2)
    def _max_member(ctx: CallContext, m: Term, lst: Term) -> bool:
        items = _need_list(lst)
        if not items:
            return False
        best = items[0]
        for item in items[1:]:
            if compare(item, best) > 0:
                best = item
        return ctx.unify(m, best)

    @det("min_member", 2)
    def _min_member(ctx: CallContext, m: Term, lst: Term) -> bool:
        items = _need_list(lst)
        if not items:
            return False
        best = items[0]
        for item in items[1:]:
            if compare(item, best) < 0:
                best = item
        return ctx.unify(m, best)

    @det("numlist", 3)
    def _numlist(ctx: CallContext, low: Term, high: Term, out: Term) -> bool:
        lo, hi = _need_int(low), _need_int(high)
        return lo <= hi and ctx.unify(out, make_list(list(range(lo, hi + 1))))

    @det("flatten", 2)
    def _flatten(ctx: CallContext, lst: Term, out: Term) -> bool:
        result: list[Term] = []
        stack = [lst]
        while stack:
            t = deref(stack.pop())
            if t is NIL:
                continue
            if type(t) is Struct and t.name == LIST_FUNCTOR and len(t.args) == 2:
                stack.append(t.args[1])
                stack.append(t.args[0])
            else:
                result.append(t)
        return ctx.unify(out, make_list(result))

    @det("pairs_keys_values", 3)
    def _pkv(ctx: CallContext, pairs: Term, keys: Term, values: Term) -> bool:
        items = list_to_python(pairs)
        if items is not None:
            ks, vs = [], []
            for p in items:
                if type(p) is Struct and p.name == "-" and len(p.args) == 2:
                    ks.append(p.args[0])
                    vs.append(p.args[1])
                else:
                    k, v = Var(), Var()
                    if not ctx.unify(p, Struct("-", (k, v))):
                        return False
                    ks.append(k)
                    vs.append(v)
            return ctx.unify(keys, make_list(ks)) and ctx.unify(values, make_list(vs))
        ks2 = _need_list(keys)
        vs2 = _need_list(values)
        if len(ks2) != len(vs2):
            return False
        built = [Struct("-", (k, v)) for k, v in zip(ks2, vs2, strict=True)]
        return ctx.unify(pairs, make_list(built))


def _extreme(values: list[int | float], largest: bool) -> int | float:
    best = values[0]
    for v in values[1:]:
        if (v > best) if largest else (v < best):
            best = v
    return best


# ------------------------------------------------------------ atoms/strings


def _register_text(b: Builtins) -> None:
    det = b.deterministic

    def _concat(make: Callable[[str], Term]) -> Callable[..., Gen]:
        def fn(ctx: CallContext, a: Term, c: Term, whole: Term) -> Gen:
            if type(a) is not Var and type(c) is not Var:
                if ctx.unify(whole, make(text_of(a) + text_of(c))):
                    yield
                return
            if type(whole) is Var:
                raise inst_error()
            text = text_of(whole)
            for i in range(len(text) + 1):
                if ctx.unify(a, make(text[:i])) and ctx.unify(c, make(text[i:])):
                    yield
                ctx.undo()

        return fn

    b.register("atom_concat", 3, _concat(Atom), nondeterministic=True)
    b.register("string_concat", 3, _concat(str), nondeterministic=True)

    @det("atom_string", 2)
    def _atom_string(ctx: CallContext, a: Term, s: Term) -> bool:
        if type(a) is not Var:
            return ctx.unify(s, text_of(a))
        return ctx.unify(a, Atom(text_of(s)))

    @det("atom_number", 2)
    def _atom_number(ctx: CallContext, a: Term, n: Term) -> bool:
        if type(a) is Var:
            if type(n) is Var:
                raise inst_error()
            if type(n) not in (int, float):
                raise type_error("number", n)
            return ctx.unify(a, Atom(text_of(n)))
        if type(a) is not Atom:
            raise type_error("atom", a)
        value = _parse_number(a.name)
        return value is not None and ctx.unify(n, value)

    @det("number_string", 2)
    def _number_string(ctx: CallContext, n: Term, s: Term) -> bool:
        if type(s) is not Var:
            value = _parse_number(text_of(s))
            if value is None:
                raise QuerySyntaxError(f"syntax error: illegal number {text_of(s)!r}")
            return ctx.unify(n, value)
        if type(n) not in (int, float):
            _need_bound(n)
            raise type_error("number", n)
        return ctx.unify(s, text_of(n))

    def _number_text(to_item: Callable[[str], Term]) -> Callable[..., bool]:
        """number_codes/2 and number_chars/2: the same relation, items of two kinds."""

        def fn(ctx: CallContext, n: Term, items: Term) -> bool:
            if type(n) is not Var:
                if type(n) not in (int, float):
                    raise type_error("number", n)
                return ctx.unify(items, make_list([to_item(c) for c in text_of(n)]))
            value = _parse_number(text_of(items))
            if value is None:
                raise QuerySyntaxError(f"syntax error: illegal number {text_of(items)!r}")
            return ctx.unify(n, value)

        return fn

    b.register("number_codes", 2, _number_text(ord))
    b.register("number_chars", 2, _number_text(Atom))

    @det("atom_length", 2)
    def _atom_length(ctx: CallContext, a: Term, n: Term) -> bool:
        if type(n) is not Var and type(n) is not int:
            raise type_error("integer", n)
        return ctx.unify(n, len(text_of(a)))

    b.register("string_length", 2, _atom_length)

    def _chars(make: Callable[[str], Term], to_item: Callable[[str], Term]) -> Callable[..., bool]:
        def fn(ctx: CallContext, a: Term, items: Term) -> bool:
            if type(a) is not Var:
                return ctx.unify(items, make_list([to_item(c) for c in text_of(a)]))
            return ctx.unify(a, make(text_of(items)))

        return fn

    b.register("atom_chars", 2, _chars(Atom, Atom))
    b.register("atom_codes", 2, _chars(Atom, ord))
    b.register("string_chars", 2, _chars(str, Atom))
    b.register("string_codes", 2, _chars(str, ord))

    @det("char_code", 2)
    def _char_code(ctx: CallContext, c: Term, code: Term) -> bool:
        if type(c) is Atom:
            if len(c.name) != 1:
                raise type_error("character", c)
            return ctx.unify(code, ord(c.name))
        return ctx.unify(c, Atom(chr(_need_int(code))))

    @det("string_to_atom", 2)
    def _string_to_atom(ctx: CallContext, s: Term, a: Term) -> bool:
        if type(s) is not Var:
            return ctx.unify(a, Atom(text_of(s)))
        return ctx.unify(s, text_of(a))

    @det("string", 1, replace=True)
    def _is_string(ctx: CallContext, s: Term) -> bool:
        return type(s) is str

    @det("term_to_atom", 2)
    def _term_to_atom(ctx: CallContext, t: Term, a: Term) -> bool:
        if type(a) is not Var:
            parsed = _parser.parse_term(text_of(a), ctx.kb.prefixes)
            return ctx.unify(t, parsed)
        return ctx.unify(a, Atom(term_to_text(t, quoted=True)))

    @det("term_string", 2)
    def _term_string(ctx: CallContext, t: Term, s: Term) -> bool:
        if type(s) is not Var:
            return ctx.unify(t, _parser.parse_term(text_of(s), ctx.kb.prefixes))
        return ctx.unify(s, term_to_text(t, quoted=True))

    @det("atom_to_term", 3)
    def _atom_to_term(ctx: CallContext, a: Term, t: Term, bindings: Term) -> bool:
        term, variables = _parser.parse_query(text_of(a), ctx.kb.prefixes)
        pairs = [Struct("=", (Atom(n), v)) for n, v in variables.items()]
        return ctx.unify(t, term) and ctx.unify(bindings, make_list(pairs))

    @det("read_term_from_atom", 3)
    def _read_term_from_atom(ctx: CallContext, a: Term, t: Term, options: Term) -> bool:
        return ctx.unify(t, _parser.parse_term(text_of(a), ctx.kb.prefixes))

    for name, fn in (("upcase_atom", str.upper), ("downcase_atom", str.lower)):
        b.register(name, 2, _case(fn, Atom))
    for name, fn in (("string_upper", str.upper), ("string_lower", str.lower)):
        b.register(name, 2, _case(fn, str))

    def _sub(make: Callable[[str], Term]) -> Callable[..., Gen]:
        def fn(
            ctx: CallContext, whole: Term, before: Term, length: Term, after: Term, sub: Term
        ) -> Gen:
            text = text_of(whole)
            n = len(text)
            if type(sub) is not Var:
                part = text_of(sub)
                m = len(part)
                start = text.find(part)
                while start != -1:
                    if (
                        ctx.unify(before, start)
                        and ctx.unify(length, m)
                        and ctx.unify(after, n - start - m)
                    ):
                        yield
                    ctx.undo()
                    start = text.find(part, start + 1)
                return
            b_fixed = before if type(before) is int else None
            l_fixed = length if type(length) is int else None
            a_fixed = after if type(after) is int else None
            starts = [b_fixed] if b_fixed is not None else range(n + 1)
            for start in starts:
                if start < 0 or start > n:
                    continue
                if l_fixed is not None:
                    lengths: Any = [l_fixed]
                elif a_fixed is not None:
                    lengths = [n - start - a_fixed]
                else:
                    lengths = range(n - start + 1)
                for m in lengths:
                    if m < 0 or start + m > n:
                        continue
                    if (
                        ctx.unify(before, start)
                        and ctx.unify(length, m)
                        and ctx.unify(after, n - start - m)
                        and ctx.unify(sub, make(text[start : start + m]))
                    ):
                        yield
                    ctx.undo()

        return fn

    b.register("sub_atom", 5, _sub(Atom), nondeterministic=True)
    b.register("sub_string", 5, _sub(str), nondeterministic=True)

    @det("split_string", 4)
    def _split_string(ctx: CallContext, s: Term, seps: Term, pad: Term, out: Term) -> bool:
        text = text_of(s)
        sep_chars = set(text_of(seps))
        pad_chars = text_of(pad)
        parts: list[str] = []
        if sep_chars:
            current: list[str] = []
            for ch in text:
                if ch in sep_chars:
                    parts.append("".join(current))
                    current = []
                else:
                    current.append(ch)
            parts.append("".join(current))
        else:
            parts = [text]
        return ctx.unify(out, make_list([p.strip(pad_chars) for p in parts]))

    @det("atomic_list_concat", 2)
    def _alc2(ctx: CallContext, lst: Term, out: Term) -> bool:
        return ctx.unify(out, Atom("".join(text_of(x) for x in _need_list(lst))))

    @det("atomic_list_concat", 3)
    def _alc3(ctx: CallContext, lst: Term, sep: Term, out: Term) -> bool:
        separator = text_of(sep)
        items = list_to_python(lst)
        if items is not None and all(type(x) is not Var for x in items):
            return ctx.unify(out, Atom(separator.join(text_of(x) for x in items)))
        if type(out) is Var:
            raise inst_error()
        if not separator:
            raise QueryTypeError("Domain error: `non_empty_atom' expected, found `'''")
        parts = [Atom(p) for p in text_of(out).split(separator)]
        return ctx.unify(lst, make_list(parts))

    b.register("concat_atom", 2, _alc2)
    b.register("concat_atom", 3, _alc3)

    @det("sformat", 3)
    def _sformat(ctx: CallContext, s: Term, fmt: Term, args: Term) -> bool:
        return ctx.unify(s, format_text(ctx, fmt, args))

    @det("text_concat", 3)
    def _text_concat(ctx: CallContext, a: Term, c: Term, whole: Term) -> bool:
        joined = text_of(a) + text_of(c)
        return ctx.unify(whole, joined if type(a) is str or type(c) is str else Atom(joined))


def _case(fn: Callable[[str], str], make: Callable[[str], Term]) -> Callable[..., bool]:
    def builtin(ctx: CallContext, a: Term, out: Term) -> bool:
        return ctx.unify(out, make(fn(text_of(a))))

    return builtin


# ------------------------------------------------------------------ format


def format_text(ctx: CallContext | None, fmt: Term, args: Term) -> str:
    """SWI ``format/2`` directives ~w ~p ~q ~a ~d ~D ~s ~e ~f ~g ~n ~c ~r ~e ~i ~* ~~
    (column directives ~t ~| ~+ are accepted and ignored)."""
    text = text_of(fmt, "text")
    items = list_to_python(args)
    if items is None:
        items = [args]
    out: list[str] = []
    i = 0
    n = len(text)
    pos = 0

    def next_arg() -> Term:
        nonlocal pos
        if pos >= len(items):
            raise QueryError(f"format/2: not enough arguments for {text!r}")
        value = items[pos]
        pos += 1
        return deref(value)

    while i < n:
        ch = text[i]
        if ch != "~":
            out.append(ch)
            i += 1
            continue
        i += 1
        if i >= n:
            raise QueryError(f"format/2: truncated directive in {text!r}")
        numeric: int | None = None
        if text[i] == "*":
            numeric = _need_int(next_arg())
            i += 1
        elif text[i] == "`":
            numeric = ord(text[i + 1])
            i += 2
        else:
            start = i
            while i < n and text[i].isdigit():
                i += 1
            if i > start:
                numeric = int(text[start:i])
        d = text[i]
        i += 1
        if d == "w" or d == "p":
            out.append(term_to_text(next_arg()))
        elif d == "q":
            out.append(term_to_text(next_arg(), quoted=True))
        elif d == "a":
            value = next_arg()
            _need_bound(value)
            out.append(text_of(value))
        elif d in ("d", "D"):
            value = next_arg()
            if type(value) is not int:
                _need_bound(value)
                raise type_error("integer", value)
            digits = str(abs(value))
            if numeric:
                digits = digits.rjust(numeric + 1, "0")
                digits = digits[:-numeric] + "." + digits[-numeric:]
            if d == "D":
                whole, dot, frac = digits.partition(".")
                whole = f"{int(whole):,}"
                digits = whole + dot + frac
            out.append(("-" if value < 0 else "") + digits)
        elif d == "s":
            out.append(text_of(next_arg(), "text"))
        elif d in ("e", "f", "g"):
            value = evaluate(next_arg())
            places = 6 if numeric is None else numeric
            out.append(f"{float(value):.{places}{d}}")
        elif d == "n":
            out.append("\n" * (numeric or 1))
        elif d == "c":
            out.append(chr(_need_int(next_arg())) * (numeric or 1))
        elif d == "r":
            value = _need_int(next_arg())
            out.append(_radix(value, numeric or 8))
        elif d == "i":
            next_arg()
        elif d == "~":
            out.append("~")
        elif d in ("t", "|", "+"):
            pass
        else:
            raise QueryError(f"format/2: unknown directive ~{d} in {text!r}")
    return "".join(out)


def _radix(value: int, base: int) -> str:
    digits = "0123456789abcdefghijklmnopqrstuvwxyz"
    if value == 0:
        return "0"
    sign = "-" if value < 0 else ""
    value = abs(value)
    out = []
    while value:
        value, r = divmod(value, base)
        out.append(digits[r])
    return sign + "".join(reversed(out))


def _register_output(b: Builtins) -> None:
    det = b.deterministic

    @det("format", 1)
    def _format1(ctx: CallContext, fmt: Term) -> bool:
        ctx.output.append(format_text(ctx, fmt, NIL))
        return True

    @det("format", 2)
    def _format2(ctx: CallContext, fmt: Term, args: Term) -> bool:
        ctx.output.append(format_text(ctx, fmt, args))
        return True

    @det("format", 3)
    def _format3(ctx: CallContext, sink: Term, fmt: Term, args: Term) -> bool:
        text = format_text(ctx, fmt, args)
        if type(sink) is Struct and len(sink.args) == 1:
            target = sink.args[0]
            kind = sink.name
            if kind == "atom":
                return ctx.unify(target, Atom(text))
            if kind == "string":
                return ctx.unify(target, text)
            if kind == "codes":
                return ctx.unify(target, make_list([ord(c) for c in text]))
            if kind == "chars":
                return ctx.unify(target, make_list([Atom(c) for c in text]))
        _need_bound(sink)
        ctx.output.append(text)
        return True

    def _writer(quoted: bool, newline: bool) -> Callable[[CallContext, Term], bool]:
        def fn(ctx: CallContext, t: Term) -> bool:
            ctx.output.append(term_to_text(t, quoted=quoted) + ("\n" if newline else ""))
            return True

        return fn

    b.register("write", 1, _writer(False, False))
    b.register("print", 1, _writer(False, False))
    b.register("writeln", 1, _writer(False, True))
    b.register("writeq", 1, _writer(True, False))
    b.register("write_canonical", 1, _writer(True, False))

    @det("nl", 0)
    def _nl(ctx: CallContext) -> bool:
        ctx.output.append("\n")
        return True

    @det("tab", 1)
    def _tab(ctx: CallContext, n: Term) -> bool:
        ctx.output.append(" " * int(evaluate(n)))
        return True

    @det("print_message", 2)
    def _print_message(ctx: CallContext, kind: Term, message: Term) -> bool:
        return True


# ---------------------------------------------------------------- database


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
        _need_bound(name, arity)
        if type(name) is not Atom:
            raise type_error("atom", name)
        return [(name.name, _need_int(arity))]
    _need_bound(spec)
    raise type_error("predicate_indicator", spec)


def _register_db(b: Builtins) -> None:
    det = b.deterministic

    @det("assertz", 1)
    def _assertz(ctx: CallContext, clause: Term) -> bool:
        ctx.engine.assert_clause(clause, ctx._machine.dbh)
        return True

    b.register("assert", 1, _assertz)

    @det("asserta", 1)
    def _asserta(ctx: CallContext, clause: Term) -> bool:
        ctx.engine.assert_clause(clause, ctx._machine.dbh, front=True)
        return True

    @b.nondeterministic("retract", 1)
    def _retract(ctx: CallContext, clause: Term) -> Gen:
        from artprof_server.query.engine import clause_parts

        head, body = clause_parts(clause)
        key = _pred_key(head)
        dbh = ctx._machine.dbh
        pred = dbh.preds.get(key)
        if pred is None:
            return
        pattern = Struct(":-", (head, body))
        for stored in pred.clauses:
            copy = resolve(stored.term)
            shead, sbody = clause_parts(copy)
            if ctx.unify(pattern, Struct(":-", (shead, sbody))) and ctx.engine.remove_clause(
                key, stored, dbh
            ):
                yield
            ctx.undo()

    @det("retractall", 1)
    def _retractall(ctx: CallContext, head: Term) -> bool:
        from artprof_server.query.engine import clause_parts

        key = _pred_key(head)
        dbh = ctx._machine.dbh
        pred = dbh.preds.get(key)
        if pred is None:
            ctx.engine.declare_dynamic(key, dbh)
            return True
        for stored in pred.clauses:
            shead, _ = clause_parts(resolve(stored.term))
            if ctx._machine.can_unify(head, shead):
                ctx.engine.remove_clause(key, stored, dbh)
        return True

    @b.nondeterministic("clause", 2)
    def _clause(ctx: CallContext, head: Term, body: Term) -> Gen:
        from artprof_server.query.engine import clause_parts

        key = _pred_key(head)
        pred = ctx._machine.dbh.preds.get(key)
        if pred is None:
            return
        for stored in pred.clauses:
            shead, sbody = clause_parts(resolve(stored.term))
            if ctx.unify(head, shead) and ctx.unify(body, sbody):
                yield
            ctx.undo()

    @det("dynamic", 1)
    def _dynamic(ctx: CallContext, spec: Term) -> bool:
        source = ctx._machine.source or "<dynamic>"
        for key in _indicator_keys(spec):
            ctx.engine.declare_dynamic(key, ctx._machine.dbh, source=source)
        return True

    for name in (
        "discontiguous",
        "multifile",
        "table",
        "module",
        "use_module",
        "ensure_loaded",
        "set_prolog_flag",
        "style_check",
    ):
        arity = 2 if name in ("module", "set_prolog_flag", "use_module") else 1
        b.register(name, arity, _accept)
    b.register("use_module", 1, _accept)

    @det("current_predicate", 1)
    def _current_predicate(ctx: CallContext, spec: Term) -> bool:
        if type(spec) is Struct and spec.name == "/" and len(spec.args) == 2:
            name, arity = deref(spec.args[0]), deref(spec.args[1])
            if type(name) is Atom and type(arity) is int:
                pred = ctx._machine.dbh.preds.get((name.name, arity))
                return pred is not None and not pred.library and bool(pred.clauses)
            for key, pred in ctx._machine.dbh.preds.items():
                if pred.library or not pred.clauses:
                    continue
                if ctx.unify(spec, Struct("/", (Atom(key[0]), key[1]))):
                    return True
            return False
        raise type_error("predicate_indicator", spec)


def _accept(ctx: CallContext, *args: Term) -> bool:
    return True


def _register_misc(b: Builtins) -> None:
    det = b.deterministic

    @det("get_time", 1)
    def _get_time(ctx: CallContext, t: Term) -> bool:
        return ctx.unify(t, time.time())

    @det("statistics", 2)
    def _statistics(ctx: CallContext, key: Term, value: Term) -> bool:
        _need_bound(key)
        name = key.name if type(key) is Atom else ""
        if name in ("cputime", "process_cputime"):
            return ctx.unify(value, time.process_time())
        if name in ("runtime", "walltime", "real_time"):
            ms = int((time.process_time() if name == "runtime" else time.time()) * 1000)
            return ctx.unify(value, make_list([ms, 0]))
        raise QueryTypeError(f"Domain error: `statistics_key' expected, found `{name}'")


PRELUDE = r"""
append([], L, L).
append([H|T], L, [H|R]) :- append(T, L, R).
append([], []).
append([L|Ls], As) :- append(L, Ws, As), append(Ls, Ws).
member(X, [X|_]).
member(X, [_|T]) :- member(X, T).
select(X, [X|T], T).
select(X, [H|T], [H|R]) :- select(X, T, R).
selectchk(X, L, R) :- select(X, L, R), !.
select(X, Xs, Y, Ys) :- '$select4'(Xs, X, Y, Ys).
'$select4'([X|T], X, Y, [Y|T]).
'$select4'([H|T], X, Y, [H|T2]) :- '$select4'(T, X, Y, T2).
exclude(_, [], []).
exclude(P, [H|T], R) :- ( call(P, H) -> R = R1 ; R = [H|R1] ), exclude(P, T, R1).
include(_, [], []).
include(P, [H|T], R) :- ( call(P, H) -> R = [H|R1] ; R = R1 ), include(P, T, R1).
partition(_, [], [], []).
partition(P, [H|T], I, E) :-
    ( call(P, H) -> I = [H|I1], E = E1 ; I = I1, E = [H|E1] ),
    partition(P, T, I1, E1).
maplist(_, []).
maplist(G, [A|As]) :- call(G, A), maplist(G, As).
maplist(_, [], []).
maplist(G, [A|As], [B|Bs]) :- call(G, A, B), maplist(G, As, Bs).
maplist(_, [], [], []).
maplist(G, [A|As], [B|Bs], [C|Cs]) :- call(G, A, B, C), maplist(G, As, Bs, Cs).
maplist(_, [], [], [], []).
maplist(G, [A|As], [B|Bs], [C|Cs], [D|Ds]) :- call(G, A, B, C, D), maplist(G, As, Bs, Cs, Ds).
foldl(G, L, V0, V) :- '$foldl'(L, G, V0, V).
'$foldl'([], _, V, V).
'$foldl'([X|Xs], G, V0, V) :- call(G, X, V0, V1), '$foldl'(Xs, G, V1, V).
foldl(G, L1, L2, V0, V) :- '$foldl'(L1, L2, G, V0, V).
'$foldl'([], [], _, V, V).
'$foldl'([X|Xs], [Y|Ys], G, V0, V) :- call(G, X, Y, V0, V1), '$foldl'(Xs, Ys, G, V1, V).
foldl(G, L1, L2, L3, V0, V) :- '$foldl'(L1, L2, L3, G, V0, V).
'$foldl'([], [], [], _, V, V).
'$foldl'([X|Xs], [Y|Ys], [Z|Zs], G, V0, V) :-
    call(G, X, Y, Z, V0, V1), '$foldl'(Xs, Ys, Zs, G, V1, V).
last([X|Xs], Last) :- '$last'(Xs, X, Last).
'$last'([], Last, Last).
'$last'([X|Xs], _, Last) :- '$last'(Xs, X, Last).
permutation([], []).
permutation(L, [H|T]) :- select(H, L, R), permutation(R, T).
delete([], _, []).
delete([H|T], X, R) :- ( H \= X -> R = [H|R1] ; R = R1 ), delete(T, X, R1).
subtract([], _, []).
subtract([H|T], L, R) :- ( memberchk(H, L) -> R = R1 ; R = [H|R1] ), subtract(T, L, R1).
intersection([], _, []).
intersection([H|T], L, R) :- ( memberchk(H, L) -> R = [H|R1] ; R = R1 ), intersection(T, L, R1).
union([], L, L).
union([H|T], L, R) :- ( memberchk(H, L) -> R = R1 ; R = [H|R1] ), union(T, L, R1).
pairs_keys([], []).
pairs_keys([K-_|T], [K|Ks]) :- pairs_keys(T, Ks).
pairs_values([], []).
pairs_values([_-V|T], [V|Vs]) :- pairs_values(T, Vs).
predsort(P, L, Sorted) :-
    length(L, N),
    '$predsort'(P, N, L, _, Sorted1), !,
    Sorted = Sorted1.
'$predsort'(P, 2, [X1,X2|L], L, R) :- !,
    call(P, Delta, X1, X2),
    '$sort2'(Delta, X1, X2, R).
'$predsort'(_, 1, [X|L], L, [X]) :- !.
'$predsort'(_, 0, L, L, []) :- !.
'$predsort'(P, N, L1, L3, R) :-
    N1 is N // 2, plus(N1, N2, N),
    '$predsort'(P, N1, L1, L2, R1),
    '$predsort'(P, N2, L2, L3, R2),
    '$predmerge'(P, R1, R2, R).
'$sort2'(<, X1, X2, [X1,X2]).
'$sort2'(=, X1, _, [X1]).
'$sort2'(>, X1, X2, [X2,X1]).
'$predmerge'(_, [], R, R) :- !.
'$predmerge'(_, R, [], R) :- !.
'$predmerge'(P, [H1|T1], [H2|T2], Result) :-
    call(P, Delta, H1, H2), !,
    '$predmerge_'(Delta, P, H1, H2, T1, T2, Result).
'$predmerge_'(<, P, H1, H2, T1, T2, [H1|R]) :- '$predmerge'(P, T1, [H2|T2], R).
'$predmerge_'(=, P, H1, _, T1, T2, [H1|R]) :- '$predmerge'(P, T1, T2, R).
'$predmerge_'(>, P, H1, H2, T1, T2, [H2|R]) :- '$predmerge'(P, [H1|T1], T2, R).
bagof(T, G, L) :- '$strip_carets'(G, G1), findall(T, G1, L), L \== [].
setof(T, G, S) :- '$strip_carets'(G, G1), findall(T, G1, L), L \== [], sort(L, S).
'$strip_carets'(G, G) :- var(G), !.
'$strip_carets'(_^G, G1) :- !, '$strip_carets'(G, G1).
'$strip_carets'(G, G).
"""
