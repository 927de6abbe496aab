"""Arithmetic evaluation (``is/2`` and the comparison built-ins), SWI-Prolog style.

Integers are bounded as SWI-Prolog's ``max_integer_size`` flag bounds them: a result
larger than :data:`limits` ``.max_bits`` raises ``ResourceLimitExceeded``
(``resource_error(max_integer_size)``). For the operations whose result can grow beyond
the bound in one step — ``*``, ``**``, ``^``, ``<<`` — the size of the result is worked
out from the operands' sizes *before* the operation runs, because CPython's big-number
arithmetic cannot be interrupted and holds the interpreter lock while it runs
(``X is 2**(2**40)`` would take minutes; it is refused in microseconds).

``/`` on two integers gives an integer when the division is exact and a float otherwise
(SWI with ``prefer_rationals=false``: ``7/2 =:= 3.5``).
``**`` on two integers is an integer power (a float for a negative exponent) and ``^``
is the integer power that refuses a negative exponent, as in SWI. Errors use SWI's
wording: instantiation errors, ``Type error: `evaluable' expected ...``, and
``Arithmetic: evaluation error: zero_divisor`` / ``undefined``.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable

from artprof_server.errors import (
    EvaluationError,
    ResourceLimitExceeded,
)
from artprof_server.query import iso
from artprof_server.query.terms import Atom, Struct, Term, Var, deref

__all__ = ["IntegerLimits", "compare_numbers", "evaluate", "limits"]

Number = int | float


class IntegerLimits:
    """The integer size bound (SWI-Prolog's ``max_integer_size``, in bytes), one per
    process: the server sets it from ``ARTPROF_MAX_INTEGER_SIZE`` at start."""

    def __init__(self, max_bytes: int = 2048) -> None:
        self.max_bytes = max_bytes
        self.max_bits = max_bytes * 8

    def set_max_bytes(self, max_bytes: int) -> None:
        """Change the bound; Python's own limit on int <-> text conversion (a defence
        against their quadratic time) is raised to fit every integer within it."""
        import sys

        self.max_bytes = max_bytes
        self.max_bits = max_bytes * 8
        digits = int(self.max_bits * 0.30103) + 2  # decimal digits of the largest one
        sys.set_int_max_str_digits(max(4300, digits))

    def too_large(self, bits: int) -> ResourceLimitExceeded:
        return iso.with_ball(
            ResourceLimitExceeded(
                f"Resource error: an integer of {bits} bits is larger than max_integer_size "
                f"({self.max_bytes} bytes, ARTPROF_MAX_INTEGER_SIZE)",
                limit=self.max_bytes,
            ),
            Struct("resource_error", (Atom("max_integer_size"),)),
        )

    def check(self, value: int) -> int:
        bits = value.bit_length()
        if bits > self.max_bits:
            raise self.too_large(bits)
        return value


limits = IntegerLimits()


def _times(a: Number, b: Number) -> Number:
    if type(a) is int and type(b) is int:
        bits = a.bit_length() + b.bit_length() - 1  # the product has at least these
        if bits > limits.max_bits:
            raise limits.too_large(bits)
    return a * b


def _check_power(base: int, exponent: int) -> None:
    """Before ``base ** exponent``: refuse when the result must exceed the bound
    (``|base| >= 2`` gives at least ``exponent * (bits(base) - 1) + 1`` bits)."""
    if exponent > 1 and abs(base) > 1:
        bits = exponent * (abs(base).bit_length() - 1) + 1
        if bits > limits.max_bits:
            raise limits.too_large(bits)


def describe_type(value: Term) -> str:
    """How an error message names the kind of a term ('an integer', 'a compound', ...)."""
    t = type(value)
    if t is int:
        return "an integer"
    if t is float:
        return "a float"
    if t is Atom:
        return "an atom"
    if t is str:
        return "a string"
    if t is Struct:
        return "a compound"
    return "a variable"


def _need_int(value: Number) -> int:
    if type(value) is not int:
        raise iso.type_error("integer", value)
    return value


def _zero() -> EvaluationError:
    return iso.evaluation_error("zero_divisor")


def _undefined() -> EvaluationError:
    return iso.evaluation_error("undefined")


def _div(a: Number, b: Number) -> Number:
    if type(a) is int and type(b) is int:
        if b == 0:
            raise _zero()
        q, r = divmod(a, b)
        return q if r == 0 else a / b
    if b == 0:
        if a == 0 or a != a:
            raise _undefined()  # 0.0 / 0.0 (SWI: undefined, 1 / 0.0: zero_divisor)
        raise _zero()
    return a / b


def _intdiv(a: Number, b: Number) -> int:
    a, b = _need_int(a), _need_int(b)
    if b == 0:
        raise _zero()
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def _mod(a: Number, b: Number) -> int:
    a, b = _need_int(a), _need_int(b)
    if b == 0:
        raise _zero()
    return a % b


def _rem(a: Number, b: Number) -> int:
    a, b = _need_int(a), _need_int(b)
    if b == 0:
        raise _zero()
    return a - b * _intdiv(a, b)


def _floor_div(a: Number, b: Number) -> int:
    a, b = _need_int(a), _need_int(b)
    if b == 0:
        raise _zero()
    return a // b


# integers beyond this many bits are refused before they are built (a query must not be
# able to make the server allocate gigabytes): SWI-Prolog runs out of stack there too
MAX_INTEGER_BITS = 1 << 23


def _check_bits(bits: int) -> None:
    if bits > MAX_INTEGER_BITS:
        raise iso.resource_error("stack")


def _int_power(a: int, b: int) -> int:
    if a not in (0, 1, -1):
        _check_bits(a.bit_length() * b)
    power: int = a**b  # b >= 0 here (typeshed types int ** int as Any: b may be negative)
    return power


def _unit_power(a: int, b: int) -> int:
    """1 or -1 to a negative integer power: an integer in SWI-Prolog (Python's is a float)."""
    return 1 if a == 1 or b % 2 == 0 else -1


def _power_star(a: Number, b: Number) -> Number:
    if b == 0 and type(b) is int:
        return 1  # SWI-Prolog: 0.0 ** 0 is the integer 1
    if type(a) is int and type(b) is int:
        if b < 0:
            if a == 0:
                raise _zero()
            if a in (1, -1):
                return _unit_power(a, b)
            negative_power: float = a ** float(b)
            return negative_power
        _check_power(a, b)
        power: int = a**b  # b >= 0 here
        return power
    return _float_pow(a, b)


def _power_caret(a: Number, b: Number) -> Number:
    if b == 0 and type(b) is int:
        return 1
    if type(a) is int and type(b) is int:
        if b < 0:
            if a in (1, -1):
                return _unit_power(a, b)
            if a == 0:
                raise _zero()
            # SWI-Prolog (prefer_rationals false): 2^ -1 =:= 0.5
            negative_power: float = a ** float(b)
            return negative_power
        _check_power(a, b)
        power: int = a**b  # b >= 0 here
        return power
    return _float_pow(a, b)


def _float_pow(a: Number, b: Number) -> float:
    try:
        result: float | complex = float(a) ** float(b)
    except ZeroDivisionError:
        raise _zero() from None
    except OverflowError:
        raise iso.evaluation_error("float_overflow") from None
    if isinstance(result, complex):
        raise _undefined()
    return result


def _checked(fn: Callable[[float], float]) -> Callable[[Number], float]:
    def wrapped(x: Number) -> float:
        try:
            return fn(x)
        except ValueError:
            raise _undefined() from None
        except OverflowError:
            raise iso.evaluation_error("float_overflow") from None

    return wrapped


def _log(x: Number) -> float:
    if x == 0:
        raise iso.evaluation_error("float_overflow")  # log(0) is -inf (SWI's error)
    if x < 0:  # NaN compares false and flows through as NaN
        raise _undefined()
    return math.log(x)


def _to_int(fn: Callable[[float], float]) -> Callable[[Number], Number]:
    def wrapped(x: Number) -> Number:
        if type(x) is int:
            return x
        if math.isinf(x) or math.isnan(x):
            return x  # SWI-Prolog 9.0.4: truncate(inf) is inf
        return int(fn(x))

    return wrapped


def _round(x: Number) -> Number:
    if type(x) is int:
        return x
    if math.isinf(x) or math.isnan(x):
        return x
    # SWI rounds half away from zero (Python's round() is banker's rounding)
    return math.floor(abs(x) + 0.5) * (1 if x >= 0 else -1)


def _sign(x: Number) -> Number:
    if type(x) is int:
        return (x > 0) - (x < 0)
    return math.copysign(1.0, x) if x != 0 else 0.0


def _min(a: Number, b: Number) -> Number:
    # as SWI-Prolog: of an equal integer and float (1 and 1.0) the float
    if a == b:
        return a if type(a) is float else b
    return a if a < b else b


def _max(a: Number, b: Number) -> Number:
    if a == b:
        return a if type(a) is float else b
    return a if a > b else b


def _shift_left(a: Number, b: Number) -> int:
    a, b = _need_int(a), _need_int(b)
    if b < 0:
        return a >> -b
    if a and b > 0 and a.bit_length() + b > limits.max_bits:
        raise limits.too_large(a.bit_length() + b)
    return a << b


def _shift_right(a: Number, b: Number) -> int:
    a, b = _need_int(a), _need_int(b)
    return _shift_left(a, -b) if b < 0 else a >> b


def _gcd(a: Number, b: Number) -> int:
    return math.gcd(_need_int(a), _need_int(b))


def _msb(a: Number) -> int:
    n = _need_int(a)
    if n < 1:
        raise iso.domain_error("not_less_than_one", a)
    return n.bit_length() - 1


def _lsb(a: Number) -> int:
    n = _need_int(a)
    if n < 1:
        raise iso.domain_error("not_less_than_one", a)
    return (n & -n).bit_length() - 1


def _popcount(a: Number) -> int:
    return bin(_need_int(a)).count("1")


def _copysign(a: Number, b: Number) -> Number:
    value = math.copysign(a, b)
    return int(value) if type(a) is int else value  # SWI: copysign(1, -0.0) is -1


def _random(n: Number) -> int:
    return random.randrange(_need_int(n))


_BINARY: dict[str, Callable[[Number, Number], Number]] = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": _times,
    "/": _div,
    "//": _intdiv,
    "mod": _mod,
    "rem": _rem,
    "div": _floor_div,
    "min": _min,
    "max": _max,
    "**": _power_star,
    "^": _power_caret,
    "atan2": lambda a, b: _atan2(a, b),
    "atan": lambda a, b: _atan2(a, b),
    ">>": _shift_right,
    "<<": _shift_left,
    "/\\": lambda a, b: _need_int(a) & _need_int(b),
    "\\/": lambda a, b: _need_int(a) | _need_int(b),
    "xor": lambda a, b: _need_int(a) ^ _need_int(b),
    "gcd": _gcd,
    "copysign": _copysign,
    "nexttoward": lambda a, b: math.nextafter(float(a), float(b)),
}
# Not evaluable in SWI-Prolog 9.0.4 (the oracle), so not here either: log/2, log2/1,
# cot/1, acot/1, divmod/2, succ/1, plus/2, max_integer, min_integer and the tagged
# integer limits (those are Prolog flags).


