"""The synchronous client against a live server (see conftest.py)."""

from __future__ import annotations

import math
import uuid

import httpx
import pytest
from client_support import NUMBERS, QUERY_TIME_LIMIT, XSD

import artprof

ALL_NUMBERS = [{"X": i} for i in range(1, NUMBERS + 1)]


def test_health(prolog: artprof.Prolog) -> None:
    assert prolog.health()["status"] == "ok"


def test_once_with_a_solution(prolog: artprof.Prolog) -> None:
    assert prolog.once("clienttest_num(X)") == {"X": 1}


def test_once_without_a_solution_is_empty(prolog: artprof.Prolog) -> None:
    assert prolog.once("clienttest_num(100000)") == {}


def test_true_without_bindings(prolog: artprof.Prolog) -> None:
    assert prolog.once("clienttest_yes") == {}
    assert prolog.all_solutions("clienttest_yes") == [{}]
    assert prolog.all_solutions("clienttest_num(0)") == []


def test_all_solutions(prolog: artprof.Prolog) -> None:
    assert prolog.all_solutions("clienttest_num(X)") == ALL_NUMBERS
    assert prolog.all_solutions("clienttest_num(X)", limit=5) == ALL_NUMBERS[:5]


def test_values_keep_json_prolog_encoding(prolog: artprof.Prolog) -> None:
    assert prolog.all_solutions("clienttest_pair(A, B)") == [
        {"A": "a", "B": 1},
        {"A": "hello world", "B": ["x", "y"]},
    ]
    assert prolog.once("clienttest_lit(L)") == {
        "L": {"term": ["literal", {"term": ["type", XSD + "double", 0.08]}]}
    }


def test_incremental_solutions_in_chunks(server_url: str) -> None:
    next_calls: list[httpx.Request] = []

    def record(request: httpx.Request) -> None:
        if request.url.path.endswith("/next"):
            next_calls.append(request)

    with (
        httpx.Client(event_hooks={"request": [record]}) as http,
        artprof.Prolog(server_url, client=http, chunk_size=7) as prolog,
    ):
        with prolog.query("clienttest_num(X)") as q:
            assert list(q.solutions()) == ALL_NUMBERS
            assert q.finished  # reading the last solution finished it
        assert not http.is_closed  # a client passed in is not ours to close
    chunks = math.ceil(NUMBERS / 7)
    assert chunks <= len(next_calls) <= chunks + 1
    assert {r.url.params["n"] for r in next_calls} == {"7"}


def test_chunk_size_per_query_and_one_at_a_time(prolog: artprof.Prolog) -> None:
    with prolog.query("clienttest_num(X)", chunk_size=1) as q:
        solutions = q.solutions()
        assert [next(solutions) for _ in range(3)] == ALL_NUMBERS[:3]


def test_mode_all(prolog: artprof.Prolog) -> None:
    with prolog.query("clienttest_num(X)", incremental=False) as q:
        assert list(q.solutions()) == ALL_NUMBERS


def test_query_without_solutions(prolog: artprof.Prolog) -> None:
    with prolog.query("clienttest_num(0)") as q:
        assert list(q.solutions()) == []


def assert_gone_on_server(prolog: artprof.Prolog, query_id: str) -> None:
    with pytest.raises(artprof.WrongQueryIdError):
        prolog.request("POST", f"/queries/{query_id}/next")


def test_finish_twice(prolog: artprof.Prolog) -> None:
    q = prolog.query("clienttest_num(X)")
    q.finish()
    q.finish()  # idempotent, no error
    assert q.finished
    assert_gone_on_server(prolog, q.id)
    with pytest.raises(artprof.QueryFinishedError):
        q.solutions()


def test_context_manager_finishes(prolog: artprof.Prolog) -> None:
    with prolog.query("clienttest_num(X)") as q:
        solutions = q.solutions()  # held: dropping the iterator would finish the query
        assert next(solutions) == {"X": 1}
        assert not q.finished
    assert q.finished
    assert_gone_on_server(prolog, q.id)


def test_break_finishes(prolog: artprof.Prolog) -> None:
    q = prolog.query("clienttest_num(X)")
    for solution in q.solutions():
        if solution["X"] == 3:
            break
    assert q.finished
    assert_gone_on_server(prolog, q.id)


def test_dropping_the_iterator_finishes(prolog: artprof.Prolog) -> None:
    q = prolog.query("clienttest_num(X)")
    assert next(q.solutions()) == {"X": 1}  # the generator is closed when dropped
    assert q.finished


def test_single_pass(prolog: artprof.Prolog) -> None:
    with prolog.query("clienttest_num(X)") as q:
        assert len(list(q.solutions())) == NUMBERS
        with pytest.raises(artprof.QueryFinishedError):
            q.solutions()


