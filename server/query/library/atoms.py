"""Atoms, strings, chars and codes."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from artprof_server.query import iso
from artprof_server.query import parser as _parser
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import (
    Gen,
    bounded,
    inst_error,
    need_bound,
    need_int,
    parse_number,
    text_limit,
    text_of,
    text_of_list,
    type_error,
)
from artprof_server.query.library.output import format_text
from artprof_server.query.library.registry import (
    define,
    deterministic,
    nondeterministic,
)
from artprof_server.query.terms import (
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    list_end,
    list_to_python,
    make_list,
)
from artprof_server.query.writer import term_to_text


def _text(term: Term, what: str = "atomic", empty_list: bool = False) -> str:
    """:func:`text_of` with the type SWI-Prolog names in its error (``text``, ``atom``,
    ``string``, ...). ``[]`` is not an atom in SWI 7+: where SWI reads it as the empty
    code list (``empty_list``) its text is empty, elsewhere it is a type error."""
    if term is NIL:
        if empty_list:
            return ""
        raise type_error("atom" if what in ("atomic", "atom") else what, term)
    return text_of(term, what)


def _concat(make: Callable[[str], Term]) -> Callable[..., Gen]:
    def fn(ctx: CallContext, a: Term, c: Term, whole: Term) -> Gen:
        if type(a) is not Var and type(c) is not Var:
            left, right = _text(a), _text(c)
            text_limit.check(len(left) + len(right))
            if ctx.unify(whole, make(left + right)):
                yield
            return
        if type(whole) is Var:
            raise inst_error()
        text = _text(whole)
        for i in range(len(text) + 1):
            if ctx.unify(a, make(text[:i])) and ctx.unify(c, make(text[i:])):
                yield
            ctx.undo()

    return fn


def _case(fn: Callable[[str], str], make: Callable[[str], Term]) -> Callable[..., bool]:
    def builtin(ctx: CallContext, a: Term, out: Term) -> bool:
        return ctx.unify(out, make(fn(_text(a))))

    return builtin


define("atom_concat", 3, _concat(Atom), nondeterministic=True)
define("string_concat", 3, _concat(str), nondeterministic=True)


@deterministic("atom_string", 2)
def _atom_string(ctx: CallContext, a: Term, s: Term) -> bool:
    if type(a) is not Var:
        return ctx.unify(s, _text(a, "atom", empty_list=True))
    return ctx.unify(a, Atom(_text(s, "string", empty_list=True)))


@deterministic("atomics_to_string", 2)
def _atomics_to_string(ctx: CallContext, items: Term, string: Term) -> bool:
    """The texts of a list of atomic terms (atoms, strings, numbers) joined in a string."""
    return ctx.unify(string, "".join(_text(x, "text") for x in _bound_items(items)))


@deterministic("text_to_string", 2)
def _text_to_string(ctx: CallContext, text: Term, string: Term) -> bool:
    """An atom, a string or a list of characters (or of codes: not both) as a string;
    ``[]`` is the empty one and numbers are not text, as in SWI-Prolog. A bound
    ``string`` is compared by its text (``text_to_string(abc, abc)`` holds)."""
    if type(text) is int or type(text) is float:
        raise type_error("text", text)
    found = _text(text, "text", empty_list=True)
    if type(string) is Atom:
        return string.name == found
    return ctx.unify(string, found)


@deterministic("atom_number", 2)
def _atom_number(ctx: CallContext, a: Term, n: Term) -> bool:
    if type(a) is Var:
        if type(n) is Var:
            raise inst_error()
        if type(n) not in (int, float):
            raise type_error("number", n)
        return ctx.unify(a, Atom(text_of(n)))
    if type(a) is not Atom or a is NIL:
        raise type_error("atom", a)
    value = _strict_number(a.name)
    return value is not None and ctx.unify(n, value)


def _strict_number(text: str) -> int | float | None:
    """The number the whole text spells, without white space around it (atom_number/2,
    number_string/2 in SWI-Prolog fail on ``' 12'`` and ``'12 '``)."""
    if not text or text != text.strip():
        return None
    return parse_number(text)


@deterministic("number_string", 2)
def _number_string(ctx: CallContext, n: Term, s: Term) -> bool:
    if type(s) is not Var:
        if type(s) is Struct and s.name != ".":
            raise type_error("list", s)
        # SWI: number_string/2 fails (no syntax error) on text that is not a number
        value = _strict_number(_text(s, "string", empty_list=True))
        return value is not None and ctx.unify(n, value)
    if type(n) not in (int, float):
        need_bound(n)
        raise type_error("number", n)
    return ctx.unify(s, text_of(n))


def _number_text(to_item: Callable[[str], Term]) -> Callable[..., bool]:
    """number_codes/2 and number_chars/2: the same relation, items of two kinds."""

    def fn(ctx: CallContext, n: Term, items: Term) -> bool:
        if type(n) is not Var:
            if type(n) not in (int, float):
                raise type_error("number", n)
            return ctx.unify(items, make_list([to_item(c) for c in text_of(n)]))
        text = _text(items, "list", empty_list=True)
        # as SWI: leading layout is skipped, anything after the number is an error
        stripped = text.lstrip()
        value = _strict_number(stripped) if "/*" not in stripped else None
        if value is None:
            raise iso.syntax_error("illegal_number")
        return ctx.unify(n, value)

    return fn


define("number_codes", 2, _number_text(ord))
define("number_chars", 2, _number_text(Atom))


@deterministic("atom_length", 2)
def _atom_length(ctx: CallContext, a: Term, n: Term) -> bool:
    if type(n) is not Var and type(n) is not int:
        raise type_error("integer", n)
    return ctx.unify(n, len(_text(a, "text", empty_list=True)))


define("string_length", 2, _atom_length)


def _chars(
    make: Callable[[str], Term], to_item: Callable[[str], Term], what: str
) -> Callable[..., bool]:
    def fn(ctx: CallContext, a: Term, items: Term) -> bool:
        if type(a) is not Var:
            text = _text(a, what, empty_list=what == "text")
            return ctx.unify(items, make_list([to_item(c) for c in text]))
        if items is NIL:
            return ctx.unify(a, make(""))
        if type(items) is str:
            return ctx.unify(a, make(items))
        if type(items) is not Struct:
            if type(items) is Var:
                raise inst_error()
            raise type_error("list", items)
        return ctx.unify(a, make(bounded(text_of_list(items))))

    return fn


define("atom_chars", 2, _chars(Atom, Atom, "atom"))
define("atom_codes", 2, _chars(Atom, ord, "atom"))
define("string_chars", 2, _chars(str, Atom, "text"))
define("string_codes", 2, _chars(str, ord, "text"))


@deterministic("char_code", 2)
def _char_code(ctx: CallContext, c: Term, code: Term) -> bool:
    if type(c) is Atom:
        if len(c.name) != 1:
            raise type_error("character", c)
        return ctx.unify(code, ord(c.name))
    if type(c) is not Var:
        raise type_error("character", c)
    n = need_int(code)
    if not 0 <= n <= 0x10FFFF:
        raise type_error("character_code", n)
    return ctx.unify(c, Atom(chr(n)))


@deterministic("string_to_atom", 2)
def _string_to_atom(ctx: CallContext, s: Term, a: Term) -> bool:
    if type(s) is not Var:
        return ctx.unify(a, Atom(_text(s, "string", empty_list=True)))
    return ctx.unify(s, _text(a))


@deterministic("string", 1)
def _is_string(ctx: CallContext, s: Term) -> bool:
    return type(s) is str


@deterministic("term_to_atom", 2)
def _term_to_atom(ctx: CallContext, t: Term, a: Term) -> bool:
    if type(a) is not Var:
        return ctx.unify(t, _read_text(ctx, _text(a, "text", empty_list=True)))
    return ctx.unify(a, Atom(bounded(term_to_text(t, quoted=True))))


@deterministic("term_string", 2)
def _term_string(ctx: CallContext, t: Term, s: Term) -> bool:
    if type(s) is not Var:
        return ctx.unify(t, _read_text(ctx, _text(s, "text", empty_list=True)))
    return ctx.unify(s, term_to_text(t, quoted=True))


@deterministic("atom_to_term", 3)
def _atom_to_term(ctx: CallContext, a: Term, t: Term, bindings: Term) -> bool:
    text = _text(a, "text", empty_list=True)
    if not text.strip():
        return ctx.unify(t, END_OF_FILE) and ctx.unify(bindings, NIL)
    term, variables = _parser.parse_query(text, ctx.kb.prefixes, None, ctx.flags.double_quotes)
    pairs = [Struct("=", (Atom(n), v)) for n, v in variables.items()]
    return ctx.unify(t, term) and ctx.unify(bindings, make_list(pairs))


@deterministic("read_term_from_atom", 3)
def _read_term_from_atom(ctx: CallContext, a: Term, t: Term, options: Term) -> bool:
    return ctx.unify(t, _read_text(ctx, _text(a, "text", empty_list=True)))


END_OF_FILE = Atom("end_of_file")


def _read_text(ctx: CallContext, text: str) -> Term:
    """The term the text spells; empty text (or only layout) reads as ``end_of_file``,
    as SWI-Prolog's term_to_atom/2 and friends."""
    if not text.strip():
        return END_OF_FILE
    return _parser.parse_term(text, ctx.kb.prefixes, ctx.flags.double_quotes)


