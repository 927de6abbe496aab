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
    assert "invalid settings" in result.stderr
    # the variable a user sets, not the Python field name (issue 16)
    assert "ARTPROF_PORT: Input should be a valid integer" in result.stderr
    assert "not-a-port" not in result.stderr  # values are not echoed (they may be secrets)


@pytest.mark.parametrize(
    ("variable", "value", "expected"),
    [
        (
            "ARTPROF_QUERY_TIME_LIMIT",
            "0",
            "ARTPROF_QUERY_TIME_LIMIT: Input should be greater than 0",
        ),
        ("ARTPROF_ONTOLOGY", '["/no/such"]', "ARTPROF_ONTOLOGY: no such file or folder: /no/such"),
        ("ARTPROF_ONTOLOGY", "not json", "ARTPROF_ONTOLOGY: cannot be parsed"),
        ("ARTPROF_STORE", "disk", "set ARTPROF_STORE_PATH"),
    ],
)
def test_settings_errors_name_the_variable(variable: str, value: str, expected: str) -> None:
    env = {**os.environ, variable: value}
    result = subprocess.run(
        [sys.executable, "-m", "artprof_server.main"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2
    assert expected in result.stderr, result.stderr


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


def test_tokens_are_a_json_object_of_roles(monkeypatch) -> None:
    monkeypatch.setenv("ARTPROF_TOKENS", '{"reader-secret": "read", "robot-secret": "write"}')
    monkeypatch.setenv("ARTPROF_API_TOKEN", "admin-secret")
    settings = Settings()
    assert {t: r.value for t, r in settings.token_roles().items()} == {
        "reader-secret": "read",
        "robot-secret": "write",
        "admin-secret": "admin",  # ARTPROF_API_TOKEN stays, as one admin token
    }
    assert "secret" not in repr(settings) and "secret" not in str(settings)


@pytest.mark.parametrize(
    "value", ['{"hidden-secret": "root"}', '["hidden-secret"]', '{"hidden-secret": "read"']
)
def test_a_bad_token_table_is_refused_without_naming_a_token(monkeypatch, value: str) -> None:
    monkeypatch.setenv("ARTPROF_TOKENS", value)
    with pytest.raises(Exception) as info:  # ValidationError, or SettingsError for bad JSON
        Settings()
    assert "tokens" in str(info.value)
    assert "hidden-secret" not in str(info.value) and "hidden-secret" not in repr(info.value)


@pytest.mark.parametrize("host", ["127.0.0.1", "::1", "localhost", "127.0.0.2"])
def test_loopback_hosts_need_no_token(host: str) -> None:
    assert Settings(host=host).host == host


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "robot.local"])
def test_other_hosts_need_a_token_or_an_explicit_setting(host: str) -> None:
    with pytest.raises(ValidationError) as info:
        Settings(host=host)
    assert "ARTPROF_ALLOW_OPEN_NETWORK" in str(info.value)
    assert Settings(host=host, tokens={"t": "read"}).host == host
    assert Settings(host=host, api_token="t").host == host
    assert Settings(host=host, allow_open_network=True).host == host


def test_server_refuses_to_listen_openly_without_a_token() -> None:
    env = {
        **os.environ,
        "ARTPROF_HOST": "0.0.0.0",
        "ARTPROF_TOKENS": '{"not-printed-secret": "nobody"}',
    }
    result = subprocess.run(
        [sys.executable, "-m", "artprof_server.main"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2 and "invalid settings" in result.stderr
    assert "not-printed-secret" not in result.stderr + result.stdout
    env["ARTPROF_TOKENS"] = "{}"
    result = subprocess.run(
        [sys.executable, "-m", "artprof_server.main"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2 and "ARTPROF_ALLOW_OPEN_NETWORK" in result.stderr
