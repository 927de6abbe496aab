"""Formatted output: format/1,2,3, write/1 and friends."""

from __future__ import annotations

from collections.abc import Callable

from artprof_server.errors import QueryError
from artprof_server.query import iso
from artprof_server.query.arith import evaluate
from artprof_server.query.builtins import CallContext
from artprof_server.query.library.common import (
    need_bound,
    need_int,
    text_limit,
    text_of,
    type_error,
)
from artprof_server.query.library.registry import (
    define,
    deterministic,
)
from artprof_server.query.terms import (
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    deref,
    list_to_python,
    make_list,
)
from artprof_server.query.writer import term_to_text

# ------------------------------------------------------------------ format


def format_text(ctx: CallContext | None, fmt: Term, args: Term) -> str:
    """SWI ``format/2`` directives ~w ~p ~q ~a ~d ~D ~s ~e ~f ~g ~n ~c ~r ~R ~i ~* ~~
    and the column directives: ``~N|`` (column N), ``~N+`` (N past the previous column
    stop, default 8) pad the text since the previous stop, at its ``~t`` fill points
    (shared out evenly) or, without one, after it."""
    if type(fmt) is int or type(fmt) is float:
        raise type_error("text", fmt)  # a format is text: text_of would write a number
    text = text_of(fmt, "text")
    items = list_to_python(args)
    if items is None:
        items = [args]
    out: list[str] = []
    i = 0
    n = len(text)
    pos = 0
    stop_at = 0  # offset in the output of the previous column stop
    fills: list[tuple[int, str]] = []  # fill points since then: (index in out, char)

    def column_stop(target: int | None, relative: bool) -> None:
        nonlocal stop_at
        done = "".join(out)
        line_start = done.rfind("\n") + 1
        column = len(done) - line_start
        stop_column = max(stop_at - line_start, 0)
        if relative:
            target = stop_column + (8 if target is None else target)
        elif target is None:
            target = column
        pad = target - column
        if pad > 0:
            if not fills:
                out.append(" " * pad)
            else:
                share, extra = divmod(pad, len(fills))
                for k, (index, char) in reversed(list(enumerate(fills))):
                    out.insert(index, char * (share + (k >= len(fills) - extra)))
        out[:] = ["".join(out)]
        stop_at = len(out[0])
        fills.clear()

    def next_arg() -> Term:
        nonlocal pos
        if pos >= len(items):
            raise iso.with_ball(
                QueryError(f"format/2: not enough arguments for {text!r}"),
                Struct("format", (Atom("not enough arguments"),)),
            )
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
            raise iso.existence_error("format_character", Atom("\x00"))
        numeric: int | None = None
        if text[i] == "*":
            numeric = need_int(next_arg())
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
        if d == "w":
            out.append(term_to_text(next_arg(), numbervars=True))
        elif d == "q" or d == "p":  # ~p is print/1: quoted, as in SWI-Prolog
            out.append(term_to_text(next_arg(), quoted=True, numbervars=True))
        elif d == "a":
            value = next_arg()
            need_bound(value)
            if type(value) is Struct:
                raise _argument_type(d, value)
            out.append(text_of(value))
        elif d in ("d", "D"):
            argument = next_arg()
            value = argument if type(argument) is int else evaluate(argument)
            if type(value) is not int:
                raise _argument_type(d, argument)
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
            places = 6 if numeric is None else text_limit.check(numeric)
            out.append(f"{float(value):.{places}{d}}")
        elif d == "n":
            out.append("\n" * text_limit.check(numeric or 1))
        elif d == "c":
            out.append(chr(need_int(next_arg())) * text_limit.check(numeric or 1))
        elif d in ("r", "R"):
            value = need_int(next_arg())
            digits = _radix(value, numeric or 8)
            out.append(digits.upper() if d == "R" else digits)
        elif d == "i":
            next_arg()
        elif d == "~":
            out.append("~")
        elif d == "t":
            fills.append((len(out), chr(numeric) if numeric else " "))
        elif d in ("|", "+"):
            column_stop(numeric, relative=d == "+")
        else:
            raise iso.existence_error("format_character", Atom(d))
    if pos < len(items):
        raise iso.with_ball(
            QueryError(f"format/2: too many arguments for {text!r}"),
            Struct("format", (Atom("too many arguments"),)),
        )
    text_limit.check(sum(map(len, out)))  # the parts exist already; their join not yet
    return "".join(out)


def _argument_type(directive: str, value: Term) -> QueryError:
    """SWI-Prolog's error for an argument a directive cannot print (``~d`` of 1.5)."""
    return iso.with_ball(
        QueryError(f"format/2: ~{directive} cannot print {term_to_text(value, quoted=True)}"),
        Struct("format_argument_type", (Atom(directive), value)),
    )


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


