"""Run one benchmark at two git revisions, interleaved, and print both side by side.

    python bench/compare_revisions.py BEFORE AFTER [--rounds 3] -- bench_core.py --sizes 10000

``BEFORE`` and ``AFTER`` are git revisions (``.`` is the working tree as it is). Each
revision other than ``.`` is checked out in a temporary ``git worktree``; the benchmark
runs with that checkout's ``typecheck/`` folder first on ``PYTHONPATH`` (its links give the
import names, ``artprof_server`` → ``server/`` and so on), so both revisions run in this
interpreter with the same installed dependencies, and a server process a benchmark starts
inherits the same path. Rounds alternate their order (before, after; after, before; ...)
so the machine's drift falls on both; every numeric cell of every table the benchmark prints is the median
over the rounds, shown as ``before → after (after/before)`` (a benchmark that prints
``measure    value`` lines instead of tables gets one table of them). Revisions older than the
``typecheck/`` folder cannot be compared this way (it says so).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
# a cell such as "1,234", "2.59", "1.19×", "**0.91×**", "465 req/s"
NUMBER = re.compile(r"^\**\s*(-?[\d,]*\.?\d+)\s*(×|x|%|ms|µs|s|req/s|det/s)?\s*\**$")

KEY_VALUE = re.compile(r"^(\S.*?)\s{2,}(-?[\d,]*\.?\d+)\s*$")
LISTED = "figures listed one per line"

Table = dict[tuple[str, str], list[str]]  # (row label, column) -> cells over rounds


@contextmanager
def checkout(revision: str, parent: Path) -> Iterator[Path]:
    if revision == ".":
        yield REPO
        return
    target = parent / re.sub(r"[^\w.-]", "_", revision)
    subprocess.run(
        ["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(target), revision],
        check=True,
    )
    try:
        if not (target / "typecheck").is_dir():
            raise SystemExit(f"{revision} has no typecheck/ folder: compare newer revisions")
        yield target
    finally:
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "remove", "--force", str(target)], check=False
        )


def environment(tree: Path, bench: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(tree / "typecheck"), str(bench)]
        + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    # the path must win over the installed (editable) packages, or both runs are one tree
    probe = "import artprof_server, artprof_bridge; print(artprof_server.__file__)"
    where = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
    ).stdout.strip()
    if not Path(where).is_relative_to(tree / "typecheck"):
        raise SystemExit(f"artprof_server resolves to {where}, not to {tree}")
    return env


def run_once(tree: Path, bench: Path, script: str, args: list[str]) -> str:
    env = environment(tree, bench)
    done = subprocess.run(
        [sys.executable, str(bench / script), *args],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"{script} failed in {tree} ({done.returncode}):\n{done.stderr[-3000:]}")
    return done.stdout


def parse_tables(output: str) -> dict[str, tuple[list[str], Table]]:
    """The ``## title`` markdown tables of a benchmark's output."""
    tables: dict[str, tuple[list[str], Table]] = {}
    title = ""
    header: list[str] | None = None
    for line in output.splitlines():
        if line.startswith("## "):
            title, header = line[3:].strip(), None
            continue
        if not line.startswith("|"):
            header = None  # a table ends at its first other line
            # a "measure ....   1,234" line (benchmarks that print a list, not a table)
            if pair := KEY_VALUE.match(line):
                listed = tables.setdefault(LISTED, (["measure", "value"], {}))[1]
                listed.setdefault((pair.group(1).strip(), "value"), []).append(pair.group(2))
            continue
        if set(line) <= {"|", "-", " ", ":"}:
            continue  # the separator under the header
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
            tables.setdefault(title, (header, {}))
            continue
        table = tables[title][1]
        for column, cell in zip(header[1:], cells[1:], strict=False):
            table.setdefault((cells[0], column), []).append(cell)
    return tables


def number(cell: str) -> float | None:
    match = NUMBER.match(cell.replace("\u202f", ""))
    return float(match.group(1).replace(",", "")) if match else None


def combined(cells: list[str]) -> str:
    values = [v for v in map(number, cells) if v is not None]
    if len(values) != len(cells) or not values:
        return cells[-1] if cells else ""
    return f"{statistics.median(values):.4g}"


def side_by_side(before: str, after: str) -> str:
    a, b = number(before), number(after)
    if a is None or b is None:
        return before if before == after else f"{before} / {after}"
    ratio = f" ({b / a:.2f}×)" if a else ""
    return f"{before} → {after}{ratio}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--same-script",
        action="store_true",
        help="run AFTER's benchmark code against both revisions (when BEFORE's is broken "
        "or measures differently; the benchmark must then use only what both have)",
    )
    argv = sys.argv[1:]
    split = argv.index("--") if "--" in argv else len(argv)
    options = parser.parse_args(argv[:split])
    command = argv[split + 1 :]
    if not command:
        parser.error("name the benchmark after --, e.g. -- bench_core.py --sizes 10000")
    script, args = command[0], command[1:]
    outputs: dict[str, list[str]] = {options.before: [], options.after: []}
    parent = Path(tempfile.mkdtemp(prefix="artprof-compare-"))
    try:
        with (
            checkout(options.before, parent) as before_tree,
            checkout(options.after, parent) as after_tree,
        ):
            trees = {options.before: before_tree, options.after: after_tree}
            for round_number in range(options.rounds):
                # before first in even rounds, after first in odd ones: a machine that
                # drifts within a round, or favours the first or the second run, weighs
                # on both revisions alike
                order = list(trees.items())
                for revision, tree in order if round_number % 2 == 0 else order[::-1]:
                    print(f"round {round_number + 1}: {revision}", file=sys.stderr)
                    bench = (after_tree if options.same_script else tree) / "bench"
                    outputs[revision].append(run_once(tree, bench, script, args))
    finally:
        shutil.rmtree(parent, ignore_errors=True)
    merged = {}
    for revision, runs in outputs.items():
        tables: dict[str, tuple[list[str], Table]] = {}
        for output in runs:
            for title, (header, table) in parse_tables(output).items():
                into = tables.setdefault(title, (header, {}))[1]
                for key, cells in table.items():
                    into.setdefault(key, []).extend(cells)
        merged[revision] = tables
    print(
        f"# {script} {' '.join(args)}: {options.before} → {options.after}, "
        f"medians of {options.rounds} interleaved rounds"
    )
    for title, (header, after_table) in merged[options.after].items():
        before_table = merged[options.before].get(title, (header, {}))[1]
        print(f"\n## {title}\n")
        print("| " + " | ".join(header) + " |")
        print("|" + "|".join("---" for _ in header) + "|")
        labels = list(dict.fromkeys(label for label, _ in after_table))
        for label in labels:
            row = [label]
            for column in header[1:]:
                after = combined(after_table.get((label, column), []))
                before = combined(before_table.get((label, column), []))
                row.append(side_by_side(before, after) if before else after)
            print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
