"""Fixtures of the ROS tests: ROS's Python venv, a real master, the server, artprof-ros.

Everything is real: ``rosmaster --core`` on a free loopback port, the server on a real
uvicorn, ``artprof-ros`` and every ROS caller as separate processes of ROS's Python.
Outside CI the tests skip when ROS is not installed (scripts/system_packages.txt lists
the Debian packages); in CI they fail instead.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from live_server import LiveServer, running_server
from ros_support import (
    ROS_PYTHON,
    RosNode,
    artprof_ros,
    generated_messages,
    ros_environment,
    ros_master,
    ros_venv,
)
from system_requirements import require_path, require_program

from artprof_server.config import Settings

LABELS = ["apple", "bowl", "plate", "", "box"]
"""Class ids 0..4 of the detector the tests pretend to be (id 3 has no label)."""


@pytest.fixture(scope="session")
def ros_python() -> Path:
    require_program("rosmaster", "python3-rosmaster")
    require_path(str(ROS_PYTHON), "python3")
    for module, package in (
        ("rospy", "python3-rospy"),
        ("genpy", "python3-genpy"),
        ("geometry_msgs", "python3-geometry-msgs"),
        ("sensor_msgs", "python3-sensor-msgs"),
    ):
        require_path(f"/usr/lib/python3/dist-packages/{module}", package)
    for package in ("std_msgs", "geometry_msgs", "sensor_msgs"):
        require_path(f"/usr/share/{package}/msg", "ros-" + package.replace("_", "-"))
    return ros_venv()


@pytest.fixture(scope="session")
def msg_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("ros-msgs")


@pytest.fixture(scope="module")
def ros_home(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("ros-home")


@pytest.fixture(scope="module")
def master(ros_python: Path, ros_home: Path) -> Iterator[str]:
    with ros_master(ros_home) as uri:
        yield uri


@pytest.fixture(scope="module")
def ros_env(ros_python: Path, master: str, ros_home: Path, msg_cache: Path) -> dict[str, str]:
    """The environment of a ROS program: master, ROS_IP, and the generated messages on
    PYTHONPATH (as the README tells users to set it)."""
    env = ros_environment(master, ros_home, msg_cache)
    env["PYTHONPATH"] = generated_messages(ros_python, env)
    return env


@pytest.fixture(scope="module")
def ros_server() -> Iterator[LiveServer]:
    with running_server(Settings(query_time_limit=5.0)) as live:
        yield live


@pytest.fixture(scope="module")
def labels_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("labels") / "labels.txt"
    path.write_text("\n".join(LABELS) + "\n")
    return path


@pytest.fixture(scope="module")
def node(
    ros_python: Path,
    ros_env: dict[str, str],
    ros_server: LiveServer,
    labels_file: Path,
    ros_home: Path,
) -> Iterator[RosNode]:
    with artprof_ros(
        ros_python,
        ros_env,
        ros_server.url,
        ["--labels", str(labels_file)],
        log_path=ros_home / "artprof-ros.log",
    ) as running:
        yield running
