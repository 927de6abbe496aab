"""The standard built-ins: terms, arithmetic, lists, atoms and strings, format, database."""

from __future__ import annotations

import math
import random
import re

import pytest
from query_support import ask, col, one

from artprof_server.errors import (
    EvaluationError,
    InstantiationError,
    PermissionDenied,
    QueryDomainError,
    QueryError,
    QueryTypeError,
    RepresentationError,
)
from artprof_server.query import Engine


@pytest.mark.parametrize(
    ("expr", "value"),
    [
        ("1 + 2 * 3", 7),
        ("7 / 2", 3.5),
        ("8 / 2", 4),
        ("7 // 2", 3),
        ("-7 // 2", -3),
        ("-7 mod 2", 1),
        ("-7 rem 2", -1),
        ("7 mod -2", -1),
        ("2 ** 3", 8),
        ("2 ** -1", 0.5),
        ("2 ** 3.0", 8.0),
        ("2 ^ 10", 1024),
        ("2.0 ^ 2", 4.0),
        ("min(3, 2.5)", 2.5),
        ("max(3, 2)", 3),
        ("abs(-4)", 4),
        ("sign(-2.5)", -1.0),
        ("sign(3)", 1),
        ("sqrt(16)", 4.0),
        ("truncate(3.7)", 3),
        ("round(2.5)", 3),
        ("round(-2.5)", -3),
        ("ceiling(2.1)", 3),
        ("floor(-2.1)", -3),
        ("integer(2.5)", 3),
        ("float(3)", 3.0),
        ("pi", math.pi),
        ("e", math.e),
        ("exp(0)", 1.0),
        ("log(e)", 1.0),
        ("copysign(2, -0.0)", -2),  # an integer, as in SWI-Prolog
        ("msb(8)", 3),
        ("1 << -1", 0),
        ("atan2(1, 1)", math.pi / 4),
        ("atan(1)", math.pi / 4),
        ("sin(0)", 0.0),
        ("cos(0)", 1.0),
        ("tan(0)", 0.0),
        ("- (3)", -3),
        ("3 - -2", 5),
        ("1 << 4", 16),
        ("5 /\\ 3", 1),
        ("12345678901234567890 * 10", 123456789012345678900),
    ],
)
def test_arithmetic(engine: Engine, expr: str, value: float) -> None:
    result = one(engine, f"X is {expr}")["X"]
    assert result == pytest.approx(value)
    assert type(result) is type(value)


def test_unit_bases_to_negative_integer_powers_stay_integers(engine: Engine) -> None:
    # regression: 1^(-1) and 1**(-1) gave the float 1.0; SWI-Prolog gives the integer 1
    goal = "A is 1^(-1), B is 1**(-5), C is (-1)**(-3), D is (-1)^(-2), E is (-2)**(-1)"
    assert ask(engine, goal) == [{"A": 1, "B": 1, "C": -1, "D": 1, "E": -0.5}]
    assert ask(engine, "X is 1^(-1), integer(X), Y is 1**(-1), integer(Y)") != []


def test_arithmetic_special_floats(engine: Engine) -> None:
    assert one(engine, "X is inf")["X"] == "inf"
    assert one(engine, "X is nan")["X"] == "nan"
    assert ask(engine, "X is inf, X > 10 ** 300") != []


