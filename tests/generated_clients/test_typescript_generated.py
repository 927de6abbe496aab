"""openapi-typescript generates types from client/openapi.json, client/examples/ts/demo.ts
(openapi-fetch calls) is compiled with ``tsc --strict`` against them, and run by Node
against a real server: a query stepped, a syntax error, detections, a plan to done."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from generated_support import check_common_steps, load_generate_clients, run_program
from live_server import LiveServer


@pytest.fixture(scope="module")
def demo_js(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("node") is None:
        pytest.skip("node is not installed (needed to run the TypeScript client)")
    generate = load_generate_clients()
    try:
        return generate.generate_typescript(tmp_path_factory.mktemp("ts-client"))
    except generate.ToolUnavailable as exc:
        pytest.skip(f"openapi-typescript/openapi-fetch/typescript cannot be installed: {exc}")


def test_generated_types_compile_strict(demo_js: Path) -> None:
    schema = (demo_js.parents[1] / "schema.d.ts").read_text()
    for operation in ("createQuery", "nextSolution", "postDetections", "reportResult"):
        assert f"{operation}: {{" in schema, operation
    assert demo_js.exists()


def test_typescript_client_against_a_real_server(demo_js: Path, server: LiveServer) -> None:
    node = shutil.which("node")
    assert node is not None
    steps = run_program([node, str(demo_js), server.url])
    check_common_steps(steps)
    assert steps["error"]["http"] == 400
