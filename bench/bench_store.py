"""Durable stores (issue 14): write throughput, replica convergence, reopen time.

    python bench/bench_store.py                 # everything (a few minutes)
    python bench/bench_store.py --triples 200000 --writes 1000

PostgreSQL runs as a throwaway cluster started here (Debian's ``postgresql``, fsync on,
as the tests start it) on 127.0.0.1; the SQLite store uses ``synchronous=FULL``.

* **write throughput**: batches of 100 new ABox triples through
  ``KnowledgeBase.apply`` on each store, in-process (batches/s, median of runs);
* **replica convergence**: on replica A, 1, 8 and 16 concurrent writers (a fleet's
  clients) write one-triple batches, together paced at a target rate (500/s); replica
  B (another store in the same process, following through LISTEN/NOTIFY) records when
  it has applied each; p50/p99 of acknowledgement → applied, the rate achieved and the
  batches per commit (group commit);
* **reopen**: an SQLite (and PostgreSQL) store holding N triples in a snapshot, time to
  open it again (load + index), median of runs;
* **kills**: a writer process SIGKILLed at a random moment, again and again, on each
  store; every batch it acknowledged (printed after ``apply`` returned) must be there
  after the reopen, whole (4 triples each), and nothing half-applied.
"""

from __future__ import annotations

import argparse
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _common import percentile, print_table
from postgres_support import PostgresCluster, postgres_bindir
from rdflib import Literal, URIRef

from artprof_server.kb import Batch, KnowledgeBase
from artprof_server.kb.postgres_log import PostgresStore
from artprof_server.kb.sqlite_log import SQLiteStore

NS = "http://example.org/bench#"
P = URIRef(NS + "p")


def batches(count: int, size: int, offset: int = 0) -> list[Batch]:
    return [
        Batch(
            graph="abox",
            additions=[(URIRef(f"{NS}s{offset + n}_{k}"), P, Literal(k)) for k in range(size)],
        )
        for n in range(count)
    ]


def throughput(kb: KnowledgeBase, count: int, runs: int) -> float:
    """Median batches/s of ``runs`` runs of ``count`` 100-triple batches."""
    rates = []
    for run in range(runs):
        todo = batches(count, 100, offset=run * count)
        start = time.perf_counter()
        for batch in todo:
            kb.apply(batch)
        rates.append(count / (time.perf_counter() - start))
    return statistics.median(rates)


