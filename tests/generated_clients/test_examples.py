"""The hand-written examples of client/examples/ run against a real server and print
what their comments promise: curl.sh (bash + curl + python3) and fetch.mjs (Node fetch)."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest
from generated_support import EXAMPLES
from live_server import LiveServer

FRUITS = "Apple Banana Orange Watermelon"


def run(cmd: list[str]) -> dict[str, str]:
    done = subprocess.run(
        cmd, capture_output=True, text=True, timeout=60, env={**os.environ, "ARTPROF_TOKEN": ""}
    )
    assert done.returncode == 0, f"{cmd}:\n{done.stdout}\n{done.stderr}"
    return dict(line.split(": ", 1) for line in done.stdout.splitlines() if ": " in line)


def check_shared(lines: dict[str, str]) -> None:
    assert lines["health"] == "ok"
    assert lines["one-shot"] == "Apple Banana Fruit Orange Watermelon"
    assert lines["incremental"].endswith("solutions=a b c finished=1")
    assert lines["error"].startswith("syntax_error")
    assert lines["error"].endswith("line=1 column=13")
    assert lines["sparql"] == FRUITS


def test_curl_example(server: LiveServer) -> None:
    if shutil.which("curl") is None:
        pytest.skip("curl is not installed")
    check_shared(run(["bash", str(EXAMPLES / "curl.sh"), server.url]))


def test_fetch_example(server: LiveServer) -> None:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    lines = run([node, str(EXAMPLES / "fetch.mjs"), server.url])
    check_shared(lines)
    assert "http=400" in lines["error"]
    assert lines["detections"] == "apple_1:Apple:new perceptions=1"


def test_events_example(server: LiveServer) -> None:
    """events.mjs: the /events WebSocket (Node 20 needs --experimental-websocket) and
    the Server-Sent Events stream read with fetch."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    lines = run([node, "--experimental-websocket", str(EXAMPLES / "events.mjs"), server.url])
    assert lines["ws-subscribed"] == "holds=false"
    apple = lines["ws-added"]
    assert apple.startswith("http://artprof.org/kb/object/Apple_")
    assert lines["ws-removed"] == apple
    assert lines["sse"] == "holds=true ended=true"
