"""Prolog text to terms (queries, single terms, and clause files).

The grammar (``grammar.lark``) is LALR(1) with a contextual lexer; the :class:`lark.Lark`
object is built once per process. Parse trees of query texts are kept in an LRU cache
keyed by the text; turning a tree into terms is redone on every parse because terms hold
fresh, mutable variables and because ``prefix:local`` is resolved against the prefix
table *at that moment* (a prefix registered later changes the meaning of the same text).

``prefix:Local`` where both sides are atoms and the left one is a registered prefix is
read as the atom of the full IRI; an unregistered prefix raises :class:`UnknownPrefix`.
Every syntax problem raises :class:`QuerySyntaxError` with 1-based line and column;
lark exceptions never leave this module.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from lark import Lark, Token, Tree
from lark.exceptions import LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedToken

from artprof_server.errors import QuerySyntaxError, UnknownPrefix
from artprof_server.namespaces import PrefixMap
from artprof_server.query.terms import (
    EMPTY_CURLY,
    LIST_FUNCTOR,
    NIL,
    Atom,
    Struct,
    Term,
    Var,
    make_list,
)

__all__ = [
    "ParsedClause",
    "parse_program",
    "parse_query",
    "parse_term",
]

_GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")
_lark_lock = threading.Lock()
_lark: Lark | None = None
_CACHE_SIZE = 512
_tree_cache: OrderedDict[str, Tree[Token]] = OrderedDict()
_cache_lock = threading.Lock()

# Readable names for terminals in "expected ..." messages.
_TERMINAL_NAMES = {
    "END": "'.' (end of clause)",
    "NAME": "an atom",
    "QUOTED": "a quoted atom",
    "VAR": "a variable",
    "STRING": "a string",
    "BACKQUOTE": "a back-quoted string",
    "INTEGER": "an integer",
    "NEGINT": "an integer",
    "FLOAT": "a float",
    "NEGFLOAT": "a float",
    "CHARCODE": "a character code",
    "FUNCT_NAME": "a compound term",
    "FUNCT_QUOTED": "a compound term",
    "FUNCT_SYMBOL": "a compound term",
    "DYNAMIC": "a declaration",
    "$END": "end of text",
}


def _parser() -> Lark:
    global _lark
    if _lark is None:
        with _lark_lock:
            if _lark is None:
                _lark = Lark(
                    _GRAMMAR_PATH.read_text(encoding="utf-8"),
                    parser="lalr",
                    lexer="contextual",
                    start=["query", "program"],
                    propagate_positions=False,
                    maybe_placeholders=False,
                    cache=False,
                )
    return _lark


def _describe_terminal(name: str) -> str:
    if name in _TERMINAL_NAMES:
        return _TERMINAL_NAMES[name]
    try:
        pattern = _parser().get_terminal(name).pattern
    except KeyError:
        return name
    if pattern.type == "str":
        return repr(pattern.value)
    return name.lower()


def _expected_text(expected: Collection[str]) -> str:
    names = sorted({_describe_terminal(n) for n in expected})
    if not names:
        return ""
    if len(names) > 8:
        names = [*names[:8], "..."]
    return "; expected " + ", ".join(names)


def _syntax_error(exc: LarkError, text: str, source: str | None) -> QuerySyntaxError:
    if isinstance(exc, UnexpectedToken):
        token = exc.token
        if token.type == "$END":
            line, column = _end_position(text)
            what = "unexpected end of text"
        else:
            line, column = token.line, token.column
            what = f"unexpected {token.value!r}"
        return QuerySyntaxError(
            f"syntax error: {what}{_expected_text(exc.expected)}",
            line=line,
            column=column,
            source=source,
        )
    if isinstance(exc, UnexpectedCharacters):
        # lark declares pos_in_stream None on its base class; this subclass always sets it
        position = cast(int, exc.pos_in_stream)
        char = text[position] if position < len(text) else ""
        hint = ""
        if char in "'\"`":
            hint = " (unterminated quoted text?)"
        return QuerySyntaxError(
            f"syntax error: unexpected character {char!r}{hint}"
            f"{_expected_text(exc.allowed or set())}",
            line=exc.line,
            column=exc.column,
            source=source,
        )
    if isinstance(exc, UnexpectedEOF):
        line, column = _end_position(text)
        return QuerySyntaxError(
            f"syntax error: unexpected end of text{_expected_text(exc.expected)}",
            line=line,
            column=column,
            source=source,
        )
    return QuerySyntaxError(f"syntax error: {exc}", source=source)


def _end_position(text: str) -> tuple[int, int]:
    line = text.count("\n") + 1
    column = len(text) - (text.rfind("\n") + 1) + 1
    return line, column


def _parse_tree(text: str, start: str, source: str | None, use_cache: bool) -> Tree[Token]:
    if use_cache:
        with _cache_lock:
            tree = _tree_cache.get(text)
            if tree is not None:
                _tree_cache.move_to_end(text)
                return tree
    try:
        tree = _parser().parse(text, start=start)
    except LarkError as exc:
        raise _syntax_error(exc, text, source) from None
    if use_cache:
        with _cache_lock:
            _tree_cache[text] = tree
            if len(_tree_cache) > _CACHE_SIZE:
                _tree_cache.popitem(last=False)
    return tree


# ----------------------------------------------------------------- escapes

_SIMPLE_ESCAPES = {
    "n": "\n",
    "t": "\t",
    "r": "\r",
    "a": "\a",
    "b": "\b",
    "f": "\f",
    "v": "\v",
    "0": "\0",
    "e": "\x1b",
    "s": " ",
    "\\": "\\",
    "'": "'",
    '"': '"',
    "`": "`",
}


def unescape(body: str, quote: str, token: Token | None = None, source: str | None = None) -> str:
    """The text of a quoted item without its quotes, escapes resolved (ISO + SWI)."""
    out: list[str] = []
    i = 0
    n = len(body)
    doubled = quote + quote
    while i < n:
        ch = body[i]
        if ch == "\\" and i + 1 < n:
            nxt = body[i + 1]
            if nxt == "\n":  # line continuation
                i += 2
                continue
            if nxt == "x":
                j = i + 2
                while j < n and body[j] in "0123456789abcdefABCDEF":
                    j += 1
                if j == i + 2:
                    raise _escape_error(body, token, source)
                out.append(chr(int(body[i + 2 : j], 16)))
                i = j + 1 if j < n and body[j] == "\\" else j
                continue
            if nxt in "01234567" and (i + 2 < n and body[i + 2] in "01234567\\"):
                j = i + 1
                while j < n and body[j] in "01234567":
                    j += 1
                out.append(chr(int(body[i + 1 : j], 8)))
                i = j + 1 if j < n and body[j] == "\\" else j
                continue
            if nxt in _SIMPLE_ESCAPES:
                out.append(_SIMPLE_ESCAPES[nxt])
                i += 2
                continue
            raise _escape_error(body, token, source)
        if body.startswith(doubled, i):
            out.append(quote)
            i += 2
            continue
        out.append(ch)
        i += 1
    return "".join(out)


def _escape_error(body: str, token: Token | None, source: str | None) -> QuerySyntaxError:
    return QuerySyntaxError(
        f"syntax error: undefined escape sequence in {body!r}",
        line=token.line if token is not None else None,
        column=token.column if token is not None else None,
        source=source,
    )


# --------------------------------------------------------------- building


@dataclass
class ParsedClause:
    """One clause of a program text: the term, its variables by name, and where it is."""

    term: Term
    variables: dict[str, Var]
    line: int
    column: int


class _Builder:
    """Turns a parse tree into terms; one instance per clause (variables are per clause)."""

    def __init__(
        self, prefixes: PrefixMap | None, source: str | None, double_quotes: str = "string"
    ) -> None:
        self.prefixes = prefixes
        self.source = source
        self.double_quotes = double_quotes  # the double_quotes flag: codes, chars, atom, string
        self.variables: dict[str, Var] = {}

    def build(self, tree: Tree[Token] | Token) -> Term:
        try:
            return self._build(tree)
        except RecursionError:
            raise QuerySyntaxError(
                "term is nested too deeply to read", source=self.source
            ) from None

    def _build(self, node: Tree[Token] | Token) -> Term:
        if isinstance(node, Token):
            return Atom(node.value)
        kind = node.data
        # grammar.lark fixes what each child of a node of this kind is, a token or a
        # subtree: typed loosely here, where the hot path reads them without a cast call
        ch: list[Any] = node.children
        if kind == "infix":
            left, op, right = ch
            name = self._op_name(op)
            lhs = self._build(left)
            rhs = self._build(right)
            if name == ":" and type(lhs) is Atom and type(rhs) is Atom:
                return self._prefixed(lhs, rhs, op)
            if name == "|":
                name = ";"
            return Struct(name, (lhs, rhs))
        if kind == "prefix":
            op, arg = ch
            name = self._op_name(op)
            operand = self._build(arg)
            return Struct(name, (operand,))
        if kind == "integer":
            return _read_integer(ch[0].value)
        if kind == "float":
            return float(ch[0].value)
        if kind == "charcode":
            code: Token = ch[0]
            body = code.value[2:]
            text = unescape(body, "'", code, self.source) if body != "''" else "'"
            return ord(text[0])
        if kind == "var":
            name = ch[0].value
            if name == "_":
                return Var("_")
            var = self.variables.get(name)
            if var is None:
                var = self.variables[name] = Var(name)
            return var
        if kind == "atom":
            return self._name(ch[0])
        if kind == "string":
            tok: Token = ch[0]
            text = unescape(tok.value[1:-1], '"', tok, self.source)
            mode = self.double_quotes
            if mode == "codes":
                return make_list([ord(c) for c in text])
            if mode == "chars":
                return make_list([Atom(c) for c in text])
            if mode == "atom":
                return Atom(text)
            return text
        if kind == "backquote":
            tok = ch[0]
            return make_list([ord(c) for c in unescape(tok.value[1:-1], "`", tok, self.source)])
        if kind == "compound":
            functor = self._functor(ch[0])
            args = tuple(self._build(a) for a in ch[1].children)
            return Struct(functor, args)
        if kind == "paren":
            return self._build(ch[0])
        if kind == "nil":
            return NIL
        if kind == "list":
            return make_list([self._build(a) for a in ch[0].children])
        if kind == "list_tail":
            items = [self._build(a) for a in ch[0].children]
            return make_list(items, self._build(ch[2]))
        if kind == "curly_atom":
            return EMPTY_CURLY
        if kind == "curly":
            return Struct("{}", (self._build(ch[0]),))
        if kind == "opatom":
            return Atom(self._op_name(ch[0]))
        if kind in ("op700", "op500", "op400", "prefix200", "name", "functor"):
            return Atom(self._op_name(node))
        raise QuerySyntaxError(f"internal parser error: unknown node {kind}", source=self.source)

    def _op_name(self, node: Tree[Token] | Token) -> str:
        while isinstance(node, Tree):
            node = node.children[0]
        text: str = node.value  # lark types a token's text Any
        if node.type == "QUOTED":
            return unescape(text[1:-1], "'", node, self.source)
        return text

    def _name(self, node: Tree[Token] | Token) -> Atom:
        if isinstance(node, Tree):
            children: list[Any] = node.children  # an atom node holds one token
            tok: Token = children[0]
        else:
            tok = node
        if tok.type == "QUOTED":
            return Atom(unescape(tok.value[1:-1], "'", tok, self.source))
        return Atom(tok.value)

    def _functor(self, node: Tree[Token]) -> str:
        children: list[Any] = node.children  # a functor node holds one token
        tok: Token = children[0]
        text: str = tok.value
        if tok.type == "FUNCT_QUOTED":
            return unescape(text[1:-1], "'", tok, self.source)
        return text

    def _prefixed(self, prefix: Atom, local: Atom, op: Tree[Token] | Token) -> Term:
        if self.prefixes is None:
            return Struct(":", (prefix, local))
        base = self.prefixes.get(prefix.name)
        if base is None:
            line = getattr(op, "line", None)
            column = getattr(op, "column", None)
            where = f" at line {line}, column {column}" if line is not None else ""
            origin = f" in {self.source}" if self.source else ""
            raise UnknownPrefix(
                f"unknown prefix {prefix.name!r} in {prefix.name}:{local.name}{origin}{where}",
                prefix=prefix.name,
                line=line,
                column=column,
                source=self.source,
            )
        return Atom(base + local.name)


def _read_integer(text: str) -> int:
    negative = text.startswith("-")
    body = text[1:] if negative else text
    value = int(body, 0) if body.startswith(("0x", "0o", "0b")) else int(body.replace("_", ""))
    return -value if negative else value


# ------------------------------------------------------------------- API


def parse_query(
    text: str,
    prefixes: PrefixMap | None = None,
    source: str | None = None,
    double_quotes: str = "string",
) -> tuple[Term, dict[str, Var]]:
    """Parse one term (a trailing ``.`` is optional); returns it and its named variables
    in order of first appearance. ``double_quotes`` is the flag of that name."""
    tree = _parse_tree(text, "query", source, use_cache=True)
    builder = _Builder(prefixes, source, double_quotes)
    term = builder.build(tree.children[0])
    return term, builder.variables


def parse_term(text: str, prefixes: PrefixMap | None = None, double_quotes: str = "string") -> Term:
    """Parse one term, discarding the variable names."""
    return parse_query(text, prefixes, None, double_quotes)[0]


def parse_program_tree(text: str, source: str | None = None) -> list[Tree[Token]]:
    """Syntax-check a whole clause text; returns one tree per clause (no terms yet).

    Callers that must apply directives between clauses (``rdf_register_prefix`` before
    the clauses that use the prefix) build the clauses one at a time with
    :func:`build_clause`.
    """
    tree = _parse_tree(text, "program", source, use_cache=False)
    return list(cast("list[Tree[Token]]", tree.children))  # a program's children are clauses


def build_clause(
    clause: Tree[Token], prefixes: PrefixMap | None, source: str | None
) -> ParsedClause:
    builder = _Builder(prefixes, source)
    end = cast(Token, clause.children[1])  # clause: term END
    term = builder.build(clause.children[0])
    return ParsedClause(term, builder.variables, _first_line(clause, end), 1)


def _first_line(clause: Tree[Token], end: Token) -> int:
    # tokens from lark's lexer always carry their position (line is None only for
    # tokens made by hand)
    for tok in clause.scan_values(lambda v: isinstance(v, Token)):
        return cast(int, tok.line)
    return cast(int, end.line)


def parse_program(
    text: str, prefixes: PrefixMap | None = None, source: str | None = None
) -> list[ParsedClause]:
    """Parse a clause text (each clause ends in ``.``) into terms, all at once."""
    return [build_clause(c, prefixes, source) for c in parse_program_tree(text, source)]


__all__ += ["LIST_FUNCTOR", "build_clause", "parse_program_tree", "unescape"]
