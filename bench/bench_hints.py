"""What the "did you mean" hints cost (issue 12 item 4), in-process over the shipped
ontology: the IRI check every query pays, a warning's suggestions, an unknown
predicate's suggestions, beside the query they are added to.

    python bench/bench_hints.py [--repeat N]
"""

from __future__ import annotations

import argparse
import contextlib

from _common import median, print_table, time_calls

from artprof_server.config import Settings
from artprof_server.errors import UnknownPredicate
from artprof_server.query import hints
from artprof_server.services import build_services


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2000)
    args = parser.parse_args(argv)
    services = build_services(Settings())
    queries, engine = services.queries, services.queries.engine
    kb = engine.kb

    def us(fn: object) -> float:
        return median(time_calls(fn, repeat=args.repeat)) * 1e6  # type: ignore[arg-type]

    known, _ = engine.parse("rdfs_individual_of(X, artprof:'Fruit')")
    missing, _ = engine.parse("rdfs_individual_of(X, artprof:'Aple')")

    def unknown_predicate() -> None:
        with contextlib.suppress(UnknownPredicate):
            engine.query("rdfs_subclas_of(X, artprof:'Fruit')")

    rows = [
        [
            "POST /query's work: rdfs_individual_of(X, artprof:'Fruit')",
            us(lambda: queries.run("rdfs_individual_of(X, artprof:'Fruit')")),
        ],
        [
            "  of which the IRI check (1 IRI, mentioned)",
            us(lambda: hints.iri_warnings(known, kb, kb.prefixes)),
        ],
        [
            "a warning with suggestions (artprof:Aple)",
            us(lambda: hints.iri_warnings(missing, kb, kb.prefixes)),
        ],
        ["an unknown predicate with suggestions", us(unknown_predicate)],
    ]
    print_table(f"Hints over {len(kb)} triples (median µs)", ["what", "µs"], rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
