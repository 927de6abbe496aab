"""The built-in status table of docs/prolog.md, from the differential harness.

    .venv/bin/python tests/server/query/swi/status_table.py > /tmp/table.md

Runs corpus and held-out goals in SWI-Prolog and in the engine (as the test does) and
prints, for every built-in (library families, the machine's control constructs, the
Prolog-defined prelude), how many of the goals that name it agree: a goal names a
built-in when its text calls the name (``name(``, a bare name for arity 0, an infix
operator by its symbol). Arities share a name's count.
"""

from __future__ import annotations

import re
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from harness import HERE, engine_for_corpus, load_corpus, run_engine, run_swi

from artprof_server.query.compile import clause_parts
from artprof_server.query.library import PRELUDE
from artprof_server.query.library.registry import STANDARD
from artprof_server.query.machine import CONTROL_TABLE
from artprof_server.query.parser import parse_program
from artprof_server.query.terms import Struct

_WORD = re.compile(r"^[a-z][A-Za-z0-9_]*$")


def _names_it(text: str, name: str, arity: int) -> bool:
    if _WORD.match(name):
        if arity == 0:
            bare = rf"(?<![A-Za-z0-9_']){re.escape(name)}(?![A-Za-z0-9_(])"
            return re.search(bare, text) is not None
        return re.search(rf"(?<![A-Za-z0-9_']){re.escape(name)}\(", text) is not None
    symbols = "+-*/\\^<>=~:.?@#&$|"
    pattern = rf"(?<![{re.escape(symbols)}]){re.escape(name)}(?![{re.escape(symbols)}])"
    return re.search(pattern, text) is not None


def builtins() -> list[tuple[str, int, str]]:
    found: dict[tuple[str, int], str] = {}
    for (name, arity), definition in STANDARD.items():
        if not name.startswith("$"):  # the prelude's helpers written in Python
            found[(name, arity)] = definition.fn.__module__.rsplit(".", 1)[-1]
    for name, arity, _ in CONTROL_TABLE:
        found.setdefault((name, arity), "control (machine)")
    for parsed in parse_program(PRELUDE):
        head, _ = clause_parts(parsed.term)
        if type(head) is Struct and head.name == ":-":
            continue  # a directive
        if head.name.startswith("$"):
            continue  # the prelude's own helpers
        key = (head.name, len(head.args) if type(head) is Struct else 0)
        found.setdefault(key, "prelude (Prolog)")
    order = {"control (machine)": 1, "prelude (Prolog)": 1}
    return sorted(
        ((n, a, f) for (n, a), f in found.items()),
        key=lambda x: (order.get(x[2], 0), x[2] if x[2] not in order else "", x[0], x[1]),
    )


def main() -> int:
    swipl = shutil.which("swipl")
    if swipl is None:
        print("swipl not found (Debian swi-prolog-nox)", file=sys.stderr)
        return 2
    goals = load_corpus(HERE / "corpus") + load_corpus(HERE / "heldout")
    with tempfile.TemporaryDirectory() as work:
        swi = run_swi(swipl, goals, Path(work))
    engine = run_engine(engine_for_corpus(), goals)
    agree = [s == e for s, e in zip(swi, engine, strict=True)]
    print("| built-in | family (module of `server/query/library/`) | status against SWI-Prolog |")
    print("|---|---|---|")
    for name, arity, family in builtins():
        hits = [ok for g, ok in zip(goals, agree, strict=True) if _names_it(g.text, name, arity)]
        status = f"{sum(hits)}/{len(hits)} goals agree" if hits else "not in the corpus"
        print(f"| `{name}/{arity}` | {family} | {status} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
