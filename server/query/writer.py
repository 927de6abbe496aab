"""Terms to text, operator-aware (``write/1``, ``writeq/1``, ``format ~w ~q``, messages).

Output follows SWI-Prolog's conventions closely enough to read back with the parser:
operators are written infix/prefix with the parentheses their priorities need,
alphabetic operators get spaces, ``-(1)`` is written ``- 1`` so that it does not read
back as the number -1, and ``quoted=True`` quotes atoms and strings that need it.
"""

from __future__ import annotations

import math
import re

from artprof_server.query.cycles import written_form
from artprof_server.query.terms import (
    LIST_FUNCTOR,
    NIL,
    Atom,
    CyclicTermError,
    Struct,
    Term,
    Var,
    deref,
    is_acyclic,
)

__all__ = ["INFIX_OPS", "PREFIX_OPS", "format_atom", "term_to_text"]

# name -> (priority, left max, right max)
INFIX_OPS: dict[str, tuple[int, int, int]] = {}
PREFIX_OPS: dict[str, tuple[int, int]] = {}


def _infix(priority: int, kind: str, *names: str) -> None:
    left = priority - 1 if kind[0] == "x" else priority
    right = priority - 1 if kind[2] == "x" else priority
    for name in names:
        INFIX_OPS[name] = (priority, left, right)


def _prefix(priority: int, kind: str, *names: str) -> None:
    arg = priority - 1 if kind == "fx" else priority
    for name in names:
        PREFIX_OPS[name] = (priority, arg)


_infix(1200, "xfx", ":-", "-->")
_infix(1100, "xfy", ";", "|")
_infix(1050, "xfy", "->", "*->")
_infix(1000, "xfy", ",")
_infix(
    700, "xfx", "=", "\\=", "==", "\\==", "@<", "@>", "@=<", "@>=", "=..", "is", "=@=", "\\=@=",
    "=:=", "=\\=", "<", ">", "=<", ">=", ">:<", ":<",
)  # fmt: skip
_infix(500, "yfx", "+", "-", "/\\", "\\/", "xor")
_infix(400, "yfx", "*", "/", "//", "mod", "rem", "<<", ">>", "div", "rdiv", "divmod")
_infix(200, "xfx", "**")
_infix(200, "xfy", "^", ":")
_prefix(1200, "fx", ":-", "?-")
_prefix(1150, "fx", "dynamic", "discontiguous", "multifile", "initialization", "table")
_prefix(900, "fy", "\\+")
_prefix(200, "fy", "-", "+", "\\")

_PLAIN_ATOM = re.compile(r"^[a-z][A-Za-z0-9_]*$")
_SYMBOL_ATOM = re.compile(r"^[+\-*/\\^<>=~:.?@#&$]+$")
_SOLO = {"[]", "!", ";", "{}", ","}
_ALPHA_OP = re.compile(r"^[a-z]")


def format_atom(name: str, quoted: bool) -> str:
    """An atom's text; quoted (with escapes) when ``quoted`` and it needs quotes."""
    if not quoted:
        return name
    if (
        _PLAIN_ATOM.match(name)
        or (_SYMBOL_ATOM.match(name) and name != "." and not name.startswith("/*"))
        or name in _SOLO
    ):
        if name == ",":
            return "','"
        return name
    return "'" + _escape(name, "'") + "'"


def _escape(text: str, quote: str) -> str:
    out = []
    for ch in text:
        if ch == "\\":
            out.append("\\\\")
        elif ch == quote:
            out.append("\\" + quote)
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 32:
            out.append(f"\\x{ord(ch):x}\\")
        else:
            out.append(ch)
    return "".join(out)


