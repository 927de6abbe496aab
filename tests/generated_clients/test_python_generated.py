"""openapi-python-client generates a client from client/openapi.json (in its own venv:
it pins an older httpx), and client/examples/generated_python.py drives a real server
with it, in this project's environment: a query stepped, detections, a plan to done."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from types import ModuleType

import pytest
from generated_support import EXAMPLES, ROOT, check_common_steps, load_generate_clients, run_program
from live_server import LiveServer

# Operations the generator cannot express (a text/plain or image/png body only); it says
# so and leaves them out. Everything else must be generated.
NOT_GENERATED = {"loadRules", "putStepPicture"}


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    generate = load_generate_clients()
    try:
        return generate.generate_python(tmp_path_factory.mktemp("python-client"))
    except generate.ToolUnavailable as exc:
        pytest.skip(f"openapi-python-client cannot be installed: {exc}")


def _snake(name: str) -> str:
    return "".join(f"_{c.lower()}" if c.isupper() else c for c in name)


def test_every_operation_is_generated(generated: Path) -> None:
    spec = json.loads((ROOT / "client" / "openapi.json").read_text())
    package = generated / "artprof_api_client" / "api"
    modules = {p.stem for p in package.rglob("*.py")}
    ids = {op["operationId"] for item in spec["paths"].values() for op in item.values()}
    assert {i for i in ids if _snake(i) not in modules} == NOT_GENERATED


def test_generated_client_against_a_real_server(generated: Path, server: LiveServer) -> None:
    env = {**os.environ, "PYTHONPATH": str(generated)}
    steps = run_program(
        [sys.executable, str(EXAMPLES / "generated_python.py"), server.url], env=env
    )
    check_common_steps(steps)


def test_generated_models_import_in_this_environment(generated: Path) -> None:
    """The generated package works with the project's httpx, not only the generator's."""
    sys.path.insert(0, str(generated))
    try:
        client: ModuleType = __import__("artprof_api_client")
        models: ModuleType = __import__("artprof_api_client.models", fromlist=["ErrorBody"])
    finally:
        sys.path.remove(str(generated))
    error = models.ErrorBody.from_dict(
        {"error": "syntax_error", "message": "m", "details": {"line": 1, "column": 2}}
    )
    assert error.details.to_dict() == {"line": 1, "column": 2}
    assert client.Client(base_url="http://127.0.0.1:1").get_httpx_client() is not None
