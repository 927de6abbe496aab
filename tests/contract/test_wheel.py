"""The wheel ships every data file the packages read at run time (the console's static
files, the rules, the scenes, the ROS message definitions, the grammar, the ontology, the
OpenAPI spec), and setuptools has nothing to warn about: a folder of data only that is
not in setup.py's package list is dropped by newer setuptools (it warns first)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

from test_typecheck_layout import REPO, package_folders

# what each package reads from its own folder at run time (pyproject.toml's package-data)
DATA = {
    "artprof_server": ["**/*.lark", "api/ui/static/*"],
    "artprof": ["openapi.json"],
    "artprof_ontology": ["*.owl", "rules/*.pl"],
    "artprof_bridge": ["scenes/*.json", "scenes/knowledge/*", "ros/definitions/*/*/*"],
}


def test_the_wheel_holds_every_data_file_and_builds_without_warnings(tmp_path: Path) -> None:
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split()
    source = tmp_path / "source"  # a clean copy: no build/ folder left from another build
    for name in tracked:
        if (REPO / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, source / name)
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "-w", str(tmp_path), str(source)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert built.returncode == 0, built.stdout + built.stderr
    assert "absent from the `packages` configuration" not in built.stdout + built.stderr
    (wheel,) = tmp_path.glob("artprof-*.whl")
    shipped = set(zipfile.ZipFile(wheel).namelist())
    folders = package_folders()
    expected = []
    for package, patterns in DATA.items():
        root = REPO / folders[package]
        for pattern in patterns:
            found = [p for p in root.glob(pattern) if p.is_file() and "__pycache__" not in p.parts]
            assert found, f"{package}: nothing matches {pattern}"
            expected += [f"{package}/{p.relative_to(root).as_posix()}" for p in found]
    assert sorted(set(expected) - shipped) == []
    assert not [name for name in shipped if "/examples/" in name or "__pycache__" in name]
