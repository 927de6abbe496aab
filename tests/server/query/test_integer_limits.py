"""The integer size bound (SWI-Prolog's max_integer_size): refused before the operation."""

from __future__ import annotations

import sys
import time

import pytest

from artprof_server.errors import ResourceLimitExceeded
from artprof_server.kb import KnowledgeBase
from artprof_server.query import Engine
from artprof_server.query.arith import limits


@pytest.fixture(scope="module")
def engine() -> Engine:
    limits.set_max_bytes(2048)
    return Engine(KnowledgeBase(), time_limit=5.0)


@pytest.mark.parametrize(
    "goal",
    [
        "X is 2**(2**40)",
        "X is 3**30000000, Y is X mod 7",
        "X is 7^(2^30)",
        "X is (-3)**(10**9)",
        "X is 1 << (1 << 40)",
        "X is 2**10000 * 2**10000",
        "X is 2**16383 + 2**16383",
        "X is -(2**16383) - 2**16383",
        "X = 2, Y is X ** 20000",
    ],
)
def test_too_large_integers_are_refused_at_once(engine: Engine, goal: str) -> None:
    start = time.perf_counter()
    with pytest.raises(ResourceLimitExceeded) as info:
        engine.run(goal)
    assert time.perf_counter() - start < 0.5  # milliseconds, not the minutes it would take
    assert info.value.details["error"] == {
        "term": ["error", {"term": ["resource_error", "max_integer_size"]}, "_"]
    }
    assert "max_integer_size" in info.value.message


@pytest.mark.parametrize(
    ("goal", "expected"),
    [
        ("X is 2**16383, Y is X mod 7", 2**16383 % 7),
        ("X is 2**8000 * 2**8000 mod 1000", 2**16000 % 1000),
        ("X is 1 ** (10**12)", 1),
        ("X is (-1) ** (10**12 + 1)", -1),
        ("X is 0 ** (10**12)", 0),
        ("X is 5 << 16000 >> 16000", 5),
        ("X is 2 ** -2", 0.25),
    ],
)
def test_integers_within_the_bound_are_exact(engine: Engine, goal: str, expected) -> None:
    [solution] = engine.run(goal)
    assert solution["X"] == expected or solution.get("Y") == expected


def test_the_largest_integer_prints(engine: Engine) -> None:
    """Python refuses to print ints over 4300 digits; every integer within the bound
    must still print (the bound sets Python's limit to fit it)."""
    limits.set_max_bytes(4096)
    try:
        [solution] = engine.run("X is 2**32000, atom_length(X, L)")
        assert solution["L"] == len(str(2**32000)) > 4300
    finally:
        limits.set_max_bytes(2048)
    assert sys.get_int_max_str_digits() >= 4300
