"""Schemathesis against the OpenAPI document, every check, zero failures (issue 10 item 8).

A real uvicorn on 127.0.0.1 with one admin token; ``st run`` (schemathesis's own command,
in a child process) reads the server's live ``/openapi.json`` and runs its four phases:
the documented examples, coverage of each schema's edges, random fuzzing and stateful
sequences following the links it infers. The checks include a 5xx, a status code or
response body the document does not declare, a request the schema forbids that the server
accepts, one the schema allows that it refuses (see ``schemathesis.toml`` for the only
operations where a 400 is allowed: texts in a language a schema cannot state), a 405
without the right ``Allow`` header, and a route that ignores its token.

The seed and the example counts are fixed (``schemathesis.toml``): the same requests on
every run, about 2-3 minutes on a loaded 2-core machine.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from live_server import LiveServer, running_server

from artprof_server.config import Settings

HERE = Path(__file__).parent
TOKEN = "fuzz-admin-token"
ST = Path(sys.executable).with_name("st")


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    settings = Settings(query_time_limit=1.0, tokens={TOKEN: "admin"})
    with running_server(settings) as live:
        yield live


@pytest.mark.timeout(900)
def test_schemathesis_finds_nothing(server: LiveServer, tmp_path: Path) -> None:
    assert ST.exists(), f"schemathesis's st command is missing next to {sys.executable}"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), env.get("PYTHONPATH")]))
    env["SCHEMATHESIS_HOOKS"] = "schemathesis_hooks"
    command = [
        str(ST),
        "--config-file",
        str(HERE / "schemathesis.toml"),
        "--no-color",
        "run",
        f"{server.url}/openapi.json",
        "--checks",
        "all",
        "--header",
        f"Authorization: Bearer {TOKEN}",
    ]
    run = subprocess.run(
        command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=840
    )
    output = run.stdout + run.stderr
    summary = output[output.rfind("SUMMARY") :] if "SUMMARY" in output else output[-3000:]
    assert run.returncode == 0, f"schemathesis failed (exit {run.returncode}):\n{output[-20000:]}"
    # A run that tested nothing also exits 0: every operation must have been reached.
    assert "Tested: " in summary, summary
    selected = summary.split("Selected: ")[1].split()[0]  # "39/39"
    tested = summary.split("Tested: ")[1].split()[0]
    assert tested == selected.split("/")[0] == selected.split("/")[1], summary
    # The server survived it all, and still answers.
    assert httpx.get(server.url + "/health", timeout=10).status_code == 200
