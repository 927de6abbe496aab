"""Settings: one object, ARTPROF_* variables, validated at start."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from pydantic import ValidationError

from artprof_server.config import Settings


def test_environment_variables_are_read(monkeypatch) -> None:
    monkeypatch.setenv("ARTPROF_PORT", "9123")
    monkeypatch.setenv("ARTPROF_QUERY_TIME_LIMIT", "0.5")
    monkeypatch.setenv("ARTPROF_ONTOLOGY", "[]")
    settings = Settings()
    assert (settings.port, settings.query_time_limit, settings.ontology) == (9123, 0.5, [])


@pytest.mark.parametrize(
    ("field", "value"),
    [("port", 70000), ("query_time_limit", 0), ("store", "postgres"), ("ontology", ["/no/such"])],
)
def test_bad_values_are_refused(field: str, value: object) -> None:
    with pytest.raises(ValidationError) as info:
        Settings(**{field: value})
    assert field in str(info.value)


def test_server_refuses_to_start_on_bad_settings() -> None:
    env = {**os.environ, "ARTPROF_PORT": "not-a-port"}
    result = subprocess.run(
        [sys.executable, "-m", "artprof_server.main"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2
    assert "port" in result.stderr and "invalid settings" in result.stderr


def test_server_refuses_to_start_on_a_broken_rule_file(tmp_path) -> None:
    rules = tmp_path / "broken.pl"
    rules.write_text("ok(1).\nbroken(X :- .\n")
    result = subprocess.run(
        [sys.executable, "-m", "artprof_server.main", "--rules", str(rules)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2
    assert "broken.pl" in result.stderr and "line 2" in result.stderr