def convergence(
    url: str, writes: int, rate: float, writers: int
) -> tuple[list[float], float, float]:
    """Seconds from A's acknowledgement to B having applied, for each write; the rate
    achieved; and the mean number of batches per commit on A (group commit).

    ``writers`` threads on A (the clients of a fleet: robots, perception, planners) each
    write one-triple batches on their own schedule, together paced at ``rate``; B is
    another replica in the same process, following through LISTEN/NOTIFY."""
    a = KnowledgeBase(PostgresStore(url, replica="bench-a"))
    b = KnowledgeBase(PostgresStore(url, replica="bench-b", poll_interval=0.5))
    acknowledged: dict[int, float] = {}
    applied: dict[int, float] = {}

    def arrived(batch: Batch) -> None:  # on B, under its write lock, as each row lands
        now = time.perf_counter()
        for _, (s, _, _) in batch.graph_additions:
            name = str(s)
            if name.startswith(f"{NS}c"):
                applied[int(name[len(NS) + 1 :])] = now

    b.add_batch_hook(arrived)
    period = writers / rate
    start = time.perf_counter() + 0.1

    def writer(first: int) -> None:
        for k, n in enumerate(range(first, writes, writers)):
            pause = start + k * period + first / rate - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
            a.add([(URIRef(f"{NS}c{n}"), P, Literal(n))])
            acknowledged[n] = time.perf_counter()

    groups_before = a._group_commit.groups
    batches_before = a._group_commit.grouped_batches
    threads = [threading.Thread(target=writer, args=(w,)) for w in range(writers)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    achieved = writes / (time.perf_counter() - start)
    groups = a._group_commit.groups - groups_before
    per_commit = (a._group_commit.grouped_batches - batches_before) / max(1, groups)
    deadline = time.monotonic() + 30
    while len(applied) < writes and time.monotonic() < deadline:
        time.sleep(0.01)
    delays = [applied[n] - t for n, t in acknowledged.items() if n in applied]
    missing = len(acknowledged) - len(delays)
    if missing:
        print(f"warning: {missing} writes never reached B", file=sys.stderr)
    a.store.close()
    b.store.close()
    return delays, achieved, per_commit


def fill_snapshot(kb: KnowledgeBase, triples: int, *, literals: bool) -> None:
    """``triples`` ABox triples in one snapshot: each a unique literal (``literals``,
    the worst case: every literal is parsed), or links between 100,000 individuals."""
    per_batch = 10_000
    for start in range(0, triples, per_batch):
        numbers = range(start, min(triples, start + per_batch))
        if literals:
            additions = [
                (URIRef(f"{NS}o{n // 10}"), URIRef(f"{NS}q{n % 10}"), Literal(n)) for n in numbers
            ]
        else:
            additions = [
                (URIRef(f"{NS}o{n // 10}"), URIRef(f"{NS}q{n % 10}"), URIRef(f"{NS}o{n % 100_000}"))
                for n in numbers
            ]
        kb.apply(Batch(graph="abox", additions=additions))
    kb.store.compact()


def reopen_times(open_kb, runs: int) -> tuple[list[float], list[float]]:  # type: ignore[no-untyped-def]
    """Wall and CPU seconds of each reopening (CPU: the machine is shared)."""
    walls, cpus = [], []
    for _ in range(runs):
        wall, cpu = time.perf_counter(), time.process_time()
        kb = open_kb()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
        count = len(kb)
        kb.store.close()
    print(f"  reopened {count} triples", file=sys.stderr)
    return walls, cpus


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--batches", type=int, default=200, help="100-triple batches per run")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--writes", type=int, default=2000, help="writes for convergence")
    parser.add_argument("--rate", type=float, default=500.0, help="target writes/s")
    parser.add_argument(
        "--writers",
        type=int,
        nargs="+",
        default=[1, 8, 16],
        help="concurrent writers on replica A (one row of the convergence table each)",
    )
    parser.add_argument("--triples", type=int, default=1_000_000, help="triples to reopen")
    parser.add_argument(
        "--parts",
        nargs="+",
        choices=["throughput", "convergence", "reopen", "kills"],
        default=["throughput", "convergence", "reopen", "kills"],
    )
    parser.add_argument("--kills", type=int, default=5, help="SIGKILLs per store")
    args = parser.parse_args(argv)
    bindir = postgres_bindir()
    if bindir is None:
        print("PostgreSQL is not installed (Debian package postgresql)", file=sys.stderr)
        return 1
    cluster = PostgresCluster(bindir, durable=True)
    folder = Path(tempfile.mkdtemp(prefix="artprof-bench-store-"))
    try:
        if "throughput" in args.parts:
            write_throughput(folder, cluster, args)
        if "convergence" in args.parts:
            rows = []
            for writers in args.writers:
                delays, achieved, per_commit = convergence(
                    cluster.create_database(), args.writes, args.rate, writers
                )
                ms = [d * 1000 for d in delays]
                rows.append(
                    [
                        writers,
                        args.rate,
                        achieved,
                        per_commit,
                        percentile(ms, 50),
                        percentile(ms, 99),
                        max(ms),
                    ]
                )
            print_table(
                f"Replica convergence, {args.writes} one-triple writes on A, B following",
                [
                    "writers on A",
                    "target writes/s",
                    "achieved writes/s",
                    "batches per commit",
                    "p50 ms",
                    "p99 ms",
                    "max ms",
                ],
                rows,
            )
        if "reopen" in args.parts:
            reopen(folder, cluster, args)
        if "kills" in args.parts:
            kills(folder, cluster, args)
    finally:
        cluster.stop()
        import shutil

        shutil.rmtree(folder, ignore_errors=True)
    return 0