@pytest.mark.parametrize(
    ("expr", "error", "message"),
    [
        ("1 / 0", EvaluationError, "zero_divisor"),
        ("1 // 0", EvaluationError, "zero_divisor"),
        ("1 mod 0", EvaluationError, "zero_divisor"),
        ("sqrt(-1)", EvaluationError, "undefined"),
        ("log(0)", EvaluationError, "float_overflow"),  # SWI-Prolog 9's error
        ("log(-1)", EvaluationError, "undefined"),
        ("foo + 1", QueryTypeError, "foo/0"),
        ("bar(1)", QueryTypeError, "bar/1"),
        ("1.5 mod 2", QueryTypeError, "integer"),
        ("_ + 1", InstantiationError, "not sufficiently instantiated"),
        ('"ab" + 1', QueryTypeError, "`\\[\\]' expected"),  # SWI: type_error([], "ab")
    ],
)
def test_arithmetic_errors(engine: Engine, expr: str, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        engine.solutions(f"X is {expr}")


def test_comparisons(engine: Engine) -> None:
    assert ask(engine, "1 =:= 1.0, 1 < 2, 2 > 1, 1 =< 1, 2 >= 1, 1 =\\= 2") == [{}]
    assert ask(engine, "1 + 1 =:= 3") == []
    assert ask(engine, "X = 3, X is 1 + 2") == [{"X": 3}]
    assert ask(engine, "3.0 is 1 + 2") == []


def test_term_inspection(engine: Engine) -> None:
    assert ask(engine, 'var(_), nonvar(a), atom(a), \\+ atom("a"), number(1.5)') == [{}]
    assert ask(engine, 'integer(3), \\+ integer(3.0), float(3.0), atomic("s"), atomic(1)') == [{}]
    assert ask(engine, "compound(f(x)), \\+ compound(a), callable(a), callable(f(x))") == [{}]
    assert ask(engine, 'is_list([a]), \\+ is_list([a|_]), string("s"), \\+ string(s)') == [{}]
    assert ask(engine, "ground(f(a)), \\+ ground(f(_))") == [{}]


def test_unification_and_order(engine: Engine) -> None:
    assert ask(engine, "f(X, b) = f(a, Y)") == [{"X": "a", "Y": "b"}]
    assert ask(engine, "f(X) \\= f(a)") == []
    # \= leaves its arguments unbound: one solution, X still a variable
    [unbound] = ask(engine, "f(X) \\= g(a), var(X)")
    assert re.fullmatch(r"_G?\d+", unbound["X"])
    assert ask(engine, "X = f(Y), X == f(Y), X \\== f(_)") != []
    assert ask(engine, '1 @< 1.5, 1.0 @< 1, 2 @< a, "s" @< a, a @< f(x), _ @< 1') == [{}]
    assert ask(engine, "f(a) @< g(a), f(b) @> f(a), f(a, a) @> g(a), a @=< a, b @>= a") == [{}]
    assert col(engine, "compare(O, 1, 2)", "O") == ["<"]
    assert col(engine, "compare(O, b, a)", "O") == [">"]
    assert col(engine, "compare(O, f(X), f(X))", "O") == ["="]


def test_functor_arg_univ_copy(engine: Engine) -> None:
    assert one(engine, "functor(f(a, b), N, A)") == {"N": "f", "A": 2}
    assert one(engine, "functor(foo, N, A)") == {"N": "foo", "A": 0}
    assert one(engine, "functor(T, g, 2)")["T"]["term"][0] == "g"
    assert one(engine, "arg(2, f(a, b), X)")["X"] == "b"
    assert ask(engine, "arg(N, f(a, b), X)") == [{"N": 1, "X": "a"}, {"N": 2, "X": "b"}]
    assert one(engine, "f(a, b) =.. L")["L"] == ["f", "a", "b"]
    assert one(engine, "T =.. [g, 1]")["T"] == {"term": ["g", 1]}
    assert one(engine, "a =.. L")["L"] == ["a"]
    copy = one(engine, "copy_term(f(X, Y, X), C)")["C"]["term"]
    assert copy[1] == copy[3] != copy[2]
    assert one(engine, "term_variables(f(X, g(Y, X)), Vs), length(Vs, N)")["N"] == 2


def test_list_builtins(engine: Engine) -> None:
    assert col(engine, "member(X, [a, b])") == ["a", "b"]
    assert ask(engine, "memberchk(b, [a, b, b])") == [{}]
    assert len(ask(engine, "append(X, Y, [1, 2, 3])")) == 4
    assert one(engine, "append([1], [2], L)")["L"] == [1, 2]
    assert one(engine, "append([[1], [2, 3], []], L)")["L"] == [1, 2, 3]
    assert one(engine, "length([a, b], N)")["N"] == 2
    assert one(engine, "length(L, 2)")["L"][0].startswith("_G")
    assert [s["N"] for s in ask(engine, "length(L, N)", limit=3)] == [0, 1, 2]
    assert one(engine, "nth0(1, [a, b, c], X)")["X"] == "b"
    assert one(engine, "nth1(1, [a, b, c], X)")["X"] == "a"
    assert ask(engine, "nth1(I, [a, b], b)") == [{"I": 2}]
    assert one(engine, "last([1, 2, 3], X)")["X"] == 3
    assert one(engine, "reverse([1, 2, 3], X)")["X"] == [3, 2, 1]
    assert one(engine, "msort([b, a, c, a], X)")["X"] == ["a", "a", "b", "c"]
    assert one(engine, "sort([b, a, c, a], X)")["X"] == ["a", "b", "c"]
    assert one(engine, "sort(0, @>=, [1, 3, 2, 3], X)")["X"] == [3, 3, 2, 1]
    assert one(engine, "sort(1, @<, [f(2, a), f(1, b), f(2, c)], X)")["X"] == [
        {"term": ["f", 1, "b"]},
        {"term": ["f", 2, "a"]},
    ]
    assert one(engine, "predsort([O, A, B]>>compare(O, A, B), [c, a, b, a], X)")["X"] == [
        "a",
        "b",
        "c",
    ]
    assert one(engine, "list_to_set([a, b, a, f(x), f(x)], X)")["X"] == [
        "a",
        "b",
        {"term": ["f", "x"]},
    ]
    assert one(engine, "sum_list([1, 2, 3.5], X)")["X"] == 6.5
    assert one(engine, "max_list([1, 5, 3], X)")["X"] == 5
    assert one(engine, "min_list([4, 2, 3], X)")["X"] == 2
    assert one(engine, "numlist(1, 5, X)")["X"] == [1, 2, 3, 4, 5]
    assert col(engine, "select(X, [a, b], R)", "R") == [["b"], ["a"]]
    assert one(engine, "exclude([X]>>(X == a), [a, b, a], L)")["L"] == ["b"]
    assert one(engine, "subtract([a, b, c], [b], L)")["L"] == ["a", "c"]
    assert one(engine, "delete([a, b, a], a, L)")["L"] == ["b"]
    assert one(engine, "flatten([a, [b, [c]], []], L)")["L"] == ["a", "b", "c"]
    assert one(engine, "keysort([b-1, a-2, b-0], L)")["L"][0] == {"term": ["-", "a", 2]}
    assert one(engine, "pairs_keys_values(P, [a, b], [1, 2])")["P"][1] == {"term": ["-", "b", 2]}
    assert one(engine, "max_member(M, [3, a, f(x)])")["M"] == {"term": ["f", "x"]}


def test_lists_of_unknown_length_as_swi_prolog(engine: Engine) -> None:
    """Regression: ``permutation(P, [a, b])`` and ``append(L, [a, b])`` ran until the
    time limit and ``reverse(X, [1, 2])`` was an instantiation error; SWI-Prolog gives
    two answers, an instantiation error and ``X = [2, 1]`` (corpus/partial_lists.txt
    compares more of them with SWI-Prolog itself)."""
    assert col(engine, "permutation(P, [a, b])", "P") == [["a", "b"], ["b", "a"]]
    assert col(engine, "permutation([a, b], P)", "P") == [["a", "b"], ["b", "a"]]
    assert len(ask(engine, "permutation([1, 2, 3], P)")) == 6
    assert ask(engine, "permutation([a], [a, b])") == []
    with pytest.raises(QueryTypeError):
        ask(engine, "permutation([a|b], P)")
    with pytest.raises(InstantiationError):
        ask(engine, "permutation(P, foo)")
    with pytest.raises(InstantiationError):
        ask(engine, "append(L, [a, b])")
    with pytest.raises(QueryTypeError):
        ask(engine, "append(foo, L)")
    assert col(engine, "append([X, Y], [a, b])", "Y") == [["a", "b"], ["b"], []]
    assert ask(engine, "reverse(X, [1, 2])") == [{"X": [2, 1]}]
    assert ask(engine, "reverse([1|T], [3, 2, 1])") == [{"T": [2, 3]}]
    assert ask(engine, "reverse(a, X)") == []  # SWI-Prolog fails too
    # a partial first list: one answer per length, as SWI-Prolog enumerates them
    assert [len(s["T"]) for s in ask(engine, "reverse([1, 2|T], X)", limit=3)] == [0, 1, 2]


def test_ordsets_agree_with_set_operations(engine: Engine) -> None:
    """library(ordsets) on random sets of small integers, against Python's sets
    (corpus/ordsets.txt compares the predicates with SWI-Prolog itself)."""
    chance = random.Random(7)
    for _ in range(40):
        a = sorted(set(chance.sample(range(12), chance.randint(0, 8))))
        b = sorted(set(chance.sample(range(12), chance.randint(0, 8))))
        found = one(
            engine,
            f"ord_union({a}, {b}, U), ord_subtract({a}, {b}, D), ord_intersection({a}, {b}, I),"
            f" ord_symdiff({a}, {b}, S), (ord_subset({a}, {b}) -> Sub = yes ; Sub = no),"
            f" (ord_disjoint({a}, {b}) -> Dis = yes ; Dis = no)",
        )
        assert found["U"] == sorted({*a, *b})
        assert found["D"] == sorted(set(a) - set(b))
        assert found["I"] == sorted(set(a) & set(b))
        assert found["S"] == sorted(set(a) ^ set(b))
        assert found["Sub"] == ("yes" if set(a) <= set(b) else "no")
        assert found["Dis"] == ("yes" if not set(a) & set(b) else "no")
        for x in range(12):
            member = bool(ask(engine, f"ord_memberchk({x}, {a})"))
            assert member == (x in a)
    assert one(engine, "list_to_ord_set([c, a, b, a], S)")["S"] == ["a", "b", "c"]
    assert one(engine, "ord_del_element([a, b, c], b, S)")["S"] == ["a", "c"]
    assert ask(engine, "ord_selectchk(d, [a, b, c], R)") == []


def test_aggregate_groups_as_bagof_over_the_knowledge_base(engine: Engine) -> None:
    """aggregate/3 (bagof/3 semantics: an answer per binding of the goal's free
    variables; corpus/aggregate.txt compares 35 goals with SWI-Prolog itself)."""
    fruit = "rdfs_individual_of(X, artprof:'Fruit')"
    total = len(ask(engine, fruit))
    assert [s["N"] for s in ask(engine, f"aggregate(count, X^{fruit}, N)")] == [total]
    assert len(ask(engine, f"aggregate(count, {fruit}, N)")) == total  # grouped by X
    found = ask(engine, "aggregate(r(count, sum(V), max(V, K)), member(K-V, [a-1, b-3, c-2]), R)")
    assert [s["R"] for s in found] == [{"term": ["r", 3, 6, {"term": ["max", 3, "b"]}]}]
    assert ask(engine, "aggregate(count, fail, N)") == []


def test_compound_name_arity_and_arguments(engine: Engine) -> None:
    """SWI-Prolog 7's compound-only functor/3 and =../2 (corpus/compound_name.txt
    compares them with SWI-Prolog itself), but for compounds without arguments (SWI's
    ``foo()``), which this engine has not: a representation error, not a wrong term."""
    assert ask(engine, "compound_name_arity(f(a, b), N, A)") == [{"N": "f", "A": 2}]
    assert ask(engine, "compound_name_arguments(X, f, [a, b])") == [
        {"X": {"term": ["f", "a", "b"]}}
    ]
    with pytest.raises(QueryTypeError):
        ask(engine, "compound_name_arity(foo, N, A)")
    with pytest.raises(RepresentationError):
        ask(engine, "compound_name_arity(X, foo, 0)")
    with pytest.raises(RepresentationError):
        ask(engine, "compound_name_arguments(X, foo, [])")


def test_more_of_library_lists(engine: Engine) -> None:
    """nextto/3, proper_length/2, nth0/4, nth1/4, partition/5, clumped/2 and
    text_to_string/2 (corpus/lists_more.txt compares 50 goals with SWI-Prolog)."""
    assert ask(engine, "nextto(X, Y, [1, 2, 3])") == [{"X": 1, "Y": 2}, {"X": 2, "Y": 3}]
    assert ask(engine, "proper_length([a|_], N)") == []
    assert ask(engine, "nth0(1, [a, b, c], E, R)") == [{"E": "b", "R": ["a", "c"]}]
    assert ask(engine, "nth1(2, L, x, [a, b])") == [{"L": ["a", "x", "b"]}]
    found = one(engine, "partition([X, O]>>compare(O, X, 2), [1, 2, 3, 2], L, E, G)")
    assert (found["L"], found["E"], found["G"]) == ([1], [2, 2], [3])
    assert one(engine, "clumped([a, a, b, a], L)")["L"] == [
        {"term": ["-", "a", 2]},
        {"term": ["-", "b", 1]},
        {"term": ["-", "a", 1]},
    ]
    assert one(engine, "text_to_string([0'a, 0'b], S)")["S"] == "ab"
    with pytest.raises(QueryTypeError):
        ask(engine, "text_to_string(42, S)")


def test_text_lists_hold_characters_or_codes_not_both(engine: Engine) -> None:
    """Regression: atom_chars(X, [a, 1]) gave 'a\\x01' (SWI-Prolog: type_error(character,
    1)); the first element says which kind the list holds (corpus/text_strict.txt)."""
    assert one(engine, "atom_chars(X, [0'a, 0'b])")["X"] == "ab"  # codes: SWI takes them too
    for goal, kind in [
        ("atom_chars(X, [a, 1])", "character"),
        ("atom_codes(X, [0'a, b])", "character_code"),
        ("string_chars(S, [a, bc])", "character"),
        ("atom_codes(X, [bc])", "character_code"),
    ]:
        with pytest.raises(QueryTypeError, match=f"`{kind}' expected"):
            ask(engine, goal)
    with pytest.raises(QueryTypeError, match="`list' expected"):
        ask(engine, "split_string(a, b, c, 4)")


def test_sets_pairs_and_extremes(engine: Engine) -> None:
    """is_set/1, same_length/2, selectchk/4, map_list_to_pairs/3, transpose_pairs/2,
    max_member/3, min_member/3, atomics_to_string/2 (corpus/lists_pairs.txt)."""
    assert ask(engine, "is_set([a, b, a])") == []
    assert one(engine, "selectchk(b, [a, b, c, b], x, L)")["L"] == ["a", "x", "c", "b"]
    assert one(engine, "map_list_to_pairs(atom_length, [ab, c], P)")["P"] == [
        {"term": ["-", 2, "ab"]},
        {"term": ["-", 1, "c"]},
    ]
    assert one(engine, "transpose_pairs([a-2, b-1], P)")["P"] == [
        {"term": ["-", 1, "b"]},
        {"term": ["-", 2, "a"]},
    ]
    # of equal elements the last wins, as in SWI-Prolog
    found = one(engine, "max_member([X-_, Y-_]>>(X < Y), M, [1-a, 3-b, 3-c])")
    assert found["M"] == {"term": ["-", 3, "c"]}
    assert one(engine, 'atomics_to_string([a, 1, "s"], S)')["S"] == "a1s"


def test_between_succ_plus(engine: Engine) -> None:
    assert col(engine, "between(1, 3, X)") == [1, 2, 3]
    assert ask(engine, "between(1, 3, 2)") == [{}]
    assert ask(engine, "between(1, 3, 5)") == []
    assert one(engine, "succ(X, 4)")["X"] == 3
    assert one(engine, "succ(3, X)")["X"] == 4
    assert ask(engine, "succ(X, 0)") == []
    assert one(engine, "plus(2, X, 5)")["X"] == 3
    with pytest.raises(InstantiationError):
        engine.solutions("succ(X, Y)")


def test_atom_builtins(engine: Engine) -> None:
    assert one(engine, "atom_concat(ab, cd, X)")["X"] == "abcd"
    assert one(engine, "atom_concat(X, cd, abcd)")["X"] == "ab"
    assert len(ask(engine, "atom_concat(X, Y, abc)")) == 4
    assert one(engine, "atom_concat(abc, 12, X)")["X"] == "abc12"
    assert one(engine, 'atom_string(A, "xy")')["A"] == "xy"
    assert one(engine, "atom_string(xy, S), string(S)")["S"] == "xy"
    assert one(engine, "atom_number('3.5', N)")["N"] == 3.5
    assert one(engine, "atom_number(A, 42)")["A"] == "42"
    assert ask(engine, "atom_number(foo, N)") == []
    assert one(engine, "atom_length(hello, N)")["N"] == 5
    assert one(engine, "atom_chars(abc, L)")["L"] == ["a", "b", "c"]
    assert one(engine, "atom_chars(A, [x, y])")["A"] == "xy"
    assert one(engine, "atom_codes(ab, L)")["L"] == [97, 98]
    assert one(engine, 'number_codes(N, "12")')["N"] == 12
    assert one(engine, "char_code(C, 0'a)")["C"] == "a"
    assert ask(engine, "sub_atom(hello, 1, 3, A, S)") == [{"A": 1, "S": "ell"}]
    assert col(engine, "sub_atom(abcab, B, _, _, ab)", "B") == [0, 3]
    assert len(ask(engine, "sub_atom(abc, B, L, A, S)")) == 10
    assert one(engine, "upcase_atom('hello World', X)")["X"] == "HELLO WORLD"
    assert one(engine, "downcase_atom('ABC', X)")["X"] == "abc"
    # written as SWI-Prolog 7+ writes it: _<digits> for the variable
    written = one(engine, "term_to_atom(f(X, 'A b', \"s\"), A)")["A"]
    assert re.fullmatch(r"f\(_\d+,'A b',\"s\"\)", written), written
    assert one(engine, "term_to_atom(T, 'foo(bar, [1])')")["T"] == {"term": ["foo", "bar", [1]]}
    assert one(engine, "term_to_atom(T, 'artprof:x')")["T"] == "http://artprof.org/ontology#x"


def test_string_builtins(engine: Engine) -> None:
    assert one(engine, 'string_concat("ab", cd, S)')["S"] == "abcd"
    assert len(ask(engine, 'string_concat(X, Y, "ab")')) == 3
    assert one(engine, "string_chars(S, [a, b])")["S"] == "ab"
    assert one(engine, 'string_codes("ab", L)')["L"] == [97, 98]
    assert one(engine, 'string_to_atom("ab", A), atom(A)')["A"] == "ab"
    assert one(engine, "string_to_atom(S, ab), string(S)")["S"] == "ab"
    assert one(engine, 'string_length("abc", N)')["N"] == 3
    assert one(engine, 'split_string("a,b,,c", ",", "", L)')["L"] == ["a", "b", "", "c"]
    assert one(engine, 'split_string("  hi  ", "", " ", L)')["L"] == ["hi"]
    assert one(engine, 'split_string("/home//jan///nice/path", "/", "", L)')["L"][:3] == [
        "",
        "home",
        "",
    ]
    # as SWI-Prolog: the whole text is the number, no layout around it
    assert ask(engine, 'number_string(N, " 42 ")') == []
    assert one(engine, 'number_string(N, "42")')["N"] == 42
    assert one(engine, 'string_upper("ab", U)')["U"] == "AB"
    assert one(engine, 'sub_string("hello", 0, 2, _, S)')["S"] == "he"


def test_atomic_list_concat(engine: Engine) -> None:
    assert one(engine, "atomic_list_concat([a, b, 1], X)")["X"] == "ab1"
    assert one(engine, "atomic_list_concat([a, b, c], '-', X)")["X"] == "a-b-c"
    assert one(engine, "atomic_list_concat(L, '-', 'a-b-c')")["L"] == ["a", "b", "c"]
    assert one(engine, "atomic_list_concat([a, B], '-', 'a-b')")["B"] == "b"
    with pytest.raises(InstantiationError):
        engine.solutions("atomic_list_concat([a, _], X)")


def test_format(engine: Engine) -> None:
    assert one(engine, "format(atom(A), '~w and ~a', [f(x), b])")["A"] == "f(x) and b"
    assert one(engine, "format(atom(A), '~q', ['A b'])")["A"] == "'A b'"
    assert one(engine, "format(atom(A), '~d items~n', [3])")["A"] == "3 items\n"
    assert one(engine, "format(atom(A), '~2d', [314])")["A"] == "3.14"
    assert one(engine, "format(atom(A), '~2f', [3.14159])")["A"] == "3.14"
    assert one(engine, "format(atom(A), '~p~~', [x])")["A"] == "x~"
    assert one(engine, "format(atom(A), '~s', [[104, 105]])")["A"] == "hi"
    assert one(engine, "format(string(S), 'x~w', y)")["S"] == "xy"
    assert one(engine, "format(codes(C), 'ab', [])")["C"] == [97, 98]
    with pytest.raises(QueryTypeError):
        engine.solutions("format(atom(_), '~d', [a])")  # a is not evaluable
    # regressions, as SWI-Prolog (corpus/format_more.txt): ~d evaluates, a float is
    # format_argument_type(d, _), extra arguments are an error, a number is no format
    assert one(engine, "format(atom(A), '~d', [1 + 2])")["A"] == "3"
    assert one(engine, "format(atom(A), '~16R', [255])")["A"] == "FF"
    for goal in ["format(atom(_), '~d', [1.5])", "format(atom(_), '~w', [a, b])"]:
        with pytest.raises(QueryError):
            engine.solutions(goal)
    with pytest.raises(QueryTypeError):
        engine.solutions("format(atom(_), 1, [])")
    q = engine.query("format('hello ~w~n', [world]), write(done)")
    assert q.next_solution() == {}
    assert "".join(q.output) == "hello world\ndone"
    q.close()


def test_the_standard_streams_write_to_the_querys_output(engine: Engine) -> None:
    """write/2, writeln/2, nl/1, tab/2, format/3 ... to user_output or user_error (the one
    channel a client gets; corpus/streams.txt compares their errors with SWI-Prolog)."""
    q = engine.query(
        "write(user_error, hello), nl(user_output), tab(user_output, 2),"
        " writeq(user_error, 'A'), format(user_error, '~w', [!])"
    )
    assert q.next_solution() == {}
    assert "".join(q.output) == "hello\n  'A'!"
    q.close()
    with pytest.raises(QueryError, match="Unknown stream: nosuch"):
        ask(engine, "writeln(nosuch, x)")
    with pytest.raises(QueryDomainError):
        ask(engine, "write(atom(A), x)")


def test_assert_and_retract(engine: Engine) -> None:
    assert ask(engine, "assertz(fact(1)), assertz(fact(2)), asserta(fact(0))") == [{}]
    assert col(engine, "fact(X)") == [0, 1, 2]
    assert col(engine, "retract(fact(1)), fact(X)") == [0, 2]
    assert ask(engine, "assertz((double(_X, _Y) :- _Y is _X * 2))") == [{}]
    assert one(engine, "double(4, Y)")["Y"] == 8
    assert ask(engine, "retractall(fact(_)), fact(_)") == []
    assert ask(engine, "retractall(never_defined(_))") == [{}]
    assert ask(engine, "never_defined(_)") == []
    assert one(engine, "clause(double(A, B), Body)")["Body"]["term"][0] == "is"
    with pytest.raises(PermissionDenied, match="append/3") as info:  # as SWI: static
        engine.solutions("assertz(append(a, b, c))")
    assert info.value.details["error"] == {
        "term": [
            "error",
            {
                "term": [
                    "permission_error",
                    "modify",
                    "static_procedure",
                    {"term": ["/", "append", 3]},
                ]
            },
            "_",
        ]
    }


def test_asserted_clauses_visible_to_later_goals_of_the_same_query(engine: Engine) -> None:
    assert one(engine, "assertz(n(1)), findall(X, n(X), L)")["L"] == [1]
