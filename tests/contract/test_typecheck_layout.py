"""typecheck/ gives mypy each package under its import name: one symlink per entry of
setup.py's folder-to-name map, so the two cannot drift apart."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def package_folders() -> dict[str, str]:
    tree = ast.parse((REPO / "setup.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "PACKAGE_FOLDERS" for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no PACKAGE_FOLDERS")


def test_each_package_has_its_symlink_and_nothing_else() -> None:
    folders = package_folders()
    links = {p.name: p for p in (REPO / "typecheck").iterdir()}
    assert set(links) == set(folders)
    for name, folder in folders.items():
        assert links[name].is_symlink(), name
        assert links[name].resolve() == (REPO / folder).resolve(), name
