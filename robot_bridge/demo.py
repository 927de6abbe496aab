"""``artprof demo``: the paper's experiments end to end against a real server.

Experiment 1 (Table 4: operator selection by similarity, each grasp executed) and then
Experiment 2's scenes 1–4 (dynamic task planning of TakeAnAppleToPlate), each executed
sequence printed beside the paper's (``scenes/paper_results.json``) with ``match`` or
``MISMATCH``, a PNG per executed step and the similarity heat map written under the
output folder, and wall times.

Each scene runs on a **cleared ABox** of the same server (its plans deleted, then
``DELETE /graphs/abox``) rather than on a fresh server: the TBox, rules and operators
stay loaded, a reset costs milliseconds instead of a server start (~1.5 s), and it is
exactly what a robot starting a new job on a long-running server would see.

Without ``--server`` the demo starts its own ``artprof-server`` (the embedded in-memory
store) as a subprocess on a free port and stops it at the end (:class:`LocalServer`).
"""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TextIO

import httpx

from artprof import NotFoundError, Prolog

from .experiment1 import Experiment1Result, run_experiment1
from .loop import Bridge, RetryPolicy, RunResult
from .paper import expected_sequence, paper_scenes, paper_sequence
from .sim import SimRobot

EPOCH = 1_700_000_000.0  # fixed detection stamps: the demo is reproducible
DEFAULT_OUT = Path("artprof-demo")


@dataclass
class SceneRun:
    """One Experiment 2 scene: what ran, and whether it is what the paper reports."""

    scene: str
    result: RunResult
    expected: list[str]
    paper: list[str]
    seconds: float

    @property
    def match(self) -> bool:
        return self.result.succeeded and self.result.sequence == self.expected


@dataclass
class DemoResult:
    experiment1: Experiment1Result
    scenes: list[SceneRun]
    seconds: float
    server_start_s: float | None

    @property
    def ok(self) -> bool:
        return self.experiment1.ok and all(s.match for s in self.scenes)


class LocalServer:
    """``artprof-server`` as a subprocess on a free 127.0.0.1 port, up until closed."""

    def __init__(self, startup_timeout: float = 60.0) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.startup_timeout = startup_timeout
        self.process: subprocess.Popen[bytes] | None = None
        self.start_s: float | None = None

    def start(self) -> LocalServer:
        t0 = time.perf_counter()
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "artprof_server.main",
                "--port",
                str(self.port),
                "--log-level",
                "warning",
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        deadline = time.monotonic() + self.startup_timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                err = (
                    self.process.stderr.read().decode(errors="replace")
                    if self.process.stderr
                    else ""
                )
                raise RuntimeError(f"artprof-server exited with {self.process.returncode}: {err}")
            try:
                if httpx.get(self.url + "/health", timeout=1.0).status_code == 200:
                    self.start_s = time.perf_counter() - t0
                    return self
            except httpx.TransportError:
                time.sleep(0.05)
        self.close()
        raise RuntimeError(f"artprof-server did not answer /health in {self.startup_timeout} s")

    def close(self) -> None:
        if self.process is None or self.process.poll() is not None:
            return
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=5)
        if self.process.stderr is not None:
            self.process.stderr.close()

    def __enter__(self) -> LocalServer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def reset_server(client: Prolog) -> None:
    """Forget every plan and everything learnt at run time (the ABox)."""
    for plan in client.list_plans():
        with contextlib.suppress(NotFoundError):  # gone meanwhile
            client.delete_plan(plan["id"])
    client.clear_graph("abox")


def run_scene(
    client: Prolog,
    scene: str,
    *,
    out_dir: Path | None = None,
    log: Callable[[str], None] | None = None,
    retry: RetryPolicy | None = None,
) -> RunResult:
    """Run the paper's task in ``scene`` with a fresh simulated robot."""
    with (
        SimRobot(scene, epoch=EPOCH) as robot,
        Bridge(client, robot, out_dir=out_dir, log=log, retry=retry) as bridge,
    ):
        return bridge.run()