def format_float(value: float) -> str:
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    text = repr(value)
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def term_to_text(
    term: Term, quoted: bool = False, max_depth: int = 0, *, numbervars: bool = False
) -> str:
    """Write ``term`` as text. ``max_depth`` > 0 abbreviates deep or long terms with
    ``...`` (for messages); without it a cyclic term is written as SWI-Prolog writes
    it, ``@(Skeleton, [V=Value, ...])`` (a walk of the term itself would never end).

    ``numbervars``: as SWI-Prolog's ``write/1``, ``print/1``, ``writeq/1`` and
    ``format/2`` write, ``'$VAR'(N)`` is the variable name ``numbervars/3`` gave (``A``
    ... ``Z``, ``A1`` ...), ``'$VAR'('Name')`` is ``Name``, and a cycle's variables are
    ``S_1``, ``S_2`` ... (``write_canonical/1``, ``term_to_atom/2`` write them as
    terms)."""
    out: list[str] = []
    try:
        _write(term, quoted, numbervars, 1200, out, max_depth, 0)
    except (RecursionError, CyclicTermError):
        # A cycle makes the writing of a list endless (found there) or of any other
        # term deep (RecursionError): only then is the term checked for one.
        if max_depth or is_acyclic(term):
            out.append("...")  # deep: what was written, cut
        else:
            out = []
            try:
                form = written_form(term, named=numbervars)
                _write(form, quoted, numbervars, 1200, out, max_depth, 0)
            except RecursionError:
                out.append("...")
    return "".join(out)


def _write(
    term: Term,
    quoted: bool,
    numbervars: bool,
    priority: int,
    out: list[str],
    max_depth: int,
    depth: int,
) -> None:
    term = deref(term)
    if max_depth and depth > max_depth:
        out.append("...")
        return
    if type(term) is Atom:
        name = term.name
        text = format_atom(name, quoted)
        if (name in INFIX_OPS or name in PREFIX_OPS) and priority < 1200:
            op_priority = max(INFIX_OPS.get(name, (0,))[0], PREFIX_OPS.get(name, (0,))[0])
            if op_priority > priority:
                text = f"({text})"
        out.append(text)
        return
    if type(term) is not Struct:  # compounds second: the kinds are disjoint
        if type(term) is int:
            out.append(str(term))
            return
        if type(term) is float:
            out.append(format_float(term))
            return
        if type(term) is str:
            out.append('"' + _escape(term, '"') + '"' if quoted else term)
            return
        if type(term) is Var:
            out.append(_var_name(term))
            return
        out.append(repr(term))
        return
    name = term.name
    args = term.args
    if name == LIST_FUNCTOR and len(args) == 2:
        _write_list(term, quoted, numbervars, out, max_depth, depth)
        return
    if numbervars and name == "$VAR" and len(args) == 1:
        written = _numbered_variable(args[0])
        if written is not None:
            out.append(written)
            return
    if name == "{}" and len(args) == 1:
        out.append("{")
        _write(args[0], quoted, numbervars, 1200, out, max_depth, depth + 1)
        out.append("}")
        return
    if len(args) == 2 and name in INFIX_OPS:
        op_priority, left, right = INFIX_OPS[name]
        open_paren = op_priority > priority
        if open_paren:
            out.append("(")
        _write(args[0], quoted, numbervars, left, out, max_depth, depth + 1)
        op_text = "," if name == "," else format_atom(name, quoted)
        if _ALPHA_OP.match(name):
            out.append(f" {op_text} ")
        else:
            _glue(out, op_text)
            out.append(op_text)
        right_out: list[str] = []
        _write(args[1], quoted, numbervars, right, right_out, max_depth, depth + 1)
        _glue(out, "".join(right_out))
        out.extend(right_out)
        if open_paren:
            out.append(")")
        return
    if len(args) == 1 and name in PREFIX_OPS:
        op_priority, arg_max = PREFIX_OPS[name]
        open_paren = op_priority > priority
        if open_paren:
            out.append("(")
        out.append(format_atom(name, quoted))
        arg = deref(args[0])
        arg_out: list[str] = []
        if type(arg) is Atom and (arg.name in INFIX_OPS or arg.name in PREFIX_OPS):
            arg_out.append("(" + format_atom(arg.name, quoted) + ")")
        else:
            _write(arg, quoted, numbervars, arg_max, arg_out, max_depth, depth + 1)
        arg_text = "".join(arg_out)
        if (
            type(arg) in (int, float)  # - 1 is -(1), -1 the number
            or _ALPHA_OP.match(name)
            or arg_text[:1] in ("(", "{")  # -(a) would read as a compound
            or _glues(out[-1], arg_text)
        ):
            out.append(" ")
        out.append(arg_text)
        if open_paren:
            out.append(")")
        return
    out.append(format_atom(name, quoted))
    out.append("(")
    for i, arg in enumerate(args):
        if i:
            out.append(",")
        _write_argument(arg, quoted, numbervars, out, max_depth, depth + 1)
    out.append(")")


