from __future__ import annotations

from artprof_server.query.terms import (
    NIL,
    Atom,
    Struct,
    Var,
    deref,
    list_to_python,
    make_list,
    resolve,
)


def test_atoms_are_interned() -> None:
    assert Atom("foo") is Atom("foo")
    assert Atom("foo") is not Atom("bar")
    assert Atom("fo" + "o") is Atom("foo")


def test_atom_from_str_subclass_is_the_same_atom() -> None:
    from rdflib import URIRef

    assert Atom(URIRef("http://x.org/a")) is Atom("http://x.org/a")
    assert type(Atom(URIRef("http://x.org/a")).name) is str


def test_deref_follows_chains() -> None:
    a, b = Var("A"), Var("B")
    a.ref = b
    b.ref = Atom("x")
    assert deref(a) is Atom("x")
    assert deref(Var()) is not None


def test_lists_round_trip() -> None:
    lst = make_list([1, Atom("a"), "s"])
    assert isinstance(lst, Struct) and lst.name == "."
    assert list_to_python(lst) == [1, Atom("a"), "s"]
    assert list_to_python(NIL) == []
    assert list_to_python(make_list([1], Var())) is None


def test_resolve_substitutes_and_shares_ground_parts() -> None:
    x = Var("X")
    ground = make_list([Atom(f"a{i}") for i in range(5)])
    term = Struct("f", (x, ground))
    x.ref = 1
    copy = resolve(term)
    assert copy == Struct("f", (1, ground))
    assert copy.args[1] is ground
    x.ref = None
    fresh = resolve(term)
    assert type(fresh.args[0]) is Var and fresh.args[0] is not x


def test_resolve_long_list_needs_no_stack() -> None:
    v = Var()
    big = make_list(list(range(200_000)), v)
    v.ref = NIL
    assert len(list_to_python(resolve(big))) == 200_000


def test_structural_equality() -> None:
    assert Struct("f", (1, Atom("a"))) == Struct("f", (1, Atom("a")))
    assert Struct("f", (1,)) != Struct("f", (1.0,))
