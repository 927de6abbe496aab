"""The knowledge base's in-memory triple index, in-process (no HTTP): what reopening a
large store, a detection stream and a million triples cost it.

    python bench/bench_index.py                       # 1M triples, about 8 minutes
    python bench/bench_index.py --triples 200000      # quicker
    python bench/compare_revisions.py main . -- bench_index.py --snapshots /tmp/snaps

1. **Reopen**: a SQLite store holding ``--triples`` triples in one snapshot (IRIs only,
   and unique literals: the two shapes of ``bench_store.py``), opened in a fresh process
   ``--runs`` times: wall and CPU seconds of ``KnowledgeBase(SQLiteStore(path))``.
   ``--snapshots DIR`` keeps the filled files there and reuses them (filling a million
   triples takes a minute or two; a file is named by its store format version, so two
   revisions of different formats each fill their own).
2. **Ingest**: ``Perception.ingest`` of ``bench_events.py``'s stream (100 cups seen
   again per message, so each sighting replaces the last and evicts the oldest one of a
   full history), with the server's GC settings (``main.tune_process``): CPU µs per
   detection, median of ``--rounds`` rounds of 300 messages, and how many objects (that
   the cyclic GC tracks) the stream left behind per 1,000 detections: with histories
   full it should leave none.
3. **Memory**: bytes traced by ``tracemalloc`` per triple held (IRIs-only shape).

Prints ``measure   value`` lines (``compare_revisions.py`` puts two revisions side by
side) and then a table.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _common import print_table

HERE = Path(__file__).resolve().parent
NS = "http://example.org/bench#"

REOPEN = """
import json, sys, time
from pathlib import Path
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.sqlite_log import SQLiteStore
wall, cpu = time.perf_counter(), time.process_time()
kb = KnowledgeBase(SQLiteStore(Path(sys.argv[1])))
print(json.dumps([time.perf_counter() - wall, time.process_time() - cpu, len(kb)]))
kb.store.close()
"""

INGEST = """
import gc, json, statistics, sys, time
sys.path.insert(0, sys.argv[1])
from bench_events import cups, message
from artprof_server.config import Settings
from artprof_server.services import build_services
services = build_services(Settings())
perception = services.perception
gc.collect(); gc.freeze(); gc.set_threshold(50_000, 20, 100)  # as main.tune_process
frames = iter(range(10**9))
def messages(n):
    return [message(cups(100, f), 1_700_000_000 + f * 0.01) for f in (next(frames) for _ in range(n))]
for m in messages(100):
    perception.ingest(m)  # histories full: every sighting now evicts one
gc.collect()
before = len(gc.get_objects())
per_round = []
for _ in range(int(sys.argv[2])):
    batch = messages(300)
    cpu = time.process_time()
    for m in batch:
        perception.ingest(m)
    per_round.append((time.process_time() - cpu) / (300 * 100) * 1e6)
gc.collect()
growth = (len(gc.get_objects()) - before) / (int(sys.argv[2]) * 300 * 100)
print(json.dumps([per_round, growth]))
"""

MEMORY = """
import json, sys, tracemalloc
from rdflib import URIRef
from artprof_server.kb.index import TripleIndex
n = int(sys.argv[1]); ns = sys.argv[2]
nodes = [URIRef(f"{ns}o{i}") for i in range(n // 10)]
props = [URIRef(f"{ns}q{i}") for i in range(10)]
triples = [(nodes[i // 10], props[i % 10], nodes[(i * 7) % len(nodes)]) for i in range(n)]
tracemalloc.start()
index = TripleIndex()
index.add_triples(triples)
print(json.dumps(tracemalloc.get_traced_memory()[0] / n))
"""


def run_json(code: str, *args: str) -> object:
    done = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def filled_snapshot(folder: Path, triples: int, *, literals: bool) -> Path:
    # named by the store's format version: a revision of another format would rewrite
    # (or refuse) the file instead of just opening it
    from artprof_server.kb.log import FORMAT_VERSION

    shape = "literals" if literals else "iris"
    path = folder / f"index-{triples}-{shape}-v{FORMAT_VERSION}.sqlite3"
    if not path.exists():
        sys.path.insert(0, str(HERE))
        from bench_store import fill_snapshot

        from artprof_server.kb import KnowledgeBase
        from artprof_server.kb.sqlite_log import SQLiteStore

        partial = path.with_suffix(".filling")
        for leftover in folder.glob(partial.name + "*"):
            leftover.unlink()
        kb = KnowledgeBase(SQLiteStore(partial))
        fill_snapshot(kb, triples, literals=literals)
        kb.store.close()
        for suffix in ("-wal", "-shm", ".lock"):
            Path(str(partial) + suffix).unlink(missing_ok=True)
        partial.rename(path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--triples", type=int, default=1_000_000)
    parser.add_argument("--runs", type=int, default=2, help="reopenings per shape")
    parser.add_argument("--rounds", type=int, default=5, help="ingest rounds")
    parser.add_argument("--snapshots", type=Path, help="keep and reuse filled stores here")
    parser.add_argument("--parts", nargs="+", choices=["reopen", "ingest", "memory"], default=None)
    args = parser.parse_args()
    parts = args.parts or ["reopen", "ingest", "memory"]
    rows: list[list[object]] = []
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.snapshots or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        if "reopen" in parts:
            for literals in (False, True):
                shape = "unique literals" if literals else "IRIs only"
                path = filled_snapshot(folder, args.triples, literals=literals)
                runs = [run_json(REOPEN, str(path)) for _ in range(args.runs)]
                wall = statistics.median(r[0] for r in runs)  # type: ignore[index]
                cpu = statistics.median(r[1] for r in runs)  # type: ignore[index]
                print(f"reopen {shape} wall s   {wall:.2f}")
                print(f"reopen {shape} CPU s   {cpu:.2f}")
                # one number per cell, so that compare_revisions.py takes medians of them
                rows.append([f"reopen {args.triples:,} triples, {shape}, wall", f"{wall:.2f} s"])
                rows.append([f"reopen {args.triples:,} triples, {shape}, CPU", f"{cpu:.2f} s"])
    if "ingest" in parts:
        per_round, objects = run_json(INGEST, str(HERE), str(args.rounds))
        value = statistics.median(per_round)  # type: ignore[arg-type]
        print(f"ingest CPU µs per detection   {value:.0f}")
        rows.append(["ingest, CPU per detection (median of rounds)", f"{value:.0f} µs"])
        print(f"ingest objects kept per 1,000 detections   {objects * 1000:.0f}")
        rows.append(["ingest, objects still held per 1,000 detections", f"{objects * 1000:.0f}"])
    if "memory" in parts:
        per_triple = run_json(MEMORY, str(args.triples), NS)
        print(f"index bytes per triple   {per_triple:.0f}")
        rows.append(["index memory per triple (IRIs only)", f"{per_triple:.0f} B"])
    print_table("Triple index", ["measure", "value"], rows)


if __name__ == "__main__":
    main()
