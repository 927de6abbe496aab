"""Benchmark: the next-action decision of dynamic task planning on scene 4's knowledge.

Scene 4 of Experiment 2 (box empty, apple in the closed drawer): seven steps, pre-actions
at depths 1 and 2. A scripted world (tests/server/planning/world.py) executes each step
and reports the result; we time what the server does with it.

* in-process: ``Planner.report()`` called directly — the whole decision (ingest the
  detections, apply effects and robot facts, run Algorithm 1 to the next step, rank its
  operator) — and the same without the perception ingest; ``Planner.next()`` (the
  repeated GET) alone;
* HTTP: a real uvicorn on 127.0.0.1: ``POST /plans/{id}/actions/{n}/result`` (the
  decision) and ``GET /plans/{id}/next`` after it.

Run: ``.venv/bin/python bench/bench_planning.py [--runs N]``. Prints medians (p50) and
p90 in milliseconds. Not a test.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "server" / "planning"))
sys.path.insert(0, str(ROOT / "tests"))

from live_server import running_server  # noqa: E402
from planning_world import World, scene  # noqa: E402

from artprof_server.api.schemas.plans import NextAction  # noqa: E402
from artprof_server.config import Settings  # noqa: E402
from artprof_server.kb import nodes  # noqa: E402
from artprof_server.perception import IngestResult, Perception, parse_message  # noqa: E402
from artprof_server.planning.planner import Planner  # noqa: E402
from artprof_server.services import Services, build_services  # noqa: E402

TASK = "artprof:TakeAnAppleToPlate"


def setup(services: Services, perception: Perception, world: World) -> None:
    kb = services.kb
    kb.clear("abox")
    perception.ingest(world.detections())
    kb.add(
        [
            nodes.triple(f["subject"], f["predicate"], f["object"], kb.prefixes)
            for f in world.facts()
        ]
    )


class Timed(Perception):
    """A perception that counts its ingest time, so it can be subtracted from a report."""

    spent = 0.0

    def ingest(self, message: Any) -> IngestResult:
        start = time.perf_counter()
        try:
            return super().ingest(message)
        finally:
            self.spent += time.perf_counter() - start


def in_process(runs: int) -> dict[str, list[float]]:
    settings = Settings()
    services = build_services(settings)
    timed = Timed(services.kb, settings)
    planner = Planner(services.kb, services.engine, timed)
    out: dict[str, list[float]] = {"report": [], "decision": [], "next": []}
    for _ in range(runs):
        world = scene(4)
        setup(services, timed, world)
        created = planner.create(TASK)
        state = planner.next(created.id)
        while state.step is not None:
            # the world reads the step as the robot gets it (GET /plans/{id}/next)
            shown = NextAction.of(state).model_dump(exclude_none=True)
            result = world.result(world.execute(shown))
            detections = parse_message(result.pop("detections"))
            timed.spent = 0.0
            start = time.perf_counter()
            state = planner.report(created.id, state.step.number, detections=detections, **result)
            spent = time.perf_counter() - start
            out["report"].append(spent * 1000)
            out["decision"].append((spent - timed.spent) * 1000)
            start = time.perf_counter()
            planner.next(created.id)
            out["next"].append((time.perf_counter() - start) * 1000)
        assert state.status == "succeeded", state
        planner.delete(created.id)
    return out


def over_http(runs: int) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {"result": [], "next": []}
    with (
        running_server(Settings()) as server,
        httpx.Client(base_url=server.url, timeout=30) as http,
    ):
        services = server.services
        for _ in range(runs):
            world = scene(4)
            setup(services, services.perception, world)
            plan_id = http.post("/plans", json={"task": TASK}).json()["id"]
            state = http.get(f"/plans/{plan_id}/next").json()
            while not state["done"]:
                body = world.result(world.execute(state))
                start = time.perf_counter()
                reply = http.post(f"/plans/{plan_id}/actions/{state['step']}/result", json=body)
                out["result"].append((time.perf_counter() - start) * 1000)
                reply.raise_for_status()
                start = time.perf_counter()
                state = http.get(f"/plans/{plan_id}/next").json()
                out["next"].append((time.perf_counter() - start) * 1000)
            assert state["status"] == "succeeded", state
            http.delete(f"/plans/{plan_id}")
    return out


def row(name: str, samples: list[float]) -> str:
    ordered = sorted(samples)
    p90 = ordered[min(len(ordered) - 1, int(len(ordered) * 0.9))]
    return f"{name:<58} {len(samples):>6} {statistics.median(samples):>9.2f} {p90:>9.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30, help="plans per measurement")
    args = parser.parse_args()
    in_proc = in_process(args.runs)
    http = over_http(args.runs)
    print(f"scene 4, {args.runs} plans x 7 steps; milliseconds")
    print(f"{'measurement':<58} {'n':>6} {'p50':>9} {'p90':>9}")
    print(row("in-process  report(): ingest + effects + decision", in_proc["report"]))
    print(row("in-process  decision (report() minus perception ingest)", in_proc["decision"]))
    print(row("in-process  next() (repeated GET, no new result)", in_proc["next"]))
    print(row("HTTP        POST /plans/{id}/actions/{n}/result", http["result"]))
    print(row("HTTP        GET /plans/{id}/next after the result", http["next"]))


if __name__ == "__main__":
    main()