def run_demo(
    client: Prolog,
    out: Path = DEFAULT_OUT,
    scenes: Sequence[str] | None = None,
    *,
    stream: TextIO | None = None,
    server_start_s: float | None = None,
) -> DemoResult:
    """Experiment 1, then each scene on a cleared ABox; prints the comparison."""
    t0 = time.perf_counter()
    stream = stream or sys.stdout

    def say(line: str = "") -> None:
        print(line, file=stream, flush=True)

    out.mkdir(parents=True, exist_ok=True)
    say("== Experiment 1: operator selection by similarity (Table 4) ==")
    reset_server(client)
    exp1 = run_experiment1(client, heatmap=out / "similarity_matrix.png", log=say)
    say()
    say(format_experiment1(exp1))
    say(f"similarity matrix: {exp1.heatmap}   ({exp1.seconds:.2f} s)")
    runs: list[SceneRun] = []
    for scene in scenes or paper_scenes():
        say()
        say(f"== Experiment 2, {scene}: artprof:TakeAnAppleToPlate ==")
        reset_server(client)
        t_scene = time.perf_counter()
        result = run_scene(client, scene, out_dir=out / scene, log=say)
        run = SceneRun(
            scene,
            result,
            expected_sequence(scene),
            paper_sequence(scene),
            time.perf_counter() - t_scene,
        )
        runs.append(run)
        say(format_scene(run))
    total = time.perf_counter() - t0
    demo = DemoResult(exp1, runs, total, server_start_s)
    say()
    say(format_times(demo))
    say("ALL MATCH" if demo.ok else "SOME RESULTS DO NOT MATCH THE PAPER")
    return demo


# ---------------------------------------------------------------- printing


def format_experiment1(result: Experiment1Result) -> str:
    rows = [("object", "operator chosen", "similarity", "paper's operator", "grasp held", "")]
    for s in result.selections:
        sim = (
            "-" if s.similarity is None else f"{s.similarity:.3f}" + (" (exact)" if s.exact else "")
        )
        rows.append(
            (
                s.name,
                s.operator or "-",
                sim,
                s.paper_operator,
                "yes" if s.grasp_held else "NO",
                "match" if s.match else "MISMATCH",
            )
        )
    return _table(rows)


def format_scene(run: SceneRun) -> str:
    width = max([len(x) for x in [*run.result.sequence, "executed"]]) + 2
    lines = [f"  {'executed':<{width}s}paper"]
    n = max(len(run.result.sequence), len(run.paper))
    for i in range(n):
        done = run.result.sequence[i] if i < len(run.result.sequence) else "-"
        paper = run.paper[i] if i < len(run.paper) else "-"
        ok = i < len(run.expected) and done == run.expected[i]
        lines.append(f"  {done:<{width}s}{paper:<40s} {'match' if ok else 'MISMATCH'}")
    verdict = "match" if run.match else "MISMATCH"
    extra = "" if run.result.succeeded else f" — {run.result.reason.splitlines()[0]}"
    lines.append(f"  plan {run.result.status}{extra}; {run.scene}: {verdict} ({run.seconds:.2f} s)")
    return "\n".join(lines)


def format_times(demo: DemoResult) -> str:
    rows = [("part", "wall time")]
    if demo.server_start_s is not None:
        rows.append(("server start", f"{demo.server_start_s:.2f} s"))
    rows.append(("experiment 1", f"{demo.experiment1.seconds:.2f} s"))
    rows.extend((run.scene, f"{run.seconds:.2f} s") for run in demo.scenes)
    rows.append(("total", f"{demo.seconds + (demo.server_start_s or 0.0):.2f} s"))
    return _table(rows)


def _table(rows: list[tuple[str, ...]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def main_demo(
    server: str | None,
    out: Path,
    scenes: Sequence[str] | None,
    *,
    token: str | None = None,
    timeout: float = 60.0,
    stream: TextIO | None = None,
) -> int:
    """What ``artprof demo`` runs: 0 when everything matches the paper, else 1."""
    stream = stream or sys.stdout
    if server is not None:
        with Prolog(server, token=token, timeout=timeout) as client:
            return 0 if run_demo(client, out, scenes, stream=stream).ok else 1
    print("starting artprof-server (in-memory store) ...", file=stream, flush=True)
    with LocalServer() as local, Prolog(local.url, token=token, timeout=timeout) as client:
        print(f"server up at {local.url} in {local.start_s:.2f} s", file=stream, flush=True)
        result = run_demo(client, out, scenes, stream=stream, server_start_s=local.start_s)
        return 0 if result.ok else 1