def _write_argument(
    term: Term, quoted: bool, numbervars: bool, out: list[str], max_depth: int, depth: int
) -> None:
    # an operator atom alone as an argument or list element needs no parentheses in
    # SWI-Prolog's output (f(;), f(-), [:-]), except the comma, which is quoted
    term = deref(term)
    if type(term) is Atom:
        out.append(format_atom(term.name, quoted))
    else:
        _write(term, quoted, numbervars, 999, out, max_depth, depth)


_SYMBOL_CHARS = frozenset("+-*/\\^<>=~:.?@#&$")


def _glues(before: str, after: str) -> bool:
    """Whether two tokens written side by side would read as one (``- -``, ``a- -1``)."""
    if not before or not after:
        return False
    a, b = before[-1], after[0]
    if a in _SYMBOL_CHARS and b in _SYMBOL_CHARS:
        return True
    return (a.isalnum() or a == "_") and (b.isalnum() or b == "_")


def _glue(out: list[str], after: str) -> None:
    if out and _glues(out[-1], after):
        out.append(" ")


def _write_list(
    term: Struct, quoted: bool, numbervars: bool, out: list[str], max_depth: int, depth: int
) -> None:
    out.append("[")
    first = True
    count = 0
    cur: Term = term
    tortoise: Term | None = None  # Brent's cycle detection, as in terms.list_to_python
    power = lap = 1
    while True:
        cur = deref(cur)
        if type(cur) is Struct and cur.name == LIST_FUNCTOR and len(cur.args) == 2:
            if cur is tortoise:
                raise CyclicTermError("a cyclic list")
            if lap == power:
                tortoise, power, lap = cur, power * 2, 0
            lap += 1
            if not first:
                out.append(",")
            if max_depth and count >= max_depth * 4:
                out.append("...")
                break
            _write_argument(cur.args[0], quoted, numbervars, out, max_depth, depth + 1)
            first = False
            count += 1
            cur = cur.args[1]
            continue
        if cur is not NIL:
            out.append("|")
            _write(cur, quoted, numbervars, 999, out, max_depth, depth + 1)
        break
    out.append("]")


def _numbered_variable(number: Term) -> str | None:
    """The name ``'$VAR'(number)`` stands for (SWI-Prolog's numbervars(true)); None
    when it stands for none and is written as the term it is."""
    number = deref(number)
    if type(number) is int:
        if number < 0:
            return f"S_{-number}"  # a cycle's variable (written_form(named=True))
        letter = chr(ord("A") + number % 26)
        return letter + (str(number // 26) if number >= 26 else "")
    if type(number) is Atom and _VARIABLE_NAME.fullmatch(number.name):
        return number.name
    return None


_VARIABLE_NAME = re.compile(r"[A-Z_][A-Za-z0-9_]*")


def _var_name(var: Var) -> str:
    # SWI-Prolog 7+ writes an unbound variable as _ and a number (_G123 before)
    name = var.name
    if name.startswith("_G") and name[2:].isdigit():
        return "_" + name[2:]
    if name[:1] == "_" and name[1:].isdigit():
        return name  # read back from our own output: the same name again
    return f"_{id(var) % 100000}"
