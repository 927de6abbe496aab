"""Tests that need a system program (SWI-Prolog, PostgreSQL, ROS, Chromium).

Outside CI such a test skips and says which Debian package brings the program
(``scripts/install_system_packages.sh`` installs them all). Inside CI (``CI`` set, as
``.ci/run`` runs) a missing program fails the test instead: there it must run for real.
"""

from __future__ import annotations

import os
import shutil

import pytest


def in_ci() -> bool:
    return os.environ.get("CI", "").lower() not in ("", "0", "false", "no")


def require_program(program: str, package: str) -> str:
    """The path of ``program``; skip (fail in CI) when it is not installed."""
    path = shutil.which(program)
    if path is None:
        message = (
            f"{program} is not installed (Debian package {package}; "
            "scripts/install_system_packages.sh installs it)"
        )
        if in_ci():
            pytest.fail(message)
        pytest.skip(message)
    return path


def require_path(path: str, package: str) -> str:
    """``path`` itself; skip (fail in CI) when it does not exist."""
    if not os.path.exists(path):
        message = (
            f"{path} does not exist (Debian package {package}; "
            "scripts/install_system_packages.sh installs it)"
        )
        if in_ci():
            pytest.fail(message)
        pytest.skip(message)
    return path
