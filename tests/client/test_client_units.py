"""Client logic that needs no server: error mapping, term formatting, request building."""

from __future__ import annotations

import pytest

import artprof
from artprof import _base
from artprof._exceptions import error_from_response
from artprof._format import format_table, format_term, shorten_iri

XSD = "http://www.w3.org/2001/XMLSchema#"
PREFIXES = {"xsd": XSD, "ex": "http://example.org/", "exk": "http://example.org/kb#"}


def body(code: str, message: str = "m", **details: object) -> dict[str, object]:
    return {"error": code, "message": message, "details": details}


@pytest.mark.parametrize(
    ("status", "code", "cls"),
    [
        (400, "syntax_error", artprof.PrologSyntaxError),
        (400, "unknown_predicate", artprof.UnknownPredicateError),
        (400, "unknown_prefix", artprof.UnknownPrefixError),
        (400, "invalid_term", artprof.InvalidTermError),
        (400, "ontology_error", artprof.OntologyError),
        (400, "invalid_input", artprof.InvalidInputError),
        (422, "validation_error", artprof.ValidationError),
        (400, "time_limit_exceeded", artprof.QueryTimeoutError),
        (400, "resource_limit_exceeded", artprof.ResourceLimitError),
        (400, "type_error", artprof.PrologTypeError),
        (400, "instantiation_error", artprof.InstantiationError),
        (400, "evaluation_error", artprof.EvaluationError),
        (400, "query_failed", artprof.QueryError),
        (502, "perception_unavailable", artprof.PerceptionUnavailableError),
        (404, "not_found", artprof.NotFoundError),
        (404, "WRONG_ID", artprof.WrongQueryIdError),
        (409, "conflict", artprof.ConflictError),
        (409, "query_id_in_use", artprof.QueryIdInUseError),
        (401, "unauthorized", artprof.UnauthorizedError),
    ],
)
def test_codes_map_to_classes(status: int, code: str, cls: type[Exception]) -> None:
    error = error_from_response(status, body(code, "what went wrong"))
    assert type(error) is cls
    assert isinstance(error, artprof.PrologException)
    assert (error.code, error.message, error.status_code) == (code, "what went wrong", status)


@pytest.mark.parametrize(
    ("status", "cls"),
    [
        (400, artprof.InvalidInputError),
        (401, artprof.UnauthorizedError),
        (404, artprof.NotFoundError),
        (405, artprof.PrologException),
        (409, artprof.ConflictError),
        (422, artprof.ValidationError),
        (500, artprof.ServerError),
        (503, artprof.ServerError),
    ],
)
def test_unknown_code_falls_back_by_status(status: int, cls: type[Exception]) -> None:
    error = error_from_response(status, body("brand_new_code"))
    assert type(error) is cls
    assert error.code == "brand_new_code"


def test_non_json_error_body() -> None:
    error = error_from_response(502, "Bad Gateway")
    assert type(error) is artprof.ServerError
    assert error.message == "Bad Gateway"
    assert error.code == "server_error"


def test_syntax_error_attributes() -> None:
    error = error_from_response(400, body("syntax_error", "unexpected ')'", line=2, column=7))
    assert isinstance(error, artprof.PrologSyntaxError)
    assert (error.line, error.column) == (2, 7)


def test_unknown_predicate_attribute() -> None:
    error = error_from_response(400, body("unknown_predicate", "x", predicate="foo/2"))
    assert isinstance(error, artprof.UnknownPredicateError)
    assert error.predicate == "foo/2"


def test_validation_errors_list() -> None:
    errors = [{"loc": ["body", "query"], "msg": "Field required", "type": "missing"}]
    error = error_from_response(422, body("validation_error", "bad", errors=errors))
    assert isinstance(error, artprof.ValidationError)
    assert error.errors == errors


def test_query_finished_is_a_wrong_id() -> None:
    assert issubclass(artprof.QueryFinishedError, artprof.WrongQueryIdError)
    assert issubclass(artprof.ConnectionFailed, artprof.TransportError)


def test_public_names() -> None:
    for name in artprof.__all__:
        assert hasattr(artprof, name), name
    assert artprof.__version__


@pytest.mark.parametrize(
    ("value", "text"),
    [
        ("abc", "abc"),
        ("Abc", "'Abc'"),
        ("hello world", "'hello world'"),
        ("it's", "'it\\'s'"),
        ("[]", "[]"),
        (42, "42"),
        (0.08, "0.08"),
        (True, "true"),
        ([1, "a", [2]], "[1,a,[2]]"),
        ({"term": ["f", "a", 1]}, "f(a,1)"),
        ({"term": ["point"]}, "point"),
        (XSD + "double", "xsd:double"),
        ("http://example.org/kb#Cup", "exk:Cup"),
        ("http://other.org/x", "'http://other.org/x'"),
        ("_:b0", "_:b0"),
        (
            {"term": ["literal", {"term": ["type", XSD + "double", 0.08]}]},
            "literal(type(xsd:double,0.08))",
        ),
    ],
)
def test_format_term(value: object, text: str) -> None:
    assert format_term(value, PREFIXES) == text


def test_shorten_prefers_longest_namespace() -> None:
    assert shorten_iri("http://example.org/kb#Cup", PREFIXES) == "exk:Cup"
    assert shorten_iri("http://example.org/a/b", PREFIXES) is None  # local has '/'


def test_format_table_aligns_columns() -> None:
    table = format_table([{"X": "a", "Y": 1}, {"X": "longer", "Y": 22}])
    assert table.splitlines() == ["X       Y", "------  --", "a       1", "longer  22"]


def test_triple_json_forms() -> None:
    assert _base.triple_json(("ex:s", "ex:p", "ex:o")) == {
        "subject": "ex:s",
        "predicate": "ex:p",
        "object": "ex:o",
    }
    assert _base.triple_json({"subject": "s", "predicate": "p", "object": 0.5})["object"] == {
        "value": "0.5",
        "datatype": XSD + "double",
    }
    assert _base.object_json(True) == {"value": "true", "datatype": XSD + "boolean"}
    assert _base.object_json({"value": "Tasse", "lang": "de"}) == {"value": "Tasse", "lang": "de"}
    with pytest.raises(ValueError):
        _base.object_json({"value": "x", "datatype": "xsd:string", "lang": "en"})
    with pytest.raises(ValueError):
        _base.triple_json(("only", "two"))  # type: ignore[arg-type]


def test_limits_and_chunk_size_are_checked() -> None:
    with pytest.raises(ValueError):
        _base.run_query("true", 0)
    with pytest.raises(ValueError):
        artprof.Prolog(chunk_size=0)


def test_connection_failed_without_server() -> None:
    # Port 1 on loopback: nothing listens there.
    with (
        artprof.Prolog("http://127.0.0.1:1", timeout=2.0) as prolog,
        pytest.raises(artprof.ConnectionFailed) as info,
    ):
        prolog.health()
    assert info.value.status_code is None
    assert info.value.code == "connection_failed"


def test_client_does_not_import_the_server() -> None:
    import subprocess
    import sys

    code = (
        "import sys, artprof, artprof.cli; "
        "bad = [m for m in sys.modules if m.startswith('artprof_server')]; "
        "sys.exit(1 if bad else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