for name, fn in (("upcase_atom", str.upper), ("downcase_atom", str.lower)):
    define(name, 2, _case(fn, Atom))
for name, fn in (("string_upper", str.upper), ("string_lower", str.lower)):
    define(name, 2, _case(fn, str))


def _sub(make: Callable[[str], Term], what: str) -> Callable[..., Gen]:
    def fn(
        ctx: CallContext, whole: Term, before: Term, length: Term, after: Term, sub: Term
    ) -> Gen:
        text = _text(whole, what)
        n = len(text)
        for bound in (before, length, after):
            if type(bound) is not Var:
                if type(bound) is not int:
                    raise type_error("integer", bound)
                if bound < 0:
                    raise iso.domain_error("not_less_than_zero", bound)
        if type(sub) is not Var:
            part = _text(sub, what)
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


define("sub_atom", 5, _sub(Atom, "atom"), nondeterministic=True)
define("sub_string", 5, _sub(str, "string"), nondeterministic=True)


@deterministic("split_string", 4)
def _split_string(ctx: CallContext, s: Term, seps: Term, pad: Term, out: Term) -> bool:
    text = _text(s, "text", empty_list=True)
    sep_chars = set(_text(seps, "text", empty_list=True))
    pad_chars = _text(pad, "text", empty_list=True)
    end = list_end(out)
    if end is not NIL and type(end) is not Var:
        raise type_error("list", out)  # the parts come as a list (SWI checks it first)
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