def write_throughput(folder: Path, cluster: PostgresCluster, args: argparse.Namespace) -> None:
    sqlite_kb = KnowledgeBase(SQLiteStore(folder / "w.sqlite3"))
    sqlite_rate = throughput(sqlite_kb, args.batches, args.runs)
    sqlite_kb.store.close()
    pg_kb = KnowledgeBase(PostgresStore(cluster.create_database(), replica="bench"))
    pg_rate = throughput(pg_kb, args.batches, args.runs)
    pg_kb.store.close()
    print_table(
        "Write throughput, batches of 100 new triples (median of runs)",
        ["store", "batches/s", "triples/s", "vs SQLite"],
        [
            ["sqlite (synchronous=FULL)", sqlite_rate, sqlite_rate * 100, "1.00×"],
            ["postgres (fsync on)", pg_rate, pg_rate * 100, f"{pg_rate / sqlite_rate:.2f}×"],
        ],
    )


def reopen(folder: Path, cluster: PostgresCluster, args: argparse.Namespace) -> None:
    rows = []
    for literals in (False, True):
        shape = "unique literals" if literals else "IRIs only"
        path = folder / f"big-{literals}.sqlite3"
        kb = KnowledgeBase(SQLiteStore(path))
        fill_snapshot(kb, args.triples, literals=literals)
        kb.store.close()
        walls, cpus = reopen_times(lambda path=path: KnowledgeBase(SQLiteStore(path)), args.runs)
        rows.append(
            ["sqlite", shape, args.triples, statistics.median(walls), statistics.median(cpus)]
        )
        path.unlink()
    url = cluster.create_database()
    kb = KnowledgeBase(PostgresStore(url, replica="fill"))
    fill_snapshot(kb, args.triples, literals=True)
    kb.store.close()
    walls, cpus = reopen_times(lambda: KnowledgeBase(PostgresStore(url, replica="r")), args.runs)
    rows.append(
        [
            "postgres",
            "unique literals",
            args.triples,
            statistics.median(walls),
            statistics.median(cpus),
        ]
    )
    print_table(
        "Reopen a store (snapshot load + indexes)",
        ["store", "objects", "triples", "median wall s", "median CPU s"],
        rows,
    )


KILLED_WRITER = """
import sys
from rdflib import Literal, URIRef
from artprof_server.kb import KnowledgeBase, open_store
from artprof_server.config import Settings
store, where, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
target = {"store_url": where} if store == "postgres" else {"store_path": where}
settings = Settings(store=store, ontology=[], **target)
kb = KnowledgeBase(open_store(store, settings))
while True:
    kb.add([(URIRef(f"{NS}k{n}"), URIRef(f"{NS}part{k}"), Literal(n)) for k in range(4)])
    print(n, flush=True)  # acknowledged: apply returned
    n += 1
""".replace("{NS}", NS)


def kills(folder: Path, cluster: PostgresCluster, args: argparse.Namespace) -> None:
    from artprof_server.config import Settings
    from artprof_server.kb import open_store

    rows = []
    for name, where in (
        ("sqlite", str(folder / "kills.sqlite3")),
        ("postgres", cluster.create_database()),
    ):
        target = {"store_url": where} if name == "postgres" else {"store_path": where}
        settings = Settings(store=name, ontology=[], **target)
        acknowledged: list[int] = []
        for _ in range(args.kills):
            first = acknowledged[-1] + 1 if acknowledged else 0
            writer = subprocess.Popen(
                [sys.executable, "-c", KILLED_WRITER, name, where, str(first)],
                stdout=subprocess.PIPE,
                text=True,
            )
            deadline = time.monotonic() + random.uniform(1.0, 3.0)
            assert writer.stdout is not None
            for line in writer.stdout:
                acknowledged.append(int(line))
                if time.monotonic() > deadline:
                    break
            writer.send_signal(signal.SIGKILL)
            writer.wait()
            # what it printed before the signal was also acknowledged
            acknowledged += [int(line) for line in writer.stdout.read().split()]
        kb = KnowledgeBase(open_store(settings.store, settings))
        parts: dict[int, int] = {}
        for _, _, o in kb.triples(None, None, None):
            if isinstance(o, Literal) and isinstance(o.value, int):
                parts[o.value] = parts.get(o.value, 0) + 1
        kb.store.close()
        lost = sorted(set(acknowledged) - set(parts))
        half = sorted(n for n, count in parts.items() if count != 4)
        rows.append([name, args.kills, len(acknowledged), len(lost), len(half)])
    print_table(
        "SIGKILL of a writer at random moments (batches of 4 triples)",
        ["store", "kills", "acknowledged batches", "lost", "half-applied"],
        rows,
    )


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
