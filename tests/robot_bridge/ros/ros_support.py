"""Real ROS 1 for the tests and bench/bench_ros.py: ROS's Python venv, a master, the node.

ROS 1 comes from Debian and is built for Debian's ``/usr/bin/python3``; the tests run in
the project's own venv (another Python). So, as the README tells users to do, the node
and every ROS caller run in a venv made with ``/usr/bin/python3 -m venv
--system-site-packages`` (rospy and genpy from Debian) with the project installed on top
(``--no-deps`` plus the client's own dependencies: the node needs no server code). The
venv is cached under ``.ci-cache/ros-venv`` and rebuilt when pyproject.toml changes.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import time
import tomllib
import xmlrpc.client
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from live_server import free_port

REPO = Path(__file__).resolve().parents[3]
CACHE = Path(os.environ.get("ARTPROF_CI_CACHE", REPO / ".ci-cache"))
ROS_PYTHON = Path("/usr/bin/python3")
CALLER = Path(__file__).with_name("ros_calls.py")
CLIENT_DEPENDENCIES = ("httpx", "websockets")
"""The client's and the node's own dependencies (pinned as in pyproject.toml)."""


def _client_requirements() -> list[str]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    wanted = []
    for requirement in project["dependencies"]:
        name = re.split(r"[<>=!~\[ ]", requirement, maxsplit=1)[0]
        if name in CLIENT_DEPENDENCIES:
            wanted.append(requirement)
    return wanted


def ros_venv() -> Path:
    """The ROS venv's python (made on first use; rebuilt when the project's metadata
    changes)."""
    venv = CACHE / "ros-venv"
    python = venv / "bin" / "python"
    stamp = venv / "artprof-stamp"
    key = hashlib.sha256(
        (REPO / "pyproject.toml").read_bytes()
        + (REPO / "setup.py").read_bytes()
        + str(REPO).encode()
    ).hexdigest()
    if stamp.exists() and stamp.read_text() == key and python.exists():
        return python
    shutil.rmtree(venv, ignore_errors=True)
    venv.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([str(ROS_PYTHON), "-m", "venv", "--system-site-packages", str(venv)], check=True)
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run([*pip, *_client_requirements()], check=True)
    subprocess.run([*pip, "--no-deps", "-e", str(REPO)], check=True)
    stamp.write_text(key)
    return python


def ros_environment(master_uri: str, ros_home: Path, msg_cache: Path) -> dict[str, str]:
    """The environment of every ROS process of a test: loopback only, a private ROS_HOME,
    one message cache, and the generated messages importable (as an unchanged ROS
    program needs them: ``import json_prolog_msgs``)."""
    env = {
        key: value
        for key, value in os.environ.items()
        if not key.startswith(("ROS_", "PYTHON", "VIRTUAL_ENV")) and key != "ARTPROF_TOKEN"
    }
    env.update(
        ROS_MASTER_URI=master_uri,
        ROS_IP="127.0.0.1",
        ROS_HOME=str(ros_home),
        ARTPROF_ROS_MSG_CACHE=str(msg_cache),
        PYTHONUNBUFFERED="1",
    )
    return env


def generated_messages(python: Path, env: Mapping[str, str]) -> str:
    """Generate the message modules (once per cache) and return their folder."""
    done = subprocess.run(
        [str(python), "-m", "artprof_bridge.ros.messages"],
        env=dict(env),
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"message generation failed: {done.stderr}")
    return done.stdout.strip()


def _master_proxy(uri: str) -> xmlrpc.client.ServerProxy:
    return xmlrpc.client.ServerProxy(uri)


def wait_for_services(uri: str, names: Sequence[str], timeout: float = 60.0) -> None:
    """Until every service is registered with the master at ``uri``."""
    deadline = time.monotonic() + timeout
    missing = list(names)
    while time.monotonic() < deadline:
        try:
            _, _, state = _master_proxy(uri).getSystemState("/artprof_tests")
        except OSError:
            time.sleep(0.1)
            continue
        registered = {name for name, _ in state[2]}
        missing = [name for name in names if name not in registered]
        if not missing:
            return
        time.sleep(0.1)
    raise RuntimeError(f"services never registered: {missing}")


@contextmanager
def ros_master(ros_home: Path) -> Iterator[str]:
    """``rosmaster --core`` on a free loopback port; yields its URI."""
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    env = ros_environment(uri, ros_home, ros_home / "msgs")
    process = subprocess.Popen(
        ["rosmaster", "--core", "-p", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                code, _, _ = _master_proxy(uri).getSystemState("/artprof_tests")
                if code == 1:
                    break
            except OSError:
                pass
            if process.poll() is not None or time.monotonic() > deadline:
                stderr = process.stderr.read().decode() if process.stderr else ""
                raise RuntimeError(f"rosmaster did not start: {stderr}")
            time.sleep(0.05)
        yield uri
    finally:
        stop(process)


def stop(process: subprocess.Popen[Any], timeout: float = 10.0) -> None:
    """SIGINT (what ROS nodes shut down on), then SIGKILL if it lingers."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout)