def test_query_id(prolog: artprof.Prolog) -> None:
    query_id = f"client-test-{uuid.uuid4().hex[:8]}"
    with prolog.query("clienttest_num(X)", query_id=query_id) as q:
        assert q.id == query_id
        with pytest.raises(artprof.QueryIdInUseError) as info:
            prolog.query("clienttest_num(X)", query_id=query_id)
        assert info.value.status_code == 409
        assert next(q.solutions()) == {"X": 1}


def test_syntax_error_has_line_and_column(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.PrologSyntaxError) as info:
        prolog.once("clienttest_num(X")
    error = info.value
    assert error.code == "syntax_error"
    assert error.status_code == 400
    assert error.line == 1
    assert isinstance(error.column, int) and error.column >= 1
    with pytest.raises(artprof.PrologSyntaxError):
        prolog.query("clienttest_num(X")  # raised when the query is opened


def test_syntax_error_on_a_later_line(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.PrologSyntaxError) as info:
        prolog.once("clienttest_num(X),\n  clienttest_num(Y")
    assert info.value.line == 2


def test_unknown_predicate(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.UnknownPredicateError) as info:
        prolog.once("clienttest_no_such_predicate(1, 2)")
    assert info.value.predicate == "clienttest_no_such_predicate/2"
    assert info.value.code == "unknown_predicate"


def test_unknown_predicate_in_an_incremental_query(prolog: artprof.Prolog) -> None:
    with (  # raised at open or at the first next
        pytest.raises(artprof.UnknownPredicateError),
        prolog.query("clienttest_no_such_predicate(X)") as q,
    ):
        list(q.solutions())


def test_wrong_id(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.WrongQueryIdError) as info:
        prolog.request("POST", "/queries/no-such-query-id/next")
    assert info.value.code == "WRONG_ID"
    assert info.value.status_code == 404


def test_time_limit(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.QueryTimeoutError) as info:
        prolog.once("loop")
    assert info.value.code == "time_limit_exceeded"
    assert isinstance(info.value, artprof.QueryError)


def test_time_limit_while_iterating_finishes_the_query(prolog: artprof.Prolog) -> None:
    q = prolog.query("loop")
    with pytest.raises(artprof.QueryTimeoutError):
        list(q.solutions())
    assert q.finished


def test_validation_error(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.ValidationError) as info:
        prolog.request("POST", "/query", json={"query": 42})
    assert info.value.status_code == 422
    assert info.value.errors


def test_not_found_route(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.NotFoundError):
        prolog.request("GET", "/no/such/route")


def test_rules_syntax_error(prolog: artprof.Prolog) -> None:
    with pytest.raises(artprof.PrologSyntaxError) as info:
        prolog.load_rules("ok_fact.\nbroken( :- .\n", source="broken.pl")
    assert info.value.line == 2


def test_triples_round_trip(prolog: artprof.Prolog) -> None:
    ns = f"http://example.org/client-test/{uuid.uuid4().hex[:8]}#"
    subject, predicate = ns + "cup", ns + "height"
    triples = [
        (subject, "http://www.w3.org/1999/02/22-rdf-syntax-ns#type", ns + "Cup"),
        (subject, predicate, {"value": "0.1", "datatype": XSD + "double"}),
        (subject, ns + "label", {"value": "Tasse", "lang": "de"}),
    ]
    assert prolog.assert_triples(triples)["added"] == 3
    select = f"SELECT ?p ?o WHERE {{ <{subject}> ?p ?o }}"
    rows = prolog.sparql(select)["results"]["bindings"]
    assert {row["p"]["value"] for row in rows} == {t[1] for t in triples}
    assert prolog.retract_triples(triples[1:])["removed"] == 2
    rows = prolog.sparql(select)["results"]["bindings"]
    assert len(rows) == 1


def test_prefixes(prolog: artprof.Prolog) -> None:
    assert prolog.prefixes()["xsd"] == XSD
    prolog.register_prefix("clienttest", "http://example.org/clienttest#")
    assert prolog.prefixes()["clienttest"] == "http://example.org/clienttest#"


def test_load_ontology(prolog: artprof.Prolog) -> None:
    turtle = (
        "@prefix ex: <http://example.org/client-onto#> .\n"
        "ex:Mug a <http://www.w3.org/2002/07/owl#Class> .\n"
    )
    assert prolog.load_ontology(turtle, "text/turtle")["added"] == 1
    with pytest.raises(artprof.OntologyError):
        prolog.load_ontology("this is not turtle", "text/turtle")


def test_time_limit_setting_is_short() -> None:
    assert QUERY_TIME_LIMIT <= 2.0  # keeps test_time_limit quick


def test_bearer_token(start_server) -> None:
    server = start_server(api_token="s3cret")
    with artprof.Prolog(server.url) as anonymous:
        assert anonymous.health()["status"] == "ok"  # /health needs no token
        with pytest.raises(artprof.UnauthorizedError) as info:
            anonymous.all_solutions("true")
        assert info.value.status_code == 401
    with artprof.Prolog(server.url, token="s3cret") as prolog:
        assert prolog.all_solutions("X = 1") == [{"X": 1}]
