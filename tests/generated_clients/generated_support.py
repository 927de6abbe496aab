"""Helpers of the generated-client and example tests: the generation functions of
scripts/generate_clients.py, running an example program, and what every program prints.

A module of its own, not conftest.py: ``from conftest import`` could find another
suite's conftest first."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "client" / "examples"


def load_generate_clients() -> ModuleType:
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import generate_clients
    finally:
        sys.path.pop(0)
    return generate_clients


def run_program(cmd: list[str], timeout: float = 60, **kwargs: Any) -> dict[str, dict[str, Any]]:
    """Run an example; its JSON output lines by their ``step``."""
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kwargs)
    assert done.returncode == 0, f"{cmd[0]} failed:\n{done.stdout}\n{done.stderr}"
    steps: dict[str, dict[str, Any]] = {}
    for line in done.stdout.splitlines():
        if line.startswith("{"):
            record = json.loads(line)
            steps[record["step"]] = record
    return steps


APPLE = "http://artprof.org/kb/object/apple_1"
PLATE = "http://artprof.org/kb/object/plate_1"
PLAN_STEPS = [
    "PickingUpAnObject(apple_1)",
    "NavigatingTo(plate_1)",
    "PuttingDownAnObject(apple_1)",
]


def check_common_steps(steps: dict[str, dict[str, Any]]) -> None:
    """What the Python and TypeScript programs both do, against a fresh server."""
    assert steps["health"]["status"] == "ok"
    assert steps["query"]["solutions"] == [{"X": "a"}, {"X": "b"}, {"X": "c"}]
    assert steps["query"]["finished"] == 1
    assert steps["error"]["error"] == "syntax_error"
    details = steps["error"]["details"]
    assert (details["line"], details["column"]) == (1, 13)
    assert details["error"]["term"][0] == "error"  # the ISO error term (issue 12)
    objects = {o["object"]: o for o in steps["detections"]["objects"]}
    assert set(objects) == {APPLE, PLATE}
    assert objects[APPLE]["class"] == "http://artprof.org/ontology#Apple"
    assert {o["status"] for o in objects.values()} == {"new"}
    plan = steps["plan"]
    assert (plan["done"], plan["status"]) == (True, "succeeded")
    assert plan["actions"] == PLAN_STEPS
