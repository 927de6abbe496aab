"""What the contract tests of the committed documents (client/openapi.json,
client/asyncapi.json) share."""

from __future__ import annotations

import difflib
from pathlib import Path

import pytest


def assert_committed_is_current(committed: Path, fresh: str, made_by: str, regenerate: str) -> None:
    """Fail with the first lines of the diff unless ``committed`` holds ``fresh`` (the
    document as ``made_by`` makes it now), saying how to ``regenerate`` it."""
    on_disk = committed.read_text(encoding="utf-8") if committed.exists() else ""
    if fresh != on_disk:
        name = f"client/{committed.name}"
        diff = "".join(
            list(
                difflib.unified_diff(
                    on_disk.splitlines(keepends=True),
                    fresh.splitlines(keepends=True),
                    f"{name} (committed)",
                    f"{made_by} (now)",
                )
            )[:60]
        )
        pytest.fail(f"{name} is stale: {regenerate}\n{diff}")
