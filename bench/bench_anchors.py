"""The anchors measured, not quoted: ARTProF beside SWI-Prolog, pengines, rdflib and
Oxigraph, side by side in one run.

    python bench/bench_anchors.py [--sizes 1000 10000 100000] [--repeat 15]
                                  [--http-rounds 5] [--http-requests 400] [--smoke]
                                  [--out bench/results]

In-process, on the same generated data (the shipped ontology plus an ABox of N objects
typed with subclasses of ``artprof:Fruit``), each case's goal text runs in ARTProF's
engine and in SWI-Prolog semweb (``anchors/semweb.pl``, one ``swipl`` process per size);
the enumeration also runs as SPARQL in rdflib and in pyoxigraph. Over HTTP (one
keep-alive client each, loopback), ``artprof-server`` in its own process is measured
interleaved, round by round, with SWI-Prolog's own HTTP server running a json_prolog-like
``/query`` handler and with pengines (create + ask + destroy in one request), both from
``anchors/http_server.pl``.

Writes ``<out>/<date>.md`` (every figure and ratio, the machine's cores and load) and
PNG plots beside it, and prints the same tables. SWI-Prolog comes from Debian's
``swi-prolog-nox`` (``scripts/install_system_packages.sh``). ``--smoke`` is the short
version CI runs: small sizes, few repetitions, figures printed and not asserted.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
from _common import median, percentile, print_table
from live_server import free_port
from rdflib import RDF, Graph, URIRef

from artprof_bridge.demo import LocalServer
from artprof_ontology import DIRECTORY as ONTOLOGY
from artprof_server.config import Settings
from artprof_server.main import tune_runtime
from artprof_server.namespaces import ARTPROF
from artprof_server.services import build_services

HERE = Path(__file__).resolve().parent
ANCHORS = HERE / "anchors"
FRUITS = ["Apple", "Orange", "Banana", "Watermelon"]
BENCH_NS = "http://artprof.org/kb/bench/"
SUBCLASS_CHECKS = 100


@dataclass(frozen=True)
class Case:
    """One goal, run to all solutions in both systems. ``swi_text`` differs only where
    the two name a built-in differently (said in the table)."""

    name: str
    text: str
    swi_text: str | None = None

    @property
    def swi(self) -> str:
        return self.swi_text or self.text


DETECTION = "ex:'det_bench'"
DETECTION_ASSERTS = ", ".join(
    f"rdf_assert({DETECTION}, {p}, {o})"
    for p, o in [
        ("rdf:type", "artprof:'Perception'"),
        ("artprof:detectionOf", "ex:'obj_0'"),
        ("artprof:positionX", "literal(type(xsd:double, '0.52'))"),
        ("artprof:positionY", "literal(type(xsd:double, '-0.31'))"),
        ("artprof:positionZ", "literal(type(xsd:double, '0.81'))"),
        ("artprof:orientationX", "literal(type(xsd:double, '0.0'))"),
        ("artprof:orientationY", "literal(type(xsd:double, '0.0'))"),
        ("artprof:orientationZ", "literal(type(xsd:double, '0.0'))"),
        ("artprof:orientationW", "literal(type(xsd:double, '1.0'))"),
        ("artprof:detectionScore", "literal(type(xsd:double, '0.93'))"),
        ("artprof:timestamp", "literal(type(xsd:double, '1765000000.5'))"),
        ("artprof:frameId", "literal(camera)"),
    ]
)

CASES = [
    Case("findall enumeration", "findall(X, rdfs_individual_of(X, artprof:'Fruit'), L)"),
    Case(
        "aggregate_all(count)",
        "aggregate_all(count, rdfs_individual_of(X, artprof:'Fruit'), C)",
    ),
    Case(
        f"subclass checks x{SUBCLASS_CHECKS}",
        f"forall(between(1, {SUBCLASS_CHECKS}, _), "
        "rdfs_subclass_of(artprof:'Apple', artprof:'Object'))",
    ),
    Case(
        "one detection's asserts (12 triples, then retracted)",
        f"{DETECTION_ASSERTS}, rdf_retract({DETECTION}, _, _)",
        f"{DETECTION_ASSERTS}, rdf_retractall({DETECTION}, _, _)",
    ),
    Case(
        "§4.2 operator conjunction",
        "rdf(Op, rdf:type, artprof:'Algorithm'), "
        "rdf(Op, artprof:operatorAction, artprof:'PickingUpAnObject'), "
        "rdf(Op, artprof:objectActedOn, artprof:'Orange'), "
        "rdf(Op, artprof:serviceName, N)",
    ),
]

SPARQL_ENUMERATION = (
    "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> "
    "PREFIX artprof: <http://artprof.org/ontology#> "
    "SELECT DISTINCT ?x WHERE { ?c rdfs:subClassOf* artprof:Fruit . ?x a ?c }"
)


@dataclass
class Report:
    """Everything measured in one run, rendered as Markdown at the end."""

    started: dt.datetime
    sections: list[str] = field(default_factory=list)
    plots: list[str] = field(default_factory=list)

    def table(self, title: str, header: list[str], rows: list[list[object]]) -> None:
        print_table(title, header, rows)
        lines = [f"## {title}", "", "| " + " | ".join(header) + " |"]
        lines.append("|" + "|".join("---" for _ in header) + "|")
        for row in rows:
            cells = [f"{c:.3f}" if isinstance(c, float) else str(c) for c in row]
            lines.append("| " + " | ".join(cells) + " |")
        self.sections.append("\n".join(lines))

    def note(self, text: str) -> None:
        print(text)
        self.sections.append(text)


def abox_triples(n: int) -> list[tuple[URIRef, URIRef, URIRef]]:
    return [
        (URIRef(f"{BENCH_NS}obj_{i}"), RDF.type, ARTPROF[FRUITS[i % len(FRUITS)]]) for i in range(n)
    ]


def ontology_files() -> list[Path]:
    return sorted(p for p in ONTOLOGY.iterdir() if p.suffix in (".ttl", ".owl"))


def swipl_version() -> str:
    out = subprocess.run(["swipl", "--version"], capture_output=True, text=True, check=True)
    return out.stdout.strip()


# -- in-process ------------------------------------------------------------------------


def time_ms(fn: Callable[[], object], repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def measure_engine(n: int, repeat: int) -> dict[str, tuple[float, int]]:
    services = build_services(Settings())
    services.engine.consult(":- rdf_register_prefix(ex, 'http://artprof.org/kb/bench/').", "bench")
    services.kb.add(abox_triples(n))
    tune_runtime()
    results = {}
    for case in CASES:
        solutions = len(services.engine.run(case.text))
        results[case.name] = (
            time_ms(lambda c=case: services.engine.run(c.text), repeat),
            solutions,
        )
    services.close()
    return results


def measure_swi(n: int, repeat: int, workdir: Path) -> dict[str, tuple[float, int]]:
    abox = workdir / f"abox_{n}.nt"
    graph = Graph()
    for triple in abox_triples(n):
        graph.add(triple)
    graph.serialize(abox, format="nt")
    goals = workdir / "goals.tsv"
    goals.write_text("".join(f"{c.name}\t{c.swi}\n" for c in CASES), encoding="utf-8")
    command = ["swipl", str(ANCHORS / "semweb.pl"), str(repeat), str(goals), str(abox)]
    out = subprocess.run(
        command + [str(p) for p in ontology_files()], capture_output=True, text=True, check=True
    )
    results = {}
    for line in out.stdout.splitlines():
        name, ms, solutions = line.split("\t")
        results[name] = (float(ms), int(solutions))
    return results


def measure_sparql(n: int, repeat: int) -> dict[str, float]:
    """The enumeration as SPARQL: rdflib over ARTProF's own store, and pyoxigraph."""
    # every row of the enumeration, and time for rdflib to produce them at 100k
    services = build_services(Settings(max_solutions_per_request=10_000_000, query_time_limit=600))
    services.kb.add(abox_triples(n))
    rdflib_ms = time_ms(
        lambda: services.sparql.query(SPARQL_ENUMERATION),
        max(1, repeat // 5) if n > 10_000 else repeat,
    )
    services.close()
    figures = {"rdflib SPARQL": rdflib_ms}
    try:
        import pyoxigraph
    except ImportError:
        return figures
    store = pyoxigraph.Store()
    for path in ontology_files():
        store.load(path.read_bytes(), format=pyoxigraph.RdfFormat.TURTLE)
    abox = "".join(f"<{s}> <{p}> <{o}> .\n" for s, p, o in abox_triples(n))
    store.load(abox.encode(), format=pyoxigraph.RdfFormat.N_TRIPLES)
    figures["pyoxigraph SPARQL"] = time_ms(lambda: list(store.query(SPARQL_ENUMERATION)), repeat)
    return figures


def in_process(report: Report, sizes: list[int], repeat: int) -> dict[str, dict[int, float]]:
    """Per size and case, ours beside SWI's; returns the series the plot draws."""
    series: dict[str, dict[int, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            reps = repeat if n <= 10_000 else max(3, repeat // 3)
            ours = measure_engine(n, reps)
            swi = measure_swi(n, reps, Path(tmp))
            sparql = measure_sparql(n, reps)
            rows: list[list[object]] = []
            for case in CASES:
                our_ms, our_count = ours[case.name]
                swi_ms, swi_count = swi[case.name]
                agree = "" if our_count == swi_count else f" (solutions {our_count} vs {swi_count})"
                rows.append([case.name, our_ms, swi_ms, f"{our_ms / swi_ms:.1f}x{agree}"])
                series.setdefault(f"ARTProF: {case.name}", {})[n] = our_ms
                series.setdefault(f"SWI: {case.name}", {})[n] = swi_ms
            for name, ms in sparql.items():
                ratio = ms / swi["findall enumeration"][0]
                rows.append(
                    [f"enumeration as {name}", ms, swi["findall enumeration"][0], f"{ratio:.1f}x"]
                )
                series.setdefault(name, {})[n] = ms
            report.table(
                f"In-process, {n:,} objects: median ms (ours vs SWI-Prolog semweb)",
                ["case", "ARTProF ms", "SWI semweb ms", "ARTProF / SWI"],
                rows,
            )
    differing = [c for c in CASES if c.swi_text]
    if differing:
        report.note(
            "Goal texts are identical in both systems except: "
            + "; ".join(
                f"{c.name}: SWI uses rdf_retractall/3 where ARTProF has rdf_retract/3"
                for c in differing
            )
            + ". SWI reads and expands each goal once; ARTProF parses the text on every run."
        )
    return series


# -- HTTP ------------------------------------------------------------------------------


@dataclass
class Target:
    name: str
    call: Callable[[], None]
    pid: int
    latencies: list[float] = field(default_factory=list)
    elapsed: float = 0.0
    cpu: float = 0.0


class SwiServer:
    """SWI-Prolog's HTTP server with the json_prolog-like handler and pengines."""

    def __init__(self) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen[bytes] | None = None

    def __enter__(self) -> SwiServer:
        self.process = subprocess.Popen(
            ["swipl", str(ANCHORS / "http_server.pl"), f"--port={self.port}", "--pengines"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/health", timeout=1).status_code == 200:
                    return self
            except httpx.TransportError:
                time.sleep(0.05)
        raise RuntimeError("SWI-Prolog's HTTP server did not start")

    def __exit__(self, *exc: object) -> None:
        if self.process is not None:
            self.process.terminate()
            self.process.wait(timeout=10)


@contextlib.contextmanager
def artprof_server(**environment: str) -> Iterator[LocalServer]:
    """``artprof-server`` in its own process (as ``artprof demo`` starts it), with extra
    ``ARTPROF_*`` variables; ``ARTPROF_HOT_PATHS=false`` gives the routes-only figure the
    fast path is measured against."""
    saved = {name: os.environ.get(name) for name in environment}
    os.environ.update(environment)
    try:
        server = LocalServer().start()
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    try:
        yield server
    finally:
        server.close()


def cpu_seconds(pid: int) -> float:
    """User + system CPU time a process has used (Linux /proc): the server's own cost
    per request, which the machine's load disturbs far less than wall time."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def http(report: Report, rounds: int, requests: int) -> dict[str, Target]:
    query = {"query": "X is 1+1"}
    pengine = {"ask": "X is 1+1", "template": "X", "format": "json", "destroy": True}
    with (
        artprof_server() as fast_server,
        artprof_server(ARTPROF_HOT_PATHS="false") as routes_server,
        SwiServer() as swi,
        httpx.Client(base_url=fast_server.url) as ours,
        httpx.Client(base_url=routes_server.url) as routes,
        httpx.Client(base_url=swi.url) as theirs,
    ):
        ours_pid, routes_pid, swi_pid = (
            _pid(fast_server.process),
            _pid(routes_server.process),
            _pid(swi.process),
        )
        opened = ours.post(
            "/queries", json={"query": "between(1, inf, X)", "mode": "incremental"}
        ).json()
        next_path = f"/queries/{opened['id']}/next"

        def check(response: httpx.Response, expect: Callable[[dict], bool]) -> None:
            response.raise_for_status()
            if not expect(response.json()):
                raise RuntimeError(f"unexpected answer: {response.text[:200]}")

        targets = [
            Target(
                "ARTProF GET /health (floor)",
                lambda: ours.get("/health").raise_for_status(),
                ours_pid,
            ),
            Target(
                "ARTProF POST /query",
                lambda: check(
                    ours.post("/query", json=query), lambda j: j["solutions"][0]["X"] == 2
                ),
                ours_pid,
            ),
            Target(
                "ARTProF POST /query, routes only (ARTPROF_HOT_PATHS=false)",
                lambda: check(
                    routes.post("/query", json=query), lambda j: j["solutions"][0]["X"] == 2
                ),
                routes_pid,
            ),
            Target(
                "ARTProF POST /queries/{id}/next",
                lambda: check(ours.post(next_path), lambda j: j["status"] == "OK"),
                ours_pid,
            ),
            Target(
                "SWI-Prolog HTTP POST /query",
                lambda: check(
                    theirs.post("/query", json=query), lambda j: j["solutions"][0]["X"] == 2
                ),
                swi_pid,
            ),
            Target(
                "pengines create+ask+destroy",
                lambda: check(
                    theirs.post("/pengine/create", json=pengine),
                    lambda j: j["answer"]["data"]["data"] == [2],
                ),
                swi_pid,
            ),
        ]
        for target in targets:  # warm-up: connections open, caches filled
            for _ in range(50):
                target.call()
        for _ in range(rounds):
            for target in targets:
                cpu_start = cpu_seconds(target.pid)
                round_start = time.perf_counter()
                for _ in range(requests):
                    start = time.perf_counter()
                    target.call()
                    target.latencies.append(time.perf_counter() - start)
                target.elapsed += time.perf_counter() - round_start
                target.cpu += cpu_seconds(target.pid) - cpu_start
    by_name = {t.name: t for t in targets}
    floor = median(by_name["ARTProF GET /health (floor)"].latencies)
    swi_rate = _rate(by_name["SWI-Prolog HTTP POST /query"])
    swi_cpu = _cpu_per_request(by_name["SWI-Prolog HTTP POST /query"])
    pengines_rate = _rate(by_name["pengines create+ask+destroy"])
    rows: list[list[object]] = []
    for target in targets:
        p50 = median(target.latencies)
        rate = _rate(target)
        rows.append(
            [
                target.name,
                rate,
                p50 * 1e3,
                percentile(target.latencies, 99) * 1e3,
                f"{rate / swi_rate:.2f}x",
                f"{rate / pengines_rate:.2f}x",
                f"{p50 / floor:.2f}x",
                _cpu_per_request(target) * 1e6,
                f"{_cpu_per_request(target) / swi_cpu:.2f}x",
            ]
        )
    report.table(
        f"HTTP, one keep-alive client each, loopback, {rounds} interleaved rounds of {requests}",
        [
            "request",
            "req/s",
            "p50 ms",
            "p99 ms",
            "rate / SWI HTTP",
            "rate / pengines",
            "p50 / own floor",
            "server CPU µs/request",
            "CPU / SWI HTTP",
        ],
        rows,
    )
    one_shot = median(by_name["ARTProF POST /query"].latencies)
    step = median(by_name["ARTProF POST /queries/{id}/next"].latencies)
    report.note(
        f"\nA next_solution on an open query: p50 {step / one_shot:.2f}x the one-shot query."
    )
    return by_name


def _rate(target: Target) -> float:
    return len(target.latencies) / target.elapsed


def _cpu_per_request(target: Target) -> float:
    return target.cpu / len(target.latencies)


def _pid(process: subprocess.Popen[bytes] | None) -> int:
    assert process is not None, "the server process is not running"
    return process.pid


# -- plots and the results file --------------------------------------------------------


def plot(
    report: Report,
    out: Path,
    stem: str,
    series: dict[str, dict[int, float]],
    targets: dict[str, Target],
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    names = list(targets)
    rates = [_rate(targets[n]) for n in names]
    p50s = [median(targets[n].latencies) * 1e3 for n in names]
    colours = ["#4c72b0" if n.startswith("ARTProF") else "#dd8452" for n in names]
    axes[0].barh(names, rates, color=colours)
    axes[0].set_xlabel("requests/s (one keep-alive client)")
    axes[0].set_title("HTTP throughput")
    axes[1].barh(names, p50s, color=colours)
    axes[1].set_xlabel("p50 latency, ms")
    axes[1].set_title("HTTP latency")
    for ax in axes:
        ax.invert_yaxis()
    fig.tight_layout()
    http_png = out / f"{stem}-http.png"
    fig.savefig(http_png, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 5.5))
    for name, points in sorted(series.items()):
        if len(points) < 2 or "subclass" in name or "operator" in name:
            continue
        sizes = sorted(points)
        style = "-" if name.startswith("ARTProF") else "--"
        ax.plot(sizes, [points[s] for s in sizes], style, marker="o", label=name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("objects in the ABox")
    ax.set_ylabel("median ms")
    ax.set_title("Cost against ABox size (in-process)")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    size_png = out / f"{stem}-size.png"
    fig.savefig(size_png, dpi=110)
    plt.close(fig)
    report.plots.extend([http_png.name, size_png.name])


def write_results(report: Report, out: Path, stem: str, load_before: tuple[float, ...]) -> Path:
    load_after = os.getloadavg()
    header = [
        f"# Benchmarks with anchors, {report.started:%Y-%m-%d %H:%M} UTC",
        "",
        f"- machine: {os.cpu_count()} cores, {platform.machine()}, {platform.platform()}",
        f"- load average (1, 5, 15 min): before {_load(load_before)}, after {_load(load_after)}",
        f"- Python {platform.python_version()}; {swipl_version()}",
        "- command: `python bench/bench_anchors.py " + " ".join(sys.argv[1:]) + "`",
        "",
    ]
    body = "\n\n".join(report.sections)
    pictures = "\n".join(f"![{name}]({name})" for name in report.plots)
    path = out / f"{stem}.md"
    path.write_text("\n".join(header) + "\n" + body + "\n\n" + pictures + "\n", encoding="utf-8")
    return path


def _load(values: tuple[float, ...]) -> str:
    return ", ".join(f"{v:.2f}" for v in values)


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--http-rounds", type=int, default=5)
    parser.add_argument("--http-requests", type=int, default=400)
    parser.add_argument(
        "--smoke", action="store_true", help="short run for CI (printed, not asserted)"
    )
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--http-only", action="store_true", help="skip the in-process cases")
    args = parser.parse_args()
    if args.smoke:
        args.sizes, args.repeat, args.http_rounds, args.http_requests = [1_000, 10_000], 3, 2, 100
    if shutil.which("swipl") is None:
        print(
            "swipl not found: install Debian's swi-prolog-nox "
            "(scripts/install_system_packages.sh) to measure the anchors",
            file=sys.stderr,
        )
        return 2
    report = Report(started=dt.datetime.now(dt.UTC))
    load_before = os.getloadavg()
    series = {} if args.http_only else in_process(report, args.sizes, args.repeat)
    targets = http(report, args.http_rounds, args.http_requests)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = f"{report.started:%Y-%m-%d}" + ("-smoke" if args.smoke else "")
    plot(report, args.out, stem, series, targets)
    path = write_results(report, args.out, stem, load_before)
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