def _atan2(a: Number, b: Number) -> float:
    return math.atan2(a, b)  # atan2(0, 0) is 0.0 (SWI-Prolog, C's atan2)


_UNARY: dict[str, Callable[[Number], Number]] = {
    "-": lambda a: -a,
    "+": lambda a: a,
    "abs": abs,
    "sign": _sign,
    "sqrt": _checked(math.sqrt),
    "sin": _checked(math.sin),
    "cos": _checked(math.cos),
    "tan": _checked(math.tan),
    "asin": _checked(math.asin),
    "acos": _checked(math.acos),
    "atan": _checked(math.atan),
    "sinh": _checked(math.sinh),
    "cosh": _checked(math.cosh),
    "tanh": _checked(math.tanh),
    "asinh": _checked(math.asinh),
    "acosh": _checked(math.acosh),
    "atanh": _checked(math.atanh),
    "exp": _checked(math.exp),
    "log": _log,
    "float": float,
    "integer": _round,
    "float_integer_part": lambda a: float(math.trunc(a)),
    "float_fractional_part": lambda a: a - math.trunc(a),
    "truncate": _to_int(math.trunc),
    "round": _round,
    "ceiling": _to_int(math.ceil),
    "floor": _to_int(math.floor),
    "\\": lambda a: ~_need_int(a),
    "msb": _msb,
    "lsb": _lsb,
    "popcount": _popcount,
    "random": _random,
    "random_float": lambda a: random.random(),
}