@deterministic("format", 1)
def _format1(ctx: CallContext, fmt: Term) -> bool:
    ctx.output.append(format_text(ctx, fmt, NIL))
    return True


@deterministic("format", 2)
def _format2(ctx: CallContext, fmt: Term, args: Term) -> bool:
    ctx.output.append(format_text(ctx, fmt, args))
    return True


_SINKS = ("atom", "string", "codes", "chars")


def _sink_text(ctx: CallContext, sink: Term, text: str) -> bool:
    """Unify an ``atom(A)``, ``string(S)``, ``codes(Cs)`` or ``chars(Cs)`` sink with the
    text written to it."""
    assert type(sink) is Struct
    target = sink.args[0]
    if sink.name == "atom":
        return ctx.unify(target, Atom(text))
    if sink.name == "string":
        return ctx.unify(target, text)
    if sink.name == "codes":
        return ctx.unify(target, make_list([ord(c) for c in text]))
    return ctx.unify(target, make_list([Atom(c) for c in text]))


def _is_sink(sink: Term) -> bool:
    return type(sink) is Struct and len(sink.args) == 1 and sink.name in _SINKS


# The standard streams a query may name; both write to the query's output (what a
# client gets back with the answer), the one channel there is.
_STREAMS = ("user_output", "user_error")


def _check_stream(stream: Term) -> None:
    """A stream argument must be one of :data:`_STREAMS`, with SWI-Prolog's errors."""
    if type(stream) is Var:
        raise iso.instantiation_error()
    if type(stream) is not Atom:
        raise iso.domain_error("stream_or_alias", stream)
    if stream.name not in _STREAMS:
        raise iso.existence_error("stream", stream)


@deterministic("format", 3)
def _format3(ctx: CallContext, sink: Term, fmt: Term, args: Term) -> bool:
    if _is_sink(sink):
        return _sink_text(ctx, sink, format_text(ctx, fmt, args))
    if type(sink) is not Atom and type(sink) is not Var:
        raise type_error("output", sink)  # format/3 says so where write/2 names a stream
    _check_stream(sink)
    ctx.output.append(format_text(ctx, fmt, args))
    return True


@deterministic("with_output_to", 2)
def _with_output_to(ctx: CallContext, sink: Term, goal: Term) -> bool:
    """Run ``goal`` once; what it writes goes to the sink instead of the output."""
    need_bound(sink)
    if not _is_sink(sink):
        raise type_error("output", sink)
    output = ctx.output
    start = len(output)
    try:
        found = next(iter(ctx.solve(goal)), False) is None
        text = "".join(output[start:])
    finally:
        del output[start:]
    return found and _sink_text(ctx, sink, text)


def _writer(
    quoted: bool, newline: bool, numbervars: bool = True
) -> Callable[[CallContext, Term], bool]:
    def fn(ctx: CallContext, t: Term) -> bool:
        text = term_to_text(t, quoted=quoted, numbervars=numbervars)
        ctx.output.append(text + ("\n" if newline else ""))
        return True

    return fn


def _on_stream(
    write: Callable[[CallContext, Term], bool],
) -> Callable[[CallContext, Term, Term], bool]:
    """The ``Stream`` form of a writer (``write(user_error, T)``)."""

    def fn(ctx: CallContext, stream: Term, t: Term) -> bool:
        _check_stream(stream)
        return write(ctx, t)

    return fn


# as SWI-Prolog: print/1 quotes; write_canonical/1 writes '$VAR'(N) as it is
for _name, _write in {
    "write": _writer(False, False),
    "print": _writer(True, False),
    "writeln": _writer(False, True),
    "writeq": _writer(True, False),
    "write_canonical": _writer(True, False, numbervars=False),
}.items():
    define(_name, 1, _write)
    define(_name, 2, _on_stream(_write))


@deterministic("nl", 0)
def _nl(ctx: CallContext) -> bool:
    ctx.output.append("\n")
    return True


@deterministic("nl", 1)
def _nl1(ctx: CallContext, stream: Term) -> bool:
    _check_stream(stream)
    return _nl(ctx)


@deterministic("tab", 1)
def _tab(ctx: CallContext, n: Term) -> bool:
    ctx.output.append(" " * text_limit.check(int(evaluate(n))))
    return True


@deterministic("tab", 2)
def _tab2(ctx: CallContext, stream: Term, n: Term) -> bool:
    _check_stream(stream)
    return _tab(ctx, n)


@deterministic("print_message", 2)
def _print_message(ctx: CallContext, kind: Term, message: Term) -> bool:
    return True