NODE_SERVICES = (
    "/json_prolog/simple_query",
    "/json_prolog/next_solution",
    "/json_prolog/finish",
    "/rosprolog/query",
    "/rosprolog/next_solution",
    "/rosprolog/finish",
    "/artprof/create_plan",
    "/artprof/next_action",
    "/artprof/report_result",
    "/artprof/detection_stats",
)


class RosNode:
    """A running ``artprof-ros``; ``log()`` is what it printed so far."""

    def __init__(self, process: subprocess.Popen[Any], log_path: Path) -> None:
        self.process = process
        self.log_path = log_path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")


@contextmanager
def artprof_ros(
    python: Path,
    env: Mapping[str, str],
    server_url: str,
    args: Sequence[str] = (),
    *,
    log_path: Path,
    services: Sequence[str] = NODE_SERVICES,
) -> Iterator[RosNode]:
    """``artprof-ros`` in the ROS venv, until its services are registered."""
    script = python.parent / "artprof-ros"
    with log_path.open("wb") as log:
        process = subprocess.Popen(
            [str(script), "--server", server_url, *args],
            env=dict(env),
            stdout=log,
            stderr=subprocess.STDOUT,
            # Not a session of its own: on a loaded machine Linux's autogroup scheduler
            # gives a new session its own share, which made each service call 4-7x
            # slower in bench_ros.py (9-14 ms instead of 2 ms).
        )
    node = RosNode(process, log_path)
    try:
        try:
            wait_for_services(env["ROS_MASTER_URI"], services)
        except RuntimeError as exc:
            raise RuntimeError(f"{exc}; artprof-ros said:\n{node.log()}") from None
        yield node
    finally:
        stop(process)


def run_caller(
    python: Path, env: Mapping[str, str], scenario: str, payload: Any = None, timeout: float = 120
) -> Any:
    """Run one scenario of ros_calls.py (a separate ROS process using rospy) and return
    the JSON it printed last."""
    done = subprocess.run(
        [str(python), str(CALLER), scenario, json.dumps(payload)],
        env=dict(env),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    if done.returncode != 0:
        raise AssertionError(
            f"ros_calls.py {scenario} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
        )
    return json.loads(done.stdout.strip().splitlines()[-1])


def python_version_of(python: Path) -> str:
    return subprocess.run(
        [str(python), "-c", "import sys; print(sys.version.split()[0])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()


__all__ = [
    "NODE_SERVICES",
    "REPO",
    "RosNode",
    "artprof_ros",
    "free_port",
    "generated_messages",
    "python_version_of",
    "ros_environment",
    "ros_master",
    "ros_venv",
    "run_caller",
    "stop",
    "wait_for_services",
]
