"""Constants shared by the client tests and their conftest (facts the server is given)."""

from __future__ import annotations

import subprocess
import sys

QUERY_TIME_LIMIT = 1.0
TEST_SOURCE = "client_tests"
NUMBERS = 120  # facts clienttest_num(1..NUMBERS): enough for several chunks
XSD = "http://www.w3.org/2001/XMLSchema#"

TEST_RULES = "\n".join(
    [f"clienttest_num({i})." for i in range(1, NUMBERS + 1)]
    + [
        f"clienttest_iri('{XSD}double').",
        f"clienttest_lit(literal(type('{XSD}double', 0.08))).",
        "clienttest_pair(a, 1).",
        "clienttest_pair('hello world', [x, y]).",
        "clienttest_yes.",
    ]
)


def artprof_cli(server_url: str, *args: str) -> subprocess.CompletedProcess[str]:
    """``artprof --server URL ARGS...`` as a subprocess, output captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "artprof.cli", "--server", server_url, *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
