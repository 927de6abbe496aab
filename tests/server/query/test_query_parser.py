from __future__ import annotations

import re

import pytest

from artprof_server.errors import QuerySyntaxError, UnknownPrefix
from artprof_server.namespaces import PrefixMap
from artprof_server.query import parse_program, parse_query, parse_term
from artprof_server.query.terms import NIL, Atom, Struct, Var, list_to_python
from artprof_server.query.writer import term_to_text


def canon(text: str) -> str:
    """Fully parenthesised canonical form, to check priorities and associativity."""

    def show(t: object) -> str:
        if isinstance(t, Struct):
            return f"{t.name}({','.join(show(a) for a in t.args)})"
        if isinstance(t, Atom):
            return t.name
        if isinstance(t, Var):
            return t.name
        return repr(t)

    return show(parse_term(text))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a :- b, c", ":-(a,,(b,c))"),
        (":- dynamic(foo/1)", ":-(dynamic(/(foo,1)))"),
        ("a ; b ; c", ";(a,;(b,c))"),
        ("a | b", ";(a,b)"),
        ("a -> b ; c", ";(->(a,b),c)"),
        ("a *-> b ; c", ";(*->(a,b),c)"),
        ("a , b , c", ",(a,,(b,c))"),
        ("a -> b -> c", "->(a,->(b,c))"),
        ("\\+ a, b", ",(\\+(a),b)"),
        ("\\+ \\+ a", "\\+(\\+(a))"),
        ("X = a", "=(X,a)"),
        ("X \\= a", "\\=(X,a)"),
        ("X == Y", "==(X,Y)"),
        ("X \\== Y", "\\==(X,Y)"),
        ("X @< Y", "@<(X,Y)"),
        ("X @> Y", "@>(X,Y)"),
        ("X @=< Y", "@=<(X,Y)"),
        ("X @>= Y", "@>=(X,Y)"),
        ("X =.. Y", "=..(X,Y)"),
        ("X is 1 + 2", "is(X,+(1,2))"),
        ("X =:= Y", "=:=(X,Y)"),
        ("X =\\= Y", "=\\=(X,Y)"),
        ("X < Y", "<(X,Y)"),
        ("X > Y", ">(X,Y)"),
        ("X =< Y", "=<(X,Y)"),
        ("X >= Y", ">=(X,Y)"),
        ("1 - 2 - 3", "-(-(1,2),3)"),
        ("1 + 2 * 3", "+(1,*(2,3))"),
        ("1 * 2 + 3", "+(*(1,2),3)"),
        ("8 / 4 / 2", "/(/(8,4),2)"),
        ("7 // 2 mod 3", "mod(//(7,2),3)"),
        ("7 rem 2", "rem(7,2)"),
        ("2 ** 3", "**(2,3)"),
        ("2 ^ 3 ^ 4", "^(2,^(3,4))"),
        ("a : b : c", ":(a,:(b,c))"),
        ("- a", "-(a)"),
        ("- - a", "-(-(a))"),
        ("+ a", "+(a)"),
        ("- 1", "-(1)"),
        ("-1", "-1"),
        ("3-1", "-(3,1)"),
        ("3 - -1", "-(3,-1)"),
        ("- (1)", "-(1)"),
        ("-(1)", "-(1)"),
        ("-(1, 2)", "-(1,2)"),
        ("- 2 ^ 2", "-(^(2,2))"),
        ("X = (a :- b)", "=(X,:-(a,b))"),
        ("f((a, b))", "f(,(a,b))"),
        ("f(a, -)", "f(a,-)"),
        ("X = (-)", "=(X,-)"),
        ("[-, +]", ".(-,.(+,[]))"),
        ("X = {a, b}", "=(X,{}(,(a,b)))"),
        ("f(\\+)", "f(\\+)"),
    ],
)
def test_operator_priorities(text: str, expected: str) -> None:
    assert canon(text) == expected


def test_numbers() -> None:
    assert parse_term("42") == 42
    assert parse_term("-42") == -42
    assert parse_term("3.25") == 3.25
    assert parse_term("1.0e3") == 1000.0
    assert parse_term("-2.5E-1") == -0.25
    assert parse_term("0x1F") == 31
    assert parse_term("0'a") == 97
    assert parse_term("1_000_000") == 1_000_000
    assert type(parse_term("1.0")) is float


def test_strings_atoms_and_escapes() -> None:
    assert parse_term('"hello world"') == "hello world"
    assert parse_term("'hello world'") is Atom("hello world")
    assert parse_term(r"'it\'s'") is Atom("it's")
    assert parse_term("'it''s'") is Atom("it's")
    assert parse_term(r"'a\nb\tc\\d'") is Atom("a\nb\tc\\d")
    assert parse_term(r"'\x41\'") is Atom("A")
    assert parse_term(r'"say \"hi\""') == 'say "hi"'
    assert parse_term("[]") is NIL
    assert parse_term("'[]'") is NIL
    assert parse_term("'hello'(1)") == Struct("hello", (1,))
    assert parse_term("`ab`") == parse_term("[97, 98]")