@deterministic("atomic_list_concat", 2)
def _alc2(ctx: CallContext, lst: Term, out: Term) -> bool:
    parts = [_text(x, "text") for x in _bound_items(lst)]
    text_limit.check(sum(map(len, parts)))
    return ctx.unify(out, Atom("".join(parts)))


def _bound_items(lst: Term) -> list[Term]:
    items = list_to_python(lst)
    if items is None or any(type(x) is Var for x in items):
        if items is None and type(lst) is not Var and not _partial_list(lst):
            raise type_error("list", lst)
        raise inst_error()
    return items


def _partial_list(term: Term) -> bool:
    return type(list_end(term)) is Var


@deterministic("atomic_list_concat", 3)
def _alc3(ctx: CallContext, lst: Term, sep: Term, out: Term) -> bool:
    separator = _text(sep, "text")
    items = list_to_python(lst)
    if items is not None and all(type(x) is not Var for x in items):
        parts = [_text(x, "text") for x in items]
        text_limit.check(sum(map(len, parts)) + len(separator) * max(len(parts) - 1, 0))
        return ctx.unify(out, Atom(separator.join(parts)))
    if type(out) is Var:
        raise inst_error()
    if not separator:
        raise iso.domain_error("non_empty_atom", Atom(""))
    pieces = [Atom(p) for p in text_of(out).split(separator)]
    return ctx.unify(lst, make_list(pieces))


define("concat_atom", 2, _alc2)
define("concat_atom", 3, _alc3)


@deterministic("sformat", 3)
def _sformat(ctx: CallContext, s: Term, fmt: Term, args: Term) -> bool:
    return ctx.unify(s, format_text(ctx, fmt, args))


@deterministic("text_concat", 3)
def _text_concat(ctx: CallContext, a: Term, c: Term, whole: Term) -> bool:
    joined = text_of(a) + text_of(c)
    return ctx.unify(whole, joined if type(a) is str or type(c) is str else Atom(joined))


@nondeterministic("string_code", 3)
def _string_code(ctx: CallContext, index: Term, s: Term, code: Term) -> Gen:
    """The code at 1-based ``index`` of the text; an unbound index enumerates them."""
    text = _text(s, "text", empty_list=True)
    if type(index) is Var:
        for i, ch in enumerate(text, 1):
            if ctx.unify(index, i) and ctx.unify(code, ord(ch)):
                yield
            ctx.undo()
        return
    if type(index) is not int:
        raise type_error("integer", index)
    if index < 0:
        raise iso.domain_error("not_less_than_zero", index)
    if 1 <= index <= len(text) and ctx.unify(code, ord(text[index - 1])):
        yield
