"""The ``artprof`` command line, run as a subprocess against the live server."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from client_support import NUMBERS, artprof_cli


def test_query_table(server_url: str) -> None:
    result = artprof_cli(server_url, "query", "clienttest_pair(A, B)", "--all")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        "A              B",
        "-------------  -----",
        "a              1",
        "'hello world'  [x,y]",
    ]


def test_query_table_shortens_iris(server_url: str) -> None:
    result = artprof_cli(server_url, "query", "clienttest_lit(L), clienttest_iri(I)")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["L", "I"]
    assert lines[2].split() == ["literal(type(xsd:double,0.08))", "xsd:double"]


def test_query_first_solution_by_default(server_url: str) -> None:
    result = artprof_cli(server_url, "query", "clienttest_num(X)")
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["X", "-", "1"]
    assert "more solutions" in result.stderr


def test_query_json(server_url: str) -> None:
    result = artprof_cli(server_url, "query", "clienttest_num(X)", "--all", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout) == [{"X": i} for i in range(1, NUMBERS + 1)]
    result = artprof_cli(server_url, "query", "clienttest_num(X)", "--limit", "2", "--json")
    assert json.loads(result.stdout) == [{"X": 1}, {"X": 2}]


def test_query_true_and_false(server_url: str) -> None:
    assert artprof_cli(server_url, "query", "clienttest_yes").stdout.strip() == "true."
    assert artprof_cli(server_url, "query", "clienttest_num(0)").stdout.strip() == "false."


def test_query_syntax_error(server_url: str) -> None:
    result = artprof_cli(server_url, "query", "clienttest_num(X")
    assert result.returncode == 1
    assert result.stdout == ""
    first = result.stderr.splitlines()[0]
    assert first.startswith("error: syntax_error: ")
    assert "line 1" in first and "column" in first
    assert "^" in result.stderr  # a caret under the error


def test_unknown_predicate_error(server_url: str) -> None:
    result = artprof_cli(server_url, "query", "clienttest_nope(X)")
    assert result.returncode == 1
    assert result.stderr.startswith("error: unknown_predicate: ")


def test_a_misspelled_predicate_prints_what_was_meant_and_fails(server_url: str) -> None:
    result = artprof_cli(server_url, "query", "rdfs_subclas_of(X, artprof:'Fruit')")
    assert result.returncode == 1
    assert result.stdout == ""
    assert result.stderr.splitlines()[0].startswith(
        "error: unknown_predicate: unknown procedure rdfs_subclas_of/2; "
        "did you mean rdfs_subclass_of/2"
    )


def test_a_misspelled_class_prints_a_warning_beside_false(server_url: str) -> None:
    # before the warnings this printed a bare "false." and nothing else
    result = artprof_cli(server_url, "query", "rdfs_individual_of(X, artprof:'Aple')")
    assert result.returncode == 0, result.stderr  # the query ran; it has no solution
    assert result.stdout.strip() == "false."
    assert result.stderr.splitlines() == [
        "warning: artprof:Aple is not mentioned anywhere; did you mean artprof:Apple?"
    ]
    # a class that is there: no warning
    result = artprof_cli(server_url, "query", "rdfs_subclass_of(artprof:'Apple', C)", "--all")
    assert result.returncode == 0 and result.stderr == "", result.stderr


def test_health(server_url: str) -> None:
    result = artprof_cli(server_url, "health")
    assert result.returncode == 0, result.stderr
    assert "status: ok" in result.stdout


def test_assert_and_retract(server_url: str) -> None:
    triple = ["http://example.org/cli#cup", "http://example.org/cli#height"]
    literal = ["--literal", "0.1", "--datatype", "http://www.w3.org/2001/XMLSchema#double"]
    result = artprof_cli(server_url, "assert", *triple, *literal)
    assert (result.returncode, result.stdout.strip()) == (0, "added 1"), result.stderr
    result = artprof_cli(server_url, "retract", *triple, *literal)
    assert (result.returncode, result.stdout.strip()) == (0, "removed 1"), result.stderr
    # the same again: the triple is gone, so what was asked cannot be done
    result = artprof_cli(server_url, "retract", *triple, *literal)
    assert (result.returncode, result.stdout.strip()) == (1, "removed 0")
    assert "no such triple" in result.stderr
    result = artprof_cli(server_url, "assert", triple[0], "rdf:type", "http://example.org/cli#Cup")
    assert (result.returncode, result.stdout.strip()) == (0, "added 1"), result.stderr


def test_load_rules_and_ontology(server_url: str, tmp_path: Path) -> None:
    rules = tmp_path / "cli_rules.pl"
    rules.write_text("cli_loaded(yes).\n", encoding="utf-8")
    onto = tmp_path / "cli_onto.ttl"
    onto.write_text(
        "<http://example.org/cli#Box> a <http://www.w3.org/2002/07/owl#Class> .\n",
        encoding="utf-8",
    )
    result = artprof_cli(server_url, "load", str(rules), str(onto))
    assert result.returncode == 0, result.stderr
    assert "cli_loaded/1" in result.stdout
    assert "added 1 triples" in result.stdout
    result = artprof_cli(server_url, "query", "cli_loaded(X)", "--json")
    assert json.loads(result.stdout) == [{"X": "yes"}]


def test_load_syntax_error(server_url: str, tmp_path: Path) -> None:
    rules = tmp_path / "cli_broken.pl"
    rules.write_text("fine(1).\nbroken( :- .\n", encoding="utf-8")
    result = artprof_cli(server_url, "load", str(rules))
    assert result.returncode == 1
    assert result.stderr.startswith("error: syntax_error: ")
    assert "line 2" in result.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["query"],  # missing GOAL
        ["query", "true", "--limit", "0"],
        ["assert", "ex:s", "ex:p"],  # no object
        ["assert", "ex:s", "ex:p", "ex:o", "--literal", "1"],
        ["load", "/no/such/file.pl"],
        ["no-such-command"],
    ],
)
def test_usage_errors_exit_2(server_url: str, args: list[str]) -> None:
    result = artprof_cli(server_url, *args)
    assert result.returncode == 2
    assert "usage:" in result.stderr


def test_help_has_examples() -> None:
    for command in ("query", "health", "assert", "retract", "load"):
        result = subprocess.run(
            [sys.executable, "-m", "artprof.cli", command, "--help"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert result.returncode == 0
        assert "example" in result.stdout and "artprof " + command in result.stdout


def test_connection_failure_exit_1() -> None:
    result = artprof_cli("http://127.0.0.1:1", "health")
    assert result.returncode == 1
    assert result.stderr.startswith("error: connection_failed: ")


def test_openapi_writes_the_committed_spec(tmp_path, server_url: str) -> None:
    committed = Path(__file__).resolve().parents[2] / "client" / "openapi.json"
    built = tmp_path / "built.json"
    result = artprof_cli(server_url, "openapi", "--out", str(built))
    assert result.returncode == 0, result.stderr
    assert built.read_text() == committed.read_text()
    fetched = tmp_path / "fetched.json"
    result = artprof_cli(server_url, "openapi", "--from-server", "--out", str(fetched))
    assert result.returncode == 0, result.stderr
    assert (
        json.loads(fetched.read_text())["paths"].keys()
        == json.loads(committed.read_text())["paths"].keys()
    )


def test_serve_runs_the_server(tmp_path) -> None:
    import socket
    import time

    import httpx

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "artprof", "serve", "--port", str(port), "--log-level", "warning"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 120  # start-up only: a loaded CI machine takes its time
        while True:
            try:
                assert (
                    httpx.get(f"http://127.0.0.1:{port}/health", timeout=1).json()["status"] == "ok"
                )
                break
            except httpx.TransportError:
                assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
                assert time.monotonic() < deadline, "artprof serve did not come up"
                time.sleep(0.1)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
