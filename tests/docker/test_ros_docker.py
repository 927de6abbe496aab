"""Static checks of the ROS parts of docker/: the compose profile ``ros`` through the
real compose CLI and docker/ros.Dockerfile through hadolint and by reading it.

The ROS image is Debian's (ROS 1 is packaged for Debian's python3), so the python:slim
rules of test_docker_files.py (no apt in the final stage) do not apply to it; the rest
do: builder + runtime, wheels only from the builder, no compilers, non-root, the console
script as entrypoint, pip without caches.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
from test_docker_files import (
    COMPILERS,
    COMPOSE_FILE,
    DOCKER,
    ROOT,
    compose_cli,  # noqa: F401  (a fixture)
    compose_config,
    exec_form,
    hadolint,  # noqa: F401  (a fixture)
    hadolint_config,  # noqa: F401  (a fixture)
    parse_dockerfile,
    run_hadolint,
)

ROS_DOCKERFILE = DOCKER / "ros.Dockerfile"


def system_packages() -> set[str]:
    lines = (ROOT / "scripts" / "system_packages.txt").read_text().splitlines()
    return {line.split("#")[0].strip() for line in lines} - {""}


@pytest.fixture(scope="module")
def ros_compose(compose_cli: str) -> dict:  # noqa: F811
    result = compose_config(compose_cli, COMPOSE_FILE, COMPOSE_PROFILES="ros")
    assert result.config is not None, result.stderr
    assert "warn" not in result.stderr.lower(), result.stderr
    return result.config


def test_the_ros_profile_adds_a_master_and_the_node(ros_compose: dict) -> None:
    services = ros_compose["services"]
    assert {"server", "rosmaster", "ros"} <= set(services)
    master, node = services["rosmaster"], services["ros"]
    for service in (master, node):
        assert service["profiles"] == ["ros"]
        assert service["build"]["dockerfile"] == "docker/ros.Dockerfile"
        assert Path(service["build"]["context"]) == ROOT
    assert master["entrypoint"] == ["rosmaster"] and master["command"] == ["--core", "-p", "11311"]
    assert master["environment"]["ROS_HOSTNAME"] == "rosmaster"
    assert node["depends_on"]["server"]["condition"] == "service_healthy"
    assert "rosmaster" in node["depends_on"]
    assert node["environment"]["ROS_MASTER_URI"] == "http://rosmaster:11311"
    command = node["command"]
    assert command[command.index("--server") + 1] == "http://server:8000"
    labels = {v["target"]: v for v in node["volumes"]}[command[command.index("--labels") + 1]]
    assert labels["read_only"] is True and Path(labels["source"]).is_file()
    # not part of the default profile
    assert not set(services["server"].get("profiles", []))


def test_the_default_profile_has_no_ros(compose_cli: str) -> None:  # noqa: F811
    result = compose_config(compose_cli, COMPOSE_FILE)
    assert result.config is not None, result.stderr
    assert not {"rosmaster", "ros"} & set(result.config["services"])


def test_the_labels_file_is_overridable(compose_cli: str, tmp_path: Path) -> None:  # noqa: F811
    mine = tmp_path / "labels.txt"
    mine.write_text("mug\n")
    result = compose_config(compose_cli, COMPOSE_FILE, COMPOSE_PROFILES="ros", ROS_LABELS=str(mine))
    assert result.config is not None, result.stderr
    volumes = result.config["services"]["ros"]["volumes"]
    assert [Path(v["source"]) for v in volumes] == [mine]


def test_hadolint_ros_dockerfile(hadolint: str, hadolint_config: Path) -> None:  # noqa: F811
    returncode, findings, stderr = run_hadolint(hadolint, [ROS_DOCKERFILE], hadolint_config)
    serious = [f for f in findings if f.get("level") in {"error", "warning"}]
    assert not serious, serious
    assert returncode == 0, stderr


def test_ros_image_promises() -> None:
    stages = parse_dockerfile(ROS_DOCKERFILE)
    assert len(stages) == 2 and stages[0].alias == "builder"
    assert all(stage.base == "debian:bookworm-slim" for stage in stages)
    assert "pip wheel" in " ".join(stages[0].args("RUN"))
    final = stages[-1]
    runs = final.args("RUN")
    for args in runs:
        assert not COMPILERS.search(args), args
        for command in re.split(r"&&|;", args):
            if re.search(r"\bpip3?\s+(install|wheel)\b", command):
                assert "--no-cache-dir" in command and "--no-index" in command, command
    installs = [a for a in runs if "pip install" in a]
    assert len(installs) == 1 and "from=builder" in installs[0]
    assert "--system-site-packages" in installs[0]
    assert "artprof_bridge.ros.messages" in installs[0]  # types generated at build
    apt = " ".join(a for a in runs if "apt-get install" in a)
    ros_block = {
        p for p in system_packages() if p.startswith(("python3-ros", "python3-gen", "ros-"))
    }
    assert ros_block and all(package in apt.split() for package in ros_block), ros_block
    users = final.args("USER")
    assert users and users[-1].split(":")[0] == "10001"
    assert re.search(r"useradd\b.*--uid 10001\b", " ".join(runs))
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert exec_form(final.args("ENTRYPOINT")[-1]) == ["artprof-ros"]
    assert "artprof-ros" in scripts


def test_ros_dockerignore_is_the_others() -> None:
    texts = {
        (DOCKER / f"{n}.Dockerfile.dockerignore").read_text() for n in ("server", "bridge", "ros")
    }
    assert len(texts) == 1
