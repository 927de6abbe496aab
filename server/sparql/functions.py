"""SPARQL ``REGEX`` and ``REPLACE`` in linear time, with RE2.

rdflib evaluates both with Python's backtracking ``re``, where a pattern such as
``(a+)+b`` takes time exponential in the text's length, inside one C call that no
deadline can interrupt. Here every ``Builtin_REGEX`` / ``Builtin_REPLACE`` node of a
parsed query gets an RE2 implementation instead (:func:`use_re2`): RE2 matches in time
linear in the text and refuses what it cannot do so (backreferences, look-around) with
a clear error rather than running long. Compiled patterns are cached.
"""

from __future__ import annotations

import functools
import re
from types import MethodType
from typing import Any

import re2
from rdflib import Literal
from rdflib.plugins.sparql.operators import string
from rdflib.plugins.sparql.parserutils import CompValue, Expr

from artprof_server.errors import InvalidInput

MAX_PATTERN_LENGTH = 10_000  # characters; RE2 also caps the compiled program's memory
_RE2_MAX_MEMORY = 8 << 20
_XPATH_FLAGS = frozenset("smixq")


@functools.lru_cache(maxsize=512)
def compile_xpath(pattern: str, flags: str) -> Any:
    """An RE2 program for an XPath regular expression with its flags (``smixq``)."""
    unknown = set(flags) - _XPATH_FLAGS
    if unknown:
        raise InvalidInput(f"unknown REGEX flag(s) {''.join(sorted(unknown))!r}", flags=flags)
    if len(pattern) > MAX_PATTERN_LENGTH:
        raise InvalidInput(
            f"REGEX pattern longer than {MAX_PATTERN_LENGTH} characters", length=len(pattern)
        )
    if "q" in flags:
        pattern = re2.escape(pattern)
    elif "x" in flags:
        pattern = _strip_whitespace(pattern)
    inline = "".join(f for f in "ism" if f in flags)
    if inline:
        pattern = f"(?{inline}){pattern}"
    options = re2.Options()
    options.max_mem = _RE2_MAX_MEMORY
    options.log_errors = False
    try:
        return re2.compile(pattern, options)
    except re2.error as exc:
        raise InvalidInput(
            # the pattern as written (repr doubled every backslash of it)
            f"REGEX pattern «{pattern}» cannot be matched in linear time by RE2: {exc}",
            pattern=pattern,
        ) from None


def _strip_whitespace(pattern: str) -> str:
    """XPath's ``x`` flag: whitespace outside character classes is removed."""
    out: list[str] = []
    in_class = False
    escaped = False
    for char in pattern:
        if escaped:
            out.append(char)
            escaped = False
        elif char == "\\":
            out.append(char)
            escaped = True
        elif char == "[":
            in_class = True
            out.append(char)
        elif char == "]":
            in_class = False
            out.append(char)
        elif in_class or char not in " \t\r\n":
            out.append(char)
    return "".join(out)


def _flags(expr: Expr) -> str:
    return str(expr.flags) if expr.flags is not None else ""


def regex(expr: Expr, ctx: Any) -> Literal:
    """fn:matches with RE2 (the evaluation function of ``Builtin_REGEX``)."""
    text = string(expr.text)
    program = compile_xpath(str(string(expr.pattern)), _flags(expr))
    return Literal(program.search(str(text)) is not None)


def replace(expr: Expr, ctx: Any) -> Literal:
    """fn:replace with RE2 (the evaluation function of ``Builtin_REPLACE``)."""
    text = string(expr.arg)
    program = compile_xpath(str(string(expr.pattern)), _flags(expr))
    replacement = _template(str(string(expr.replacement)))
    return Literal(program.sub(replacement, str(text)), datatype=text.datatype, lang=text.language)


def _template(xpath: str) -> str:
    """An XPath replacement string (``$1`` a group, ``\\$`` a dollar, ``\\\\`` a
    backslash) as an RE2/Python ``sub`` template."""
    out: list[str] = []
    i = 0
    while i < len(xpath):
        char = xpath[i]
        if char == "\\" and i + 1 < len(xpath) and xpath[i + 1] in "\\$":
            out.append("\\\\" if xpath[i + 1] == "\\" else "$")
            i += 2
        elif char == "$":
            digits = re.match(r"[0-9]+", xpath[i + 1 :])
            if digits is None:
                raise InvalidInput("REPLACE: '$' must be followed by a group number")
            out.append(f"\\g<{digits.group()}>")
            i += 1 + len(digits.group())
        else:
            out.append("\\\\" if char == "\\" else char)
            i += 1
    return "".join(out)


_REPLACEMENTS = {"Builtin_REGEX": regex, "Builtin_REPLACE": replace}


def use_re2(node: Any) -> None:
    """Give every REGEX / REPLACE expression under ``node`` (a parsed query's algebra)
    its RE2 implementation, in place."""
    stack = [node]
    seen: set[int] = set()
    while stack:
        item = stack.pop()
        if id(item) in seen:
            continue
        seen.add(id(item))
        if isinstance(item, Expr) and item.name in _REPLACEMENTS:
            item._evalfn = MethodType(_REPLACEMENTS[item.name], item)
        if isinstance(item, CompValue):
            stack.extend(dict.values(item))
        elif isinstance(item, dict):
            stack.extend(item.values())
        elif isinstance(item, list | tuple | set):
            stack.extend(item)
