"""must_be/2 and is_of_type/2 (artprof_server.query.library.types). corpus/must_be.txt
compares 112 goals with SWI-Prolog itself; these are the cases it cannot hold: cyclic
terms, and a rule file that checks its arguments."""

from __future__ import annotations

import pytest
from query_support import ask

from artprof_server.errors import InstantiationError, QueryError, QueryTypeError
from artprof_server.query import Engine


def test_cyclic_terms_end(engine: Engine) -> None:
    # (collected with findall/3: an answer cannot hold a cyclic term)
    def first(goal: str) -> object:
        return ask(engine, f"findall(R, ({goal}), [R])")[0]["R"]

    assert first("L = [a|L], (is_of_type(list, L) -> R = yes ; R = no)") == "no"
    assert first(
        "L = [a|L], catch(must_be(list(atom), L), error(E, _), true), functor(E, R, _)"
    ) == ("type_error")
    assert first("X = f(X), catch(must_be(acyclic, X), error(E, _), true), functor(E, R, _)") == (
        "domain_error"
    )
    assert first("X = f(X), (is_of_type(cyclic, X) -> R = yes ; R = no)") == "yes"


def test_a_rule_checks_its_arguments(engine: Engine) -> None:
    engine.consult(
        "grasp_width(Object, Width) :- must_be(atom, Object), must_be(between(0.0, 0.2), Width).\n",
        "rules.pl",
    )
    assert ask(engine, "grasp_width(cup, 0.08)") == [{}]
    with pytest.raises(QueryTypeError) as raised:
        ask(engine, "grasp_width(cup, 0.5)")
    assert "between" in str(raised.value)
    with pytest.raises(InstantiationError):
        ask(engine, "grasp_width(O, 0.1)")


def test_an_unknown_type_is_named(engine: Engine) -> None:
    with pytest.raises(QueryError, match="Unknown type: colour"):
        ask(engine, "must_be(list(colour), [red])")
    assert ask(engine, "is_of_type(colour, red)") == []