_CONSTANTS: dict[str, Callable[[], Number]] = {
    "pi": lambda: math.pi,
    "e": lambda: math.e,
    "inf": lambda: math.inf,
    "infinite": lambda: math.inf,
    "nan": lambda: math.nan,
    "epsilon": lambda: 2.220446049250313e-16,
    "random": lambda: random.random(),
    "random_float": lambda: random.random(),
    "cputime": time.process_time,
    "realtime": lambda: int(time.time()),
}


def _check_float(value: float) -> None:
    # SWI-Prolog's float_overflow and float_undefined flags are `error': an operation
    # that yields infinity or NaN raises (the constants inf and nan themselves do not)
    if math.isnan(value):
        raise iso.evaluation_error("undefined")
    raise iso.evaluation_error("float_overflow")


def _check_binary_float(value: float, a: Number, b: Number) -> None:
    # SWI-Prolog: inf + 1 is a float_overflow, inf - inf undefined, nan + 1 is nan
    if not (math.isnan(value) and (math.isnan(a) or math.isnan(b))):
        _check_float(value)


def evaluate(term: Term) -> Number:
    """The value of an arithmetic expression; raises InstantiationError, QueryTypeError or
    EvaluationError like SWI-Prolog."""
    if type(term) is int or type(term) is float:
        return term
    if type(term) is Var:  # deref only a variable: anything else is itself
        term = deref(term)
        if type(term) is int or type(term) is float:
            return term
    if type(term) is Struct:
        args = term.args
        name = term.name
        if len(args) == 2:
            fn2 = _BINARY.get(name)
            if fn2 is not None:
                a = evaluate(args[0])
                b = evaluate(args[1])
                try:
                    value = fn2(a, b)
                except OverflowError:
                    raise iso.evaluation_error("float_overflow") from None
                # + and - grow a bit at a time: checked on the result, which is cheap
                if type(value) is int and value.bit_length() > limits.max_bits:
                    raise limits.too_large(value.bit_length())
                if type(value) is float and not math.isfinite(value):
                    _check_binary_float(value, a, b)
                return value
        elif len(args) == 1:
            fn1 = _UNARY.get(name)
            if fn1 is not None:
                operand = evaluate(args[0])
                try:
                    value = fn1(operand)
                except OverflowError:
                    raise iso.evaluation_error("float_overflow") from None
                if type(value) is int and value.bit_length() > limits.max_bits:
                    raise limits.too_large(value.bit_length())  # integer(1.0e308), succ
                if type(value) is float and not math.isfinite(value) and math.isfinite(operand):
                    _check_float(value)  # truncate(inf) is inf, -inf is -inf
                return value
        if name == "." and len(args) == 2:
            if deref(args[1]) != Atom("[]"):
                raise iso.type_error("[]", term)  # SWI-Prolog's error for [a, b]
            # "[X]" evaluates X, as in SWI; [x] is the character's code
            item = deref(args[0])
            if type(item) is Atom and len(item.name) == 1:
                return ord(item.name)
            return evaluate(item)
        raise iso.type_error("evaluable", Struct("/", (Atom(name), len(args))))
    if type(term) is Var:
        raise iso.instantiation_error()
    if type(term) is Atom:
        const = _CONSTANTS.get(term.name)
        if const is not None:
            return const()
        if term.name == "[]":
            raise iso.type_error("evaluable", term)
        raise iso.type_error("evaluable", Struct("/", (term, 0)))
    if type(term) is str:
        if len(term) == 1:
            return ord(term)
        raise iso.type_error("[]", term)  # SWI-Prolog's error for "ab"
    raise iso.type_error("evaluable", term)


def compare_numbers(a: Number, b: Number) -> int:
    """-1, 0 or 1 comparing two numbers by value (an int and a float compare exactly)."""
    return (a > b) - (a < b)
