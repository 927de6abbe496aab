"""Planning beyond the paper's four scenes (issue 19), run like the demo: a real server,
the simulated robot, HTTP only.

Each scene of ``scenes/beyond_results.json`` names a task, the knowledge files (under
``scenes/knowledge/``) posted before it runs — ``.ttl`` by ``POST /ontologies``, ``.pl``
by ``POST /rules`` — and the sequence the knowledge gives. These are new results: the
demo prints them in their own section, marked as such, never beside the paper's.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from artprof import Prolog

from .loop import Bridge, RunResult
from .sim import SCENES_DIR, SimRobot

BEYOND_RESULTS = SCENES_DIR / "beyond_results.json"
KNOWLEDGE_DIR = SCENES_DIR / "knowledge"


@lru_cache(maxsize=1)
def beyond_results() -> dict[str, Any]:
    """The parsed ``beyond_results.json``."""
    data: dict[str, Any] = json.loads(BEYOND_RESULTS.read_text(encoding="utf-8"))
    return data


def beyond_scenes() -> list[str]:
    return list(beyond_results()["scenes"])


def beyond_scene(name: str) -> dict[str, Any]:
    """``title``, ``task``, ``expected`` and (optional) ``knowledge``, ``facts`` and
    ``status`` (the plan's expected end, default ``succeeded``) of one scene."""
    spec: dict[str, Any] = beyond_results()["scenes"][name]
    return spec


@dataclass
class BeyondRun:
    scene: str
    title: str
    result: RunResult
    expected: list[str]
    trace: list[str]  # why each executed step and each dropped pre-action was there
    seconds: float
    expected_status: str = "succeeded"  # a scene may show a plan that fails, saying why

    @property
    def as_expected(self) -> bool:
        return self.result.status == self.expected_status and self.result.sequence == self.expected


def post_knowledge(client: Prolog, files: list[str]) -> None:
    """Post knowledge files as a user would: Turtle to /ontologies, rules to /rules."""
    for name in files:
        path = KNOWLEDGE_DIR / name
        if path.suffix == ".pl":
            client.load_rules(path.read_text(encoding="utf-8"), source=path.stem)
        else:
            client.load_ontology(path.read_bytes(), "text/turtle")


def plan_trace(client: Prolog, plan_id: str) -> list[str]:
    """The plan's own account: each executed step with its reason, then each dropped
    pre-action with why it was dropped."""
    plan = client.get_plan(plan_id)
    lines = [
        f"{h['step']:2d}. {h['action']['name']}: {h['reason']}"
        + ("" if h["status"] == "succeeded" else f" [{h['status']}]")
        for h in plan["history"]
    ]
    lines.extend(
        f"    {a['name']} dropped: {a.get('reason') or ''}"
        for a in plan["inserted"]
        if a["status"] == "dropped"
    )
    return lines


def run_beyond_scene(
    client: Prolog,
    scene: str,
    *,
    epoch: float,
    out_dir: Path | None = None,
    log: Callable[[str], None] | None = None,
) -> BeyondRun:
    """Post the scene's knowledge, run its task with a fresh simulated robot."""
    spec = beyond_scene(scene)
    t0 = time.perf_counter()
    post_knowledge(client, list(spec.get("knowledge", [])))
    with (
        SimRobot(scene, epoch=epoch) as robot,
        Bridge(client, robot, task=spec["task"], out_dir=out_dir, log=log) as bridge,
    ):
        bridge.start()  # the world as the robot reports it; then what it was told
        facts = [tuple(fact) for fact in spec.get("facts", [])]
        if facts:
            client.assert_triples(facts)
        result = bridge.run()
    trace = plan_trace(client, result.plans[-1])
    return BeyondRun(
        scene,
        str(spec["title"]),
        result,
        list(spec["expected"]),
        trace,
        time.perf_counter() - t0,
        str(spec.get("status", "succeeded")),
    )


def run_beyond(
    client: Prolog,
    out: Path,
    say: Callable[[str], None],
    reset: Callable[[Prolog], None],
    *,
    epoch: float,
) -> list[BeyondRun]:
    """The demo's "beyond the paper" section: every scene on a cleared ABox."""
    runs: list[BeyondRun] = []
    say("")
    say("== Beyond the paper (NEW: not in the paper, nothing to compare with) ==")
    for scene in beyond_scenes():
        say("")
        spec = beyond_scene(scene)
        say(f"== new, {scene}: {spec['title']} ({spec['task']}) ==")
        reset(client)
        run = run_beyond_scene(client, scene, epoch=epoch, out_dir=out / scene, log=say)
        runs.append(run)
        say(format_beyond(run))
    return runs


def format_beyond(run: BeyondRun) -> str:
    lines = [f"  sequence (new): {', '.join(run.result.sequence)}", "  why (the plan's trace):"]
    lines.extend(f"    {line}" for line in run.trace)
    verdict = "as the knowledge predicts" if run.as_expected else "NOT the sequence recorded"
    extra = "" if run.result.succeeded else f" — {run.result.reason.splitlines()[0]}"
    lines.append(
        f"  plan {run.result.status}{extra}; {run.scene} (new): {verdict} ({run.seconds:.2f} s)"
    )
    return "\n".join(lines)
