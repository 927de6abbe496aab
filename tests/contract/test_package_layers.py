"""The project's layering: which package may import which (docs/contracts.md, "Layers").

Read from the source with ``ast``: imports inside functions and under ``TYPE_CHECKING``
count too, so a cycle or an upward import cannot hide behind a lazy import. The query
package's own layers are checked in ``tests/server/query/test_query_layers.py``.
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SERVER = REPO / "server"
FOLDERS = {"server": "artprof_server", "client": "artprof", "robot_bridge": "artprof_bridge"}

# the server's units, lower layers first: a unit may import only units of a lower layer
SERVER_LAYERS: list[set[str]] = [
    {"__init__"},  # the version
    {"errors"},  # the one exception tree
    {"access"},  # roles, tokens, the current caller's role
    {"namespaces", "config"},
    {"kb"},  # the knowledge base and its stores
    {"query", "sparql", "operations"},  # engines over the knowledge base; backup/check
    {"goal_effects", "operators", "perception", "events"},
    {"sessions", "planning"},
    {"services"},  # the composition root
    {"api"},  # the HTTP layer (the only one that imports fastapi)
    {"main"},  # `artprof-server`: settings, uvicorn
    {"commands"},  # `artprof serve` / `openapi` through the client's plugin group
]
# the only units that may import the web framework and the ASGI server
WEB_UNITS = {"api", "main", "commands"}
WEB_MODULES = {"fastapi", "starlette", "uvicorn", "sse_starlette"}


def imported_modules(path: Path) -> set[str]:
    """Absolute module names ``path`` imports, at any depth."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def server_unit(path: Path) -> str:
    parts = path.relative_to(SERVER).with_suffix("").parts
    return parts[0]


def unit_of_module(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "artprof_server":
        return None
    if len(parts) == 1:
        return "__init__"
    name = parts[1]
    if (SERVER / name).is_dir() or (SERVER / f"{name}.py").exists():
        return name
    return "__init__"  # "from artprof_server import __version__"


def layer_of(unit: str) -> int:
    for i, layer in enumerate(SERVER_LAYERS):
        if unit in layer:
            return i
    raise AssertionError(f"server unit {unit!r} is in no layer (add it to SERVER_LAYERS)")


def server_files() -> list[Path]:
    return sorted(SERVER.rglob("*.py"))


def test_every_server_unit_is_in_a_layer() -> None:
    units = {server_unit(p) for p in server_files()}
    assert {"kb", "query", "api", "planning"} <= units  # the tree was read
    for unit in units:
        layer_of(unit)


def shown(path: Path) -> str:
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else path.name


def upward_imports(path: Path, unit: str) -> list[str]:
    wrong = []
    for module in imported_modules(path):
        target = unit_of_module(module)
        if target is None or target == unit:
            continue
        if layer_of(target) >= layer_of(unit):
            wrong.append(f"{shown(path)} ({unit}) imports {module} ({target})")
    return wrong


def test_server_units_import_only_lower_layers() -> None:
    wrong = [w for p in server_files() for w in upward_imports(p, server_unit(p))]
    assert not wrong, "\n".join(sorted(wrong))


def test_only_the_http_layer_imports_the_web_framework() -> None:
    wrong = sorted(
        f"{path.relative_to(REPO)} imports {module}"
        for path in server_files()
        if server_unit(path) not in WEB_UNITS
        for module in imported_modules(path)
        if module.split(".")[0] in WEB_MODULES
    )
    assert not wrong, "\n".join(wrong)


def test_the_bridge_reaches_the_server_only_over_http() -> None:
    # the bridge (and its ROS node) uses the client; it may start `artprof_server.main`
    # as a separate process (a string, not an import), never import it
    files = sorted((REPO / "robot_bridge").rglob("*.py"))
    assert len(files) > 10
    wrong = sorted(
        f"{path.relative_to(REPO)} imports {module}"
        for path in files
        for module in imported_modules(path)
        if module.split(".")[0] == "artprof_server"
    )
    assert not wrong, "\n".join(wrong)


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    # the check itself must be able to fail: the knowledge base importing the HTTP layer,
    # lazily inside a function
    probe = tmp_path / "probe.py"
    probe.write_text(
        "def f():\n    from artprof_server.api.app import create_app\n", encoding="utf-8"
    )
    assert upward_imports(probe, "kb") != []
    assert "artprof_server.api.app" in imported_modules(probe)
    assert upward_imports(probe, "commands") == []


def test_no_module_of_the_packages_is_over_900_lines() -> None:
    # issue 17: a module that grows past this holds two jobs; split it along them
    files = [p for folder in FOLDERS for p in (REPO / folder).rglob("*.py")]
    assert len(files) > 100
    long = {
        shown(path): n
        for path in files
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > 900
    }
    assert not long, long
