from __future__ import annotations

import json

from query_support import one

from artprof_server.query import Atom, Engine, Struct, Var, encode_solution, encode_term, make_list


def test_encode_each_kind() -> None:
    assert encode_term(Atom("foo")) == "foo"
    assert (
        encode_term(Atom("http://artprof.org/ontology#Apple"))
        == "http://artprof.org/ontology#Apple"
    )
    assert encode_term(3) == 3
    assert encode_term(2.5) == 2.5
    assert encode_term("text") == "text"
    assert encode_term(make_list([1, Atom("a")])) == [1, "a"]
    assert encode_term(Atom("[]")) == []
    assert encode_term(Struct("f", (Atom("a"), 1))) == {"term": ["f", "a", 1]}
    assert encode_term(Struct("literal", (Struct("type", (Atom("t"), 1.0)),))) == {
        "term": ["literal", {"term": ["type", "t", 1.0]}]
    }
    assert encode_term(float("inf")) == "inf"
    v = Var()
    assert encode_term(v).startswith("_G")
    partial = encode_term(make_list([1], v))
    assert partial["term"][0] == "."


def test_bound_variables_are_followed() -> None:
    v = Var()
    v.ref = Atom("x")
    assert encode_solution({"X": v, "Y": Struct("g", (v,))}) == {
        "X": "x",
        "Y": {"term": ["g", "x"]},
    }


def test_shared_unbound_variables_share_a_name(engine: Engine) -> None:
    found = one(engine, "X = f(A, A, B)")
    args = found["X"]["term"][1:]
    assert args[0] == args[1] != args[2]
    assert found["A"] == args[0]
    json.dumps(found)


def test_solutions_are_json_serialisable(engine: Engine) -> None:
    found = engine.solutions('X = [a, "s", 1, 2.5, f(Y), literal(lang(en, hi))]')
    assert json.loads(json.dumps(found)) == found
