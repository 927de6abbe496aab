"""The lexer's quoted tokens take memory in proportion to their text, not 800 bytes per
character (issue 10: a 3 MB quoted atom took 2.4 GB)."""

from __future__ import annotations

import tracemalloc

import pytest

from artprof_server.namespaces import PrefixMap
from artprof_server.query import parse_query

SIZE = 200_000


# (a back-quoted string becomes a list of codes, one cell a character: bounded by the
# query text limit, not by the lexer)
@pytest.mark.parametrize(("open_", "close"), [("'", "'"), ('"', '"')])
def test_a_long_quoted_token_is_lexed_in_bounded_memory(open_: str, close: str) -> None:
    parse_query("X = 'warm up'", PrefixMap())
    text = f"X = {open_}{'a' * SIZE}{close}"
    tracemalloc.start()
    try:
        goal, _ = parse_query(text, PrefixMap())
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert goal is not None
    # the text and a few copies of it: the regex engine's backtracking stack (the
    # repetition was not possessive) took ~800 bytes a character, 160 MB here
    assert peak < 40 * SIZE, f"{peak / 1e6:.0f} MB at the peak for a {SIZE}-character token"


def test_escaped_quotes_still_lex() -> None:
    from artprof_server.kb import KnowledgeBase
    from artprof_server.query import Engine

    engine = Engine(KnowledgeBase())
    [solution] = engine.solutions("X = 'it''s', atom_length(X, N), Y = \"a\\\"b\"")
    assert (solution["X"], solution["N"], solution["Y"]) == ("it's", 4, 'a"b')
