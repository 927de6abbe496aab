"""The query engine's hot functions one by one (issue 17 item 7: typing them must not slow
them): resolve, the standard order, arithmetic, JSON encoding, writing, building a parsed
term, unification.

    python bench/bench_query_paths.py              # best-of-25 ms per case, this machine
    valgrind --tool=callgrind python bench/bench_query_paths.py --iterations 3

On a loaded machine wall-clock figures move by 2-3x between runs; instruction counts do
not. With ``--iterations N`` each case runs N times inside its own C-level builtin (any,
all, sum, ...), so callgrind's inclusive count of that builtin is the case's cost: run
once with N and once with 0 and subtract (``callgrind_annotate --inclusive=yes``). Compare
two revisions with ``PYTHONPATH=<checkout>/typecheck`` (see compare_revisions.py).
"""

from __future__ import annotations

import argparse
import collections
import functools
import timeit
from collections.abc import Callable

from artprof_server.query.arith import evaluate
from artprof_server.query.encoding import encode_term
from artprof_server.query.machine import Machine
from artprof_server.query.order import sort_key
from artprof_server.query.parser import parse_term
from artprof_server.query.terms import Atom, Struct, Term, Var, make_list, resolve
from artprof_server.query.writer import term_to_text

ATOMS = [Atom(f"a{i}") for i in range(1000)]
ATOM_LIST = make_list(ATOMS)
MIXED: list[Term] = [
    Struct("f", (Atom(f"x{i % 50}"), i)) if i % 3 == 0 else (i if i % 3 == 1 else Atom(f"b{i}"))
    for i in range(2000)
]
EXPRESSION = Struct("+", (Struct("*", (3, 7)), Struct("-", (10, 2.5))))
STRUCTS = [
    Struct("g", (Atom("a"), Struct("h", (i, Atom("b"))), make_list([1, 2, 3]))) for i in range(200)
]
LIST_TEXT = "[" + ", ".join(f"f(a{i}, {i}, [x, y])" for i in range(100)) + "]"


class _UnifyHost:
    """What Machine.unify reads of its machine: no choicepoints, so nothing is trailed."""

    trail: list[Var] = []  # noqa: RUF012 - read only
    cps: list[object] = []  # noqa: RUF012 - read only

    def check_limits(self) -> None:
        pass


def _unify_lists() -> None:
    a = make_list([Struct("p", (Atom(f"k{i}"), i, Var())) for i in range(300)])
    b = make_list([Struct("p", (Atom(f"k{i}"), i, Atom("z"))) for i in range(300)])
    Machine.unify(_UnifyHost(), a, b)  # type: ignore[arg-type]  # duck-typed host


CASES: dict[str, Callable[[], object]] = {
    "resolve a 1000-atom list": lambda: resolve(ATOM_LIST),
    "resolve 1000 atoms one by one": lambda: [resolve(a) for a in ATOMS],
    "sort 2000 mixed terms (compare/3)": lambda: sorted(MIXED, key=sort_key),
    "evaluate (3*7)+(10-2.5) x 1000": lambda: [evaluate(EXPRESSION) for _ in range(1000)],
    "encode 200 compounds (JSON)": lambda: [encode_term(t) for t in STRUCTS],
    "write 200 compounds (text)": lambda: [term_to_text(t) for t in STRUCTS],
    "build a parsed 100-item list (tree cached)": lambda: parse_term(LIST_TEXT),
    "unify two 300-cell lists (built each time)": _unify_lists,
}

# One distinct C builtin per case, in CASES' order (for callgrind's inclusive counts).
_WRAPPERS: list[Callable[[Callable[[], object], int], object]] = [
    lambda f, n: any(f() and False for _ in range(n)),
    lambda f, n: all(f() or True for _ in range(n)),
    lambda f, n: sum(0 for _ in range(n) if f() is None),
    lambda f, n: min((0 for _ in range(n) if f() is not None), default=0),
    lambda f, n: max((0 for _ in range(n) if f() is not None), default=0),
    lambda f, n: functools.reduce(lambda acc, _: f() and acc, range(n), 0),
    lambda f, n: collections.deque((f() for _ in range(n)), maxlen=0),
    lambda f, n: dict.fromkeys(id(f()) for _ in range(n)),
]
WRAPPER_NAMES = ["builtin_any", "builtin_all", "builtin_sum", "builtin_min", "builtin_max",
                 "functools_reduce", "deque_init", "dict_fromkeys"]  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=None, help="callgrind mode")
    args = parser.parse_args()
    for fn in CASES.values():
        fn()  # warm: caches and the interpreter's specialisation
    if args.iterations is not None:
        for (label, fn), wrap, name in zip(CASES.items(), _WRAPPERS, WRAPPER_NAMES, strict=True):
            wrap(fn, args.iterations)
            print(f"{name}: {label}")
        return
    print("| case | best ms |\n|---|---:|")
    for label, fn in CASES.items():
        best = min(timeit.repeat(fn, number=20, repeat=25)) / 20 * 1e3
        print(f"| {label} | {best:.3f} |")


if __name__ == "__main__":
    main()
