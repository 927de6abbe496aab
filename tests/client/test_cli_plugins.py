"""Subcommands from other packages reach ``artprof`` through the ``artprof.commands``
entry-point group; the client package itself never imports the server or the bridge."""

from __future__ import annotations

import ast
import io
import subprocess
import sys
from pathlib import Path

import artprof
from artprof.cli import EXIT_ERROR, Subcommand, _missing_command, plugin_subcommands

CLIENT = Path(artprof.__file__).resolve().parent
REPO = Path(__file__).resolve().parents[2]


def imported_modules(path: Path) -> set[str]:
    """Every module a file imports, at any depth (function-level imports included)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
    return names


def test_the_client_never_imports_the_server_or_the_bridge() -> None:
    offending = {
        f"{path.name}: {module}"
        for path in CLIENT.rglob("*.py")
        for module in imported_modules(path)
        if module.split(".")[0] in {"artprof_server", "artprof_bridge"}
    }
    assert len(list(CLIENT.rglob("*.py"))) > 5  # the client's files were read
    assert offending == set()


def test_the_installed_plugins_give_demo_serve_and_openapi() -> None:
    found, broken = plugin_subcommands()
    assert broken == {}
    assert {c.name for c in found} >= {"demo", "serve", "openapi"}
    assert all(isinstance(c, Subcommand) for c in found)


def test_a_plugin_that_failed_to_load_is_named_with_its_reason() -> None:
    err = io.StringIO()
    status = _missing_command(["--timeout", "5", "demo"], {"demo": "ImportError: x"}, err)
    assert status == EXIT_ERROR
    assert err.getvalue() == "error: artprof demo could not be loaded: ImportError: x\n"
    assert _missing_command(["query", "true"], {}, io.StringIO()) is None


def test_artprof_server_openapi_writes_the_contract(tmp_path: Path) -> None:
    out = tmp_path / "spec.json"
    done = subprocess.run(
        [sys.executable, "-m", "artprof_server.main", "openapi", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert out.read_text(encoding="utf-8") == (REPO / "client" / "openapi.json").read_text(
        encoding="utf-8"
    )


def test_artprof_bridge_demo_is_artprof_demo() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "artprof_bridge.main", "demo", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: artprof demo")
    assert "--scenes" in done.stdout
