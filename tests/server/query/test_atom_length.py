"""The atom length bound (issue 10 item 5): an atom or string built at run time past
``ARTPROF_MAX_ATOM_LENGTH`` raises resource_error(max_atom_length) before it is built."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

from artprof_server.errors import ResourceLimitExceeded
from artprof_server.kb import KnowledgeBase
from artprof_server.query import Engine
from artprof_server.query.library.common import text_limit
from artprof_server.query.writer import term_to_text

BOUND = 10_000


@pytest.fixture
def engine() -> Iterator[Engine]:
    saved = text_limit.max_chars
    text_limit.max_chars = BOUND
    try:
        yield Engine(KnowledgeBase(), time_limit=20.0)
    finally:
        text_limit.max_chars = saved


@pytest.mark.parametrize(
    "goal",
    [
        # a doubling loop: each step within the bound until one is not
        "length(L, 14), foldl([_, A0, A1]>>atom_concat(A0, A0, A1), L, ab, _)",
        "A = abcdefghij, length(L, 1001), maplist(=(A), L), atomic_list_concat(L, _)",
        "atomic_list_concat([abc, def], '-', _), length(L, 3000), maplist(=(abcd), L), "
        "atomic_list_concat(L, ',', _)",
        "format(atom(_), '~20000c', [0'x])",
        "format(atom(_), '~30000f', [1.0])",
        "format(atom(_), '~a~a', [" + "'" + "x" * 6000 + "', '" + "y" * 6000 + "'])",
        "tab(20000)",
        'string_concat("' + "s" * 6000 + '", "' + "t" * 6000 + '", _)',
        "numlist(1, 12000, L), maplist([_, 0'z]>>true, L, Cs), atom_codes(_, Cs)",
    ],
)
def test_text_past_the_bound_is_a_resource_error(engine: Engine, goal: str) -> None:
    started = time.perf_counter()
    with pytest.raises(ResourceLimitExceeded) as raised:
        engine.solutions(goal)
    assert term_to_text(raised.value.ball).startswith("error(resource_error(max_atom_length),")
    assert "ARTPROF_MAX_ATOM_LENGTH" in raised.value.message
    assert time.perf_counter() - started < 10


def test_catch_sees_the_iso_term(engine: Engine) -> None:
    [solution] = engine.solutions(
        "length(L, 20), catch(foldl([_, A0, A1]>>atom_concat(A0, A0, A1), L, ab, _), "
        "error(E, _), true)"
    )
    assert solution["E"] == {"term": ["resource_error", "max_atom_length"]}


def test_text_within_the_bound_is_built(engine: Engine) -> None:
    [solution] = engine.solutions(
        "length(L, 10), maplist(=(abcdefghi), L), atomic_list_concat(L, A), atom_length(A, N), "
        "format(atom(F), '~5000c', [0'x]), atom_length(F, M)"
    )
    assert solution["N"] == 90 and solution["M"] == 5000
