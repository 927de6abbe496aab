"""Static and dynamic procedures as in SWI-Prolog: consulted clauses cannot be changed
by assert/retract; assertz-created and ``:- dynamic`` predicates can."""

from __future__ import annotations

import pytest

from artprof_server.errors import PermissionDenied
from artprof_server.kb import KnowledgeBase
from artprof_server.query import Engine

RULES = """
:- dynamic(seen/1).
seen(start).
shipped(1).
shipped(X) :- X > 10.
"""


@pytest.fixture
def engine() -> Engine:
    fresh = Engine(KnowledgeBase())
    fresh.consult(RULES, "rules/shipped.pl")
    return fresh


@pytest.mark.parametrize(
    "goal",
    [
        "assertz(shipped(2))",
        "asserta(shipped(0))",
        "retract(shipped(1))",
        "retract((shipped(X) :- B))",
        "retract(shipped(99))",  # no clause matches: still an error, as in SWI
        "retractall(shipped(_))",
        "dynamic(shipped/1)",  # another source cannot make it dynamic
        "assertz(atom_length(a, 1))",  # built-ins stay protected
        "retract(append(_, _, _))",  # library predicates too
    ],
)
def test_static_procedures_cannot_be_modified(engine: Engine, goal: str) -> None:
    with pytest.raises(PermissionDenied) as info:
        engine.run(goal)
    # the ISO term, json_prolog-encoded, as every Prolog error's details.error
    formal = info.value.details["error"]["term"][1]["term"]
    assert formal[:3] == ["permission_error", "modify", "static_procedure"], formal
    assert sorted(s["X"] for s in engine.run("member(X, [1, 11, 2]), shipped(X)")) == [1, 11]


def test_dynamic_procedures_can(engine: Engine) -> None:
    engine.run("assertz(seen(a)), retract(seen(start))")
    assert engine.solutions("seen(X)") == [{"X": "a"}]
    engine.run("assertz(made(1)), assertz(made(2)), retract(made(1))")
    assert engine.solutions("made(X)") == [{"X": 2}]
    engine.run("retractall(fresh(_)), assertz(fresh(1))")  # retractall makes it dynamic
    assert engine.run("fresh(1)") == [{}]


def test_the_clauses_stay_after_a_refused_retract(engine: Engine) -> None:
    with pytest.raises(PermissionDenied):
        engine.run("retract(shipped(1)), fail")
    assert len(engine.run("shipped(1)")) == 1
    [shipped] = [p for p in engine.predicates() if p["indicator"] == "shipped/1"]
    assert shipped["clauses"] == 2 and shipped["dynamic"] is False
