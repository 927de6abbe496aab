"""``artprof demo``: the paper's experiments end to end against a real server.

Experiment 1 (Table 4: operator selection by similarity, each grasp executed) and then
Experiment 2's scenes 1–4 (dynamic task planning of TakeAnAppleToPlate), each executed
sequence printed beside the paper's (``scenes/paper_results.json``) with ``match`` or
``MISMATCH``, a PNG per executed step and the similarity heat map written under the
output folder, and wall times. ``artprof-demo/index.html`` shows it all: Table 4 with the
heat map and a picture per grasp, and each scene as a strip of its captioned step
pictures beside the paper's sequence (a list of :class:`Section`, easy to extend).

Each scene runs on a **cleared ABox** of the same server (its plans deleted, then
``DELETE /graphs/abox``) rather than on a fresh server: the TBox, rules and operators
stay loaded, a reset costs milliseconds instead of a server start (~1.5 s), and it is
exactly what a robot starting a new job on a long-running server would see.

Without ``--server`` the demo starts its own ``artprof-server`` (the embedded in-memory
store) as a subprocess on a free port and stops it at the end (:class:`LocalServer`).
"""

from __future__ import annotations

import contextlib
import html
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

from .beyond import run_beyond
from .experiment1 import HEATMAP_NOTE, Experiment1Result, run_experiment1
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
    exp1 = run_experiment1(
        client,
        heatmap=out / "similarity_matrix.png",
        pictures=out / EXPERIMENT1_PICTURES,
        log=say,
    )
    say()
    say(format_experiment1(exp1))
    say(EXPERIMENT1_NOTE)
    say(f"similarity matrix: {exp1.heatmap}   ({exp1.seconds:.2f} s)")
    say(f"  ({HEATMAP_NOTE})")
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
    if scenes is None:  # the new scenes (issue 19): their own section, not the paper's
        run_beyond(client, out, say, reset_server, epoch=EPOCH)
    total = time.perf_counter() - t0
    demo = DemoResult(exp1, runs, total, server_start_s)
    say()
    say(format_times(demo))
    index = write_index(
        out, [experiment1_section(exp1, out), *(scene_section(r, out) for r in runs)]
    )
    say(f"pictures of every step, beside the paper's sequences: {index}")
    say("ALL MATCH" if demo.ok else "SOME RESULTS DO NOT MATCH THE PAPER")
    return demo


# ---------------------------------------------------------------- the index page


@dataclass(frozen=True)
class Section:
    """One part of ``artprof-demo/index.html``: a heading, a verdict, and HTML.

    The demo's index is a list of these; another part of the demo (a scene beyond the
    paper, say) adds its own by building a ``Section`` and passing it to
    :func:`write_index` with the others."""

    title: str
    ok: bool
    body: str  # HTML, already escaped


def write_index(out: Path, sections: Sequence[Section]) -> Path:
    """``out/index.html``: every section, pictures linked relative to ``out`` (so the
    folder can be copied or served as it is). Nothing is loaded from elsewhere."""
    parts = []
    for section in sections:
        verdict = "match" if section.ok else "MISMATCH"
        parts.append(
            f"<section><h2>{html.escape(section.title)} "
            f'<span class="{"ok" if section.ok else "bad"}">{verdict}</span></h2>'
            f"{section.body}</section>"
        )
    page = INDEX_TEMPLATE.format(sections="\n".join(parts))
    path = out / "index.html"
    path.write_text(page, encoding="utf-8")
    return path


def _strip(pictures: Sequence[tuple[Path, str]], out: Path) -> str:
    """A row of step pictures (thumbnails linking to the full size)."""
    cells = []
    for picture, caption in pictures:
        href = html.escape(picture.relative_to(out).as_posix())
        cells.append(
            f'<figure><a href="{href}"><img src="{href}" alt="{html.escape(caption)}" '
            f'loading="lazy"></a><figcaption>{html.escape(caption)}</figcaption></figure>'
        )
    return f'<div class="strip">{"".join(cells)}</div>'


