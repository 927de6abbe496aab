"""ROS 1 message and service types generated with genpy from the definitions we keep.

The project keeps the ``.msg`` / ``.srv`` files of three packages under
``definitions/``: ``json_prolog_msgs`` (KnowRob's, so that md5sums match the published
package), ``vision_msgs`` (ROS 1 layout; Debian does not package it) and our own
``artprof_msgs`` (plan stepping, forwarder counters). :func:`ensure_messages` turns them
into Python modules with genpy's own generators — what catkin would run, without a
catkin workspace — into a cache folder keyed by a hash of the definitions and genpy's
version, and puts that folder on ``sys.path``. Dependencies (``std_msgs``,
``geometry_msgs``, ``sensor_msgs``) are the system's: their ``.msg`` files (Debian's
``ros-*-msgs`` packages, under ``/usr/share/<package>/msg``) for generation, their
Python modules (``python3-*-msgs``) at run time.

This module needs genpy (Debian's ``python3-genpy``), so it runs under ROS's Python.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path

DEFINITIONS = Path(__file__).with_name("definitions")
"""The kept ``.msg`` / ``.srv`` files, one folder per ROS package."""

GENERATED_PACKAGES = ("vision_msgs", "json_prolog_msgs", "artprof_msgs")
"""In dependency order: artprof_msgs uses vision_msgs."""

SYSTEM_MESSAGE_ROOTS = (Path("/usr/share"),)
"""Where Debian installs ROS packages' definitions (``<root>/<package>/msg``)."""

SYSTEM_DEPENDENCIES = ("std_msgs", "geometry_msgs", "sensor_msgs")

CACHE_ENV = "ARTPROF_ROS_MSG_CACHE"
"""Environment variable naming the cache folder (default: ``$ROS_HOME/artprof_msgs`` or
``~/.ros/artprof_msgs``)."""


class MessageGenerationError(RuntimeError):
    """The kept definitions could not be turned into Python modules."""


def default_cache_root() -> Path:
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    ros_home = os.environ.get("ROS_HOME") or str(Path.home() / ".ros")
    return Path(ros_home) / "artprof_msgs"


def _definition_files(package: str) -> list[Path]:
    folder = DEFINITIONS / package
    return sorted([*folder.glob("msg/*.msg"), *folder.glob("srv/*.srv")])


def definitions_digest(genpy_version: str) -> str:
    """A hash of every kept definition and the generator's version: the cache key."""
    digest = hashlib.sha256(genpy_version.encode())
    for package in GENERATED_PACKAGES:
        for path in _definition_files(package):
            digest.update(f"{package}/{path.parent.name}/{path.name}\0".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _system_search_path(roots: Iterable[Path]) -> dict[str, list[str]]:
    search: dict[str, list[str]] = {}
    for package in SYSTEM_DEPENDENCIES:
        for root in roots:
            folder = root / package / "msg"
            if folder.is_dir():
                search[package] = [str(folder)]
                break
        else:
            raise MessageGenerationError(
                f"the .msg files of {package} are not installed (looked in "
                f"{', '.join(str(r / package / 'msg') for r in roots)}; Debian package "
                f"ros-{package.replace('_', '-')})"
            )
    return search


def _require_genpy() -> str:
    """genpy's version; a clear error when this is not ROS's Python."""
    try:
        import genpy  # noqa: F401
    except ImportError as exc:
        raise MessageGenerationError(
            "genpy is not importable: run under ROS's Python (Debian's /usr/bin/python3 "
            "with python3-genpy, or a venv made from it with --system-site-packages)"
        ) from exc
    from importlib import metadata

    try:
        return metadata.version("genpy")
    except metadata.PackageNotFoundError:
        return "unknown"


def _generate_into(target: Path, roots: Iterable[Path]) -> None:
    from genpy.generate_initpy import write_modules
    from genpy.generator import MsgGenerator, SrvGenerator

    search = _system_search_path(roots)
    for package in GENERATED_PACKAGES:
        if (DEFINITIONS / package / "msg").is_dir():
            search[package] = [str(DEFINITIONS / package / "msg")]
    for package in GENERATED_PACKAGES:
        package_dir = target / package
        package_dir.mkdir(parents=True)
        (package_dir / "__init__.py").write_text("")
        for kind, generator in (("msg", MsgGenerator()), ("srv", SrvGenerator())):
            files = sorted(str(p) for p in (DEFINITIONS / package / kind).glob(f"*.{kind}"))
            if not files:
                continue
            out = package_dir / kind
            status = generator.generate_messages(package, files, str(out), search)
            if status:
                raise MessageGenerationError(
                    f"genpy could not generate {package}/{kind} (status {status})"
                )
            write_modules(str(out))


def ensure_messages(cache_root: Path | None = None, *, roots: Iterable[Path] | None = None) -> Path:
    """Generate the message modules once (per definitions and genpy version) and put
    their folder first on ``sys.path``; returns that folder.

    Safe when several processes start at once: each generates into a private temporary
    folder and renames it into place; a loser of the race uses the winner's.
    """
    version = _require_genpy()
    root = cache_root or default_cache_root()
    target = root / definitions_digest(version)
    if not (target / "artprof_msgs" / "srv" / "__init__.py").exists():
        root.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=".generating-", dir=root))
        try:
            _generate_into(scratch / "out", list(roots or SYSTEM_MESSAGE_ROOTS))
            try:
                (scratch / "out").rename(target)
            except OSError:
                if not target.exists():
                    raise
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
    if str(target) not in sys.path:
        sys.path.insert(0, str(target))
    return target


def main(argv: list[str] | None = None) -> int:
    """``python -m artprof_bridge.ros.messages``: generate and print the folder (for
    ``PYTHONPATH``, so that unchanged ROS programs can ``import json_prolog_msgs``)."""
    del argv
    try:
        print(ensure_messages())
    except MessageGenerationError as exc:
        print(f"artprof-ros: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
