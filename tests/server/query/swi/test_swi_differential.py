"""The engine against SWI-Prolog (issue 12): the same goals, solutions in order, errors
by their ISO error term.

``corpus/`` is the project's corpus (by built-in family and error class; ``mixed.txt``
is the first held-out set, used while fixing and so no longer held out); ``heldout/`` is
the second held-out set, written after the fixes and committed before it was run (see
docs/prolog.md for which set gave which figure). Both run in one ``swipl`` process. The
floors below are the figures reached; a change that makes the engine disagree more fails
here, and the report names every disagreement.
"""

from __future__ import annotations

import pytest
from harness import HERE, Comparison, engine_for_corpus, load_corpus, run_engine, run_swi
from system_requirements import require_program

# reached: corpus 97.5 % (1,946 goals), held-out 97.2 % (540 goals, its one run); a few
# goals run near the 2 s limit and come out differently on a loaded machine, hence the
# margin
CORPUS_FLOOR = 0.94
HELDOUT_FLOOR = 0.955


@pytest.fixture(scope="module")
def comparisons(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Comparison]:
    swipl = require_program("swipl", "swi-prolog-nox")
    corpus = load_corpus(HERE / "corpus")
    heldout = load_corpus(HERE / "heldout")
    goals = corpus + heldout
    swi = run_swi(swipl, goals, tmp_path_factory.mktemp("swi"))
    engine = run_engine(engine_for_corpus(), goals)
    n = len(corpus)
    return {
        "corpus": Comparison(corpus, swi[:n], engine[:n]),
        "heldout": Comparison(heldout, swi[n:], engine[n:]),
    }


def test_corpus_has_at_least_600_goals() -> None:
    assert len(load_corpus(HERE / "corpus")) >= 600


def test_corpus_agreement(comparisons: dict[str, Comparison]) -> None:
    comparison = comparisons["corpus"]
    report = comparison.report("corpus")
    print(report)
    assert comparison.agreement >= CORPUS_FLOOR, report


def test_heldout_agreement(comparisons: dict[str, Comparison]) -> None:
    comparison = comparisons["heldout"]
    report = comparison.report("held-out")
    print(report)
    assert comparison.agreement >= HELDOUT_FLOOR, report


def test_no_goal_gives_an_internal_error(comparisons: dict[str, Comparison]) -> None:
    # an internal error (a bug in a built-in) would be a 500 over HTTP
    internal = [
        (goal.text, outcome)
        for comparison in comparisons.values()
        for goal, outcome in zip(comparison.goals, comparison.engine, strict=True)
        if "system_error" in str(outcome) or "crash" in outcome
    ]
    assert not internal, internal
