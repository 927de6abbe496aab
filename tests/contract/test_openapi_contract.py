"""The committed OpenAPI document (client/openapi.json) is the API's contract.

It must equal what the app generates now, and be good enough to generate clients from:
an operationId on every operation, the one error model on every error response, an
example on every JSON request body, and valid OpenAPI by openapi-spec-validator.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from document_support import assert_committed_is_current

from artprof_server.api.openapi import openapi_document, render_document

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "client" / "openapi.json"
REGENERATE = "run `.venv/bin/python scripts/export_openapi.py` and commit client/openapi.json"
ERROR_REF = "#/components/schemas/ErrorBody"
METHODS = {"get", "put", "post", "delete", "patch", "head", "options", "trace"}

# The operation ids clients and docs refer to; renaming one breaks generated clients.
STABLE_IDS = {
    ("post", "/query"): "runQuery",
    ("post", "/queries"): "createQuery",
    ("post", "/queries/{query_id}/next"): "nextSolution",
    ("delete", "/queries/{query_id}"): "finishQuery",
    ("delete", "/queries"): "finishAllQueries",
    ("post", "/detections"): "postDetections",
    ("post", "/plans"): "createPlan",
    ("get", "/plans/{plan_id}/next"): "nextAction",
    ("post", "/plans/{plan_id}/actions/{step}/result"): "reportResult",
    ("get", "/operators"): "getOperators",
    ("get", "/similarity"): "getSimilarity",
    ("get", "/sparql"): "sparqlQuery",
    ("post", "/sparql"): "sparqlQueryPost",
    ("post", "/subscriptions"): "createSubscription",
    ("get", "/subscriptions/{subscription_id}/events"): "subscriptionEvents",
    ("delete", "/subscriptions/{subscription_id}"): "deleteSubscription",
}


@pytest.fixture(scope="module")
def live() -> dict[str, Any]:
    return openapi_document()


@pytest.fixture(scope="module")
def committed() -> dict[str, Any]:
    assert COMMITTED.exists(), f"client/openapi.json is missing: {REGENERATE}"
    return json.loads(COMMITTED.read_text(encoding="utf-8"))


def operations(spec: dict[str, Any]) -> Iterator[tuple[str, str, dict[str, Any]]]:
    for path, item in spec["paths"].items():
        for method, op in item.items():
            if method in METHODS:
                yield method, path, op


def test_committed_spec_is_current(live: dict[str, Any]) -> None:
    assert_committed_is_current(
        COMMITTED, render_document(live), "create_app().openapi()", REGENERATE
    )


def test_every_operation_has_a_readable_unique_operation_id(committed: dict[str, Any]) -> None:
    ids = [op.get("operationId") for _, _, op in operations(committed)]
    missing = [
        f"{m.upper()} {p}" for m, p, op in operations(committed) if not op.get("operationId")
    ]
    assert missing == []
    assert len(ids) == len(set(ids)), "operationIds must be unique"
    # lowerCamelCase: what FastAPI would make up (e.g. run_query_query_post) is not stable.
    odd = [i for i in ids if not re.fullmatch(r"[a-z][A-Za-z0-9]*", i or "")]
    assert odd == []


def test_stable_operation_ids(committed: dict[str, Any]) -> None:
    found = {(m, p): op["operationId"] for m, p, op in operations(committed)}
    assert {k: found.get(k) for k in STABLE_IDS} == STABLE_IDS


def test_every_error_response_uses_the_error_model(committed: dict[str, Any]) -> None:
    wrong = []
    for method, path, op in operations(committed):
        for status, response in op["responses"].items():
            if status.startswith("2"):
                continue
            schema = response.get("content", {}).get("application/json", {}).get("schema", {})
            if schema.get("$ref") != ERROR_REF:
                wrong.append(f"{method.upper()} {path} {status}")
    assert wrong == [], "document errors with error_responses(...) from schemas/common.py"
    # FastAPI's own 422 model must not leak in: our 422 bodies are ErrorBody.
    assert "HTTPValidationError" not in committed["components"]["schemas"]


def test_protected_operations_document_401(committed: dict[str, Any]) -> None:
    lacking = [
        f"{m.upper()} {p}"
        for m, p, op in operations(committed)
        if op.get("security") and "401" not in op["responses"]
    ]
    assert lacking == []


def test_operations_with_input_document_400_or_422(committed: dict[str, Any]) -> None:
    lacking = [
        f"{m.upper()} {p}"
        for m, p, op in operations(committed)
        if (op.get("parameters") or op.get("requestBody"))
        and not {"400", "422"} & set(op["responses"])
    ]
    assert lacking == []


def test_error_model_shape(committed: dict[str, Any]) -> None:
    schema = committed["components"]["schemas"]["ErrorBody"]
    assert set(schema["required"]) == {"error", "message"}
    assert set(schema["properties"]) == {"error", "message", "details", "status"}
    example = schema["examples"][0]
    assert {"line", "column"} <= set(example["details"]), "syntax errors carry line/column"


def test_every_json_request_body_has_an_example(committed: dict[str, Any]) -> None:
    lacking = []
    for method, path, op in operations(committed):
        for media, content in op.get("requestBody", {}).get("content", {}).items():
            is_json = media == "application/json" or media.endswith("+json")
            if is_json and "example" not in content and "examples" not in content:
                lacking.append(f"{method.upper()} {path} {media}")
    assert lacking == []


def test_request_examples_validate_against_their_schemas(committed: dict[str, Any]) -> None:
    """An example that the server would reject teaches clients the wrong thing."""
    from fastapi.testclient import TestClient

    from artprof_server.api.app import create_app
    from artprof_server.config import Settings

    with TestClient(create_app(Settings(query_time_limit=2.0))) as client:
        for method, path, op in operations(committed):
            content = op.get("requestBody", {}).get("content", {})
            example = content.get("application/json", {}).get("example")
            if example is None or "{" in path:
                continue
            reply = client.request(method, path, json=example)
            assert reply.status_code != 422, (method, path, reply.text)


def test_spec_is_valid_openapi(committed: dict[str, Any]) -> None:
    validator = pytest.importorskip(
        "openapi_spec_validator", reason="openapi-spec-validator is a dev dependency"
    )
    validator.validate(committed)