def test_lists() -> None:
    assert list_to_python(parse_term("[1, 2, 3]")) == [1, 2, 3]
    t, variables = parse_query("[a, b | T]")
    assert t.args[1].args[1] is variables["T"]
    assert list_to_python(parse_term("[[1], []]")) == [parse_term("[1]"), NIL]


def test_variables_are_shared_by_name_and_anonymous_are_distinct() -> None:
    t, variables = parse_query("f(X, _, X, _, _Y)")
    assert t.args[0] is t.args[2] is variables["X"]
    assert t.args[1] is not t.args[3]
    assert list(variables) == ["X", "_Y"]


def test_comments() -> None:
    text = """
    % a line comment
    foo(1). /* block
    comment */ foo(2). % trailing
    """
    clauses = parse_program(text)
    assert [c.term for c in clauses] == [Struct("foo", (1,)), Struct("foo", (2,))]


def test_query_may_end_with_a_full_stop() -> None:
    assert canon("foo(X).") == canon("foo(X)") == "foo(X)"


def test_prefixed_names_are_iris() -> None:
    prefixes = PrefixMap()
    a = parse_term("artprof:'Apple'", prefixes)
    b = parse_term("artprof:apple_1", prefixes)
    assert a is Atom("http://artprof.org/ontology#Apple")
    assert b is Atom("http://artprof.org/ontology#apple_1")
    assert parse_term("'http://artprof.org/ontology#Apple'", prefixes) is a
    # a compound on the right is a module-qualified goal, not an IRI
    assert parse_term("lists:append(X)", prefixes).name == ":"


def test_unknown_prefix_reports_position() -> None:
    with pytest.raises(UnknownPrefix) as info:
        parse_term("foo(X),\n  nope:'Thing'", PrefixMap())
    assert info.value.details["line"] == 2
    assert info.value.details["column"] == 7
    assert "nope" in info.value.message


def test_syntax_error_line_and_column() -> None:
    text = "foo(X) :-\n    bar(X,\n    baz(Y)) )."
    with pytest.raises(QuerySyntaxError) as info:
        parse_program(text, source="rules.pl")
    err = info.value
    assert (err.line, err.column) == (3, 13)
    assert "rules.pl" in err.message and "unexpected ')'" in err.message
    assert err.details["source"] == "rules.pl"


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        ("foo(", 1, 5),
        ("foo(a b)", 1, 7),
        ("X = 'unterminated", 1, 5),
        ("\n\n  a :- :- b", 3, 8),
        ("f(a :- b :- c)", 1, 10),  # one :- in an argument reads (as SWI), two do not
    ],
)
def test_syntax_errors_never_leak_lark(text: str, line: int, column: int) -> None:
    with pytest.raises(QuerySyntaxError) as info:
        parse_term(text)
    assert (info.value.line, info.value.column) == (line, column)
    assert "lark" not in info.value.message.lower()


def test_program_needs_full_stops() -> None:
    with pytest.raises(QuerySyntaxError):
        parse_program("foo(1) foo(2).")


def test_writer_round_trips() -> None:
    for text in [
        "a:-b,c;d->e",
        "f(A,'B c',\"str\",[1,2|T],- 1,-1,1-(-1),a=b)",
        "X is 1+2*3-(4-5)",
        "\\+a",
        "'hello world'(x)",
        "[a|b]",
        "{a,b}",
        "f(;,'|',[],'[]',{})",
    ]:
        term = parse_term(text)
        again = parse_term(term_to_text(term, quoted=True))
        assert term_to_text(again, quoted=True) == term_to_text(term, quoted=True)


@pytest.mark.parametrize(
    ("text", "written"),
    [
        # what SWI-Prolog 9's writeq/1 writes for the same terms (issue 12)
        ("f(;)", "f(;)"),
        ("f(',')", "f(',')"),
        ("f(:-)", "f(:-)"),
        ("[-]", "[-]"),
        ("a-(-)", "a-(-)"),
        ("(a:-b,c)", "a:-b,c"),
        ("(a->b;c)", "a->b;c"),
        ("(p :- \\+ q)", "p:- \\+q"),
        ("a=(\\+b)", "a=(\\+b)"),
        ("\\+ (a,b)", "\\+ (a,b)"),
        ("- {a}", "- {a}"),
        ("\\+ (\\+)", "\\+ (\\+)"),
        ("1-(-1)", "1- -1"),
        ("-(-(a))", "- -a"),
        ("-(1)", "- 1"),
        ("X is 1 mod 2", "_ is 1 mod 2"),
        ("'/*'", "'/*'"),
        ("f((a:-b))", "f((a:-b))"),
        ("(a:-b):-c", "(a:-b):-c"),
    ],
)
def test_writer_spacing_and_quoting_as_swi(text: str, written: str) -> None:
    out = term_to_text(parse_term(text), quoted=True)
    assert re.sub(r"_\d+", "_", out) == written


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("assertz(foo :- 1)", "assertz((foo:-1))"),
        ("f(a :- b, c)", "f((a:-b),c)"),
        ("f(a ; b)", "f((a;b))"),
        ("[a -> b ; c, d]", "[(a->b;c),d]"),
    ],
)
def test_an_argument_above_999_reads_without_parentheses(text: str, expected: str) -> None:
    # SWI-Prolog reads these; the comma still separates arguments
    assert term_to_text(parse_term(text), quoted=True) == expected
