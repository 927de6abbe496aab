"""The query package's layering: which module may import which (docs/contracts.md).

Read from the source with ``ast`` (imports under ``TYPE_CHECKING`` and inside functions
count too), so a cycle cannot hide behind a lazy import.
"""

from __future__ import annotations

import ast
from pathlib import Path

import artprof_server.query as query_package

PACKAGE = "artprof_server.query"
ROOT = Path(query_package.__file__).parent

# lower layers first; a module may import only modules of its own or a lower layer,
# and never itself in a circle
LAYERS: list[set[str]] = [
    {"memory"},  # the cell accounting make_list charges (imports nothing of the package)
    {"terms"},
    {"cycles"},  # rational trees: cycle detection and the written form
    {"writer", "order", "hints", "cost"},
    {"iso"},
    {"arith", "parser", "rdf_terms", "encoding"},
    {"compile", "flags"},
    {"database"},
    {"builtins"},
    {"machine"},
    {"library.registry"},
    {"library.common"},
    {"library.prelude", "library.output", "library.terms", "library.arithmetic"},
    {
        "library.lists",
        "library.atoms",
        "library.database",
        "library.system",
        "library.rdf",
        "library.flags",
        "library.allsolutions",
        "library.solutions",
        "library.types",
    },
    {"library"},
    {"engine"},
    {""},  # the package's __init__ (the public re-exports)
]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path) -> set[str]:
    """Modules of the query package that ``path`` imports (names relative to it)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == PACKAGE:
                # "from artprof_server.query import parser" names a submodule
                for alias in node.names:
                    if (ROOT / f"{alias.name}.py").exists() or (ROOT / alias.name).is_dir():
                        found.add(alias.name)
                    else:
                        found.add("")
            elif node.module.startswith(PACKAGE + "."):
                name = node.module[len(PACKAGE) + 1 :]
                found.add(name)
                for alias in node.names:
                    if (ROOT / name.replace(".", "/") / f"{alias.name}.py").exists():
                        found.add(f"{name}.{alias.name}")
    return found


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def layer_of(name: str) -> int:
    for i, layer in enumerate(LAYERS):
        if name in layer:
            return i
    raise AssertionError(f"module {name!r} of the query package is in no layer (add it)")


def test_every_module_is_in_a_layer() -> None:
    for name in modules():
        layer_of(name)


def test_imports_only_go_down_the_layers() -> None:
    wrong = []
    for name, path in modules().items():
        for target in imported_modules(path):
            if target == name:
                continue
            if layer_of(target) > layer_of(name) or (
                layer_of(target) == layer_of(name) and target != name
            ):
                wrong.append(f"{name or '__init__'} imports {target or '__init__'}")
    assert not wrong, wrong


def test_no_module_uses_another_modules_private_names() -> None:
    wrong = []
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(PACKAGE):
                for alias in node.names:
                    # "parser as _parser" imports a public module under a private alias
                    if alias.name.startswith("_"):
                        wrong.append(f"{name} imports {alias.name} from {node.module}")
    assert not wrong, wrong


def test_no_module_is_over_900_lines() -> None:
    long = {
        name: n
        for name, path in modules().items()
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > 900
    }
    assert not long, long


def test_the_checker_sees_a_forbidden_import(tmp_path: Path) -> None:
    # the check itself must be able to fail: a low module importing the engine
    probe = tmp_path / "probe.py"
    probe.write_text("from artprof_server.query.engine import Engine\n", encoding="utf-8")
    assert imported_modules(probe) == {"engine"}
    assert layer_of("engine") > layer_of("terms")