def scene_section(run: SceneRun, out: Path) -> Section:
    """A scene: the executed sequence beside the paper's, then the strip of its steps."""
    rows = []
    for i in range(max(len(run.result.sequence), len(run.paper))):
        done = run.result.sequence[i] if i < len(run.result.sequence) else "-"
        paper = run.paper[i] if i < len(run.paper) else "-"
        ok = i < len(run.expected) and done == run.expected[i]
        rows.append(
            f"<tr><td>{i + 1}</td><td>{html.escape(done)}</td><td>{html.escape(paper)}</td>"
            f'<td class="{"ok" if ok else "bad"}">{"match" if ok else "MISMATCH"}</td></tr>'
        )
    table = (
        "<table><thead><tr><th>step</th><th>executed here</th><th>the paper's sequence</th>"
        f"<th>agrees</th></tr></thead><tbody>{''.join(rows)}</tbody></table>"
    )
    status = html.escape(f"plan {run.result.status}: {run.result.reason}")
    pictures = [(s.snapshot, s.label) for s in run.result.steps if s.snapshot is not None]
    return Section(
        f"Experiment 2, {run.scene}",
        run.match,
        f"<p>{status} ({run.seconds:.1f} s)</p>{table}{_strip(pictures, out)}",
    )


def experiment1_section(result: Experiment1Result, out: Path) -> Section:
    """Table 4 with every column named, the heat map and a picture per grasp."""
    header, *rows = _experiment1_rows(result)
    table = "<table><thead><tr>{}</tr></thead><tbody>{}</tbody></table>".format(
        "".join(f"<th>{html.escape(h)}</th>" for h in header),
        "".join(
            "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
        ),
    )
    grasps = sorted((out / EXPERIMENT1_PICTURES).glob("*.png"))
    names = {s.body: s for s in result.selections}
    pictures = [
        (p, f"{names[b].name}: {names[b].operator}" if (b := _body_of(p)) in names else p.stem)
        for p in grasps
    ]
    heatmap = ""
    if result.heatmap is not None:
        href = html.escape(result.heatmap.relative_to(out).as_posix())
        heatmap = (
            f'<figure><img class="heatmap" src="{href}" alt="similarity heat map">'
            f"<figcaption>{html.escape(HEATMAP_NOTE)}</figcaption></figure>"
        )
    return Section(
        "Experiment 1: operators by similarity (Table 4)",
        result.ok,
        f"{table}<p>{html.escape(EXPERIMENT1_NOTE)}</p>{heatmap}{_strip(pictures, out)}",
    )


def _body_of(picture: Path) -> str:
    """``03_apple_1_FAILED.png`` → ``apple_1``."""
    stem = picture.stem.removesuffix("_FAILED")
    return stem.split("_", 1)[1] if "_" in stem else stem


INDEX_TEMPLATE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>ARTProF demo</title>
<style>
body {{ font: 15px/1.45 system-ui, sans-serif; margin: 1rem 2rem; color: #1b1f24; }}
table {{ border-collapse: collapse; margin: .5rem 0; }}
th, td {{ border: 1px solid #d0d7de; padding: .2rem .5rem; text-align: left; }}
th {{ background: #f6f8fa; }}
.ok {{ color: #1a7f37; font-weight: 600; }} .bad {{ color: #b3261e; font-weight: 600; }}
.strip {{ display: flex; gap: .6rem; overflow-x: auto; padding-bottom: .5rem; }}
.strip figure {{ margin: 0; flex: 0 0 auto; }}
.strip img {{ height: 220px; border: 1px solid #d0d7de; }}
figcaption {{ font-size: 13px; color: #57606a; max-width: 28rem; }}
img.heatmap {{ max-width: 36rem; }}
</style></head><body>
<h1>ARTProF demo: the paper's experiments, step by step</h1>
{sections}
</body></html>
"""


# ---------------------------------------------------------------- printing


EXPERIMENT1_PICTURES = "experiment1"
EXPERIMENT1_NOTE = (
    "SIM(object, operator's class): Eq. 1 between the detected object (its measured size) "
    "and the object class of the operator chosen for it; 1.000 (exact) when that class is "
    "the object's own."
)


def _experiment1_rows(result: Experiment1Result) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = [
        (
            "object",
            "operator chosen",
            "SIM(object, operator's class)",
            "paper's operator",
            "grasp held",
            "vs paper",
        )
    ]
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
    return rows


def format_experiment1(result: Experiment1Result) -> str:
    return _table(_experiment1_rows(result))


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


def _table(rows: Sequence[tuple[str, ...]]) -> str:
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
