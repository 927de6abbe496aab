# syntax=docker/dockerfile:1
# ARTProF on ROS 1 (artprof-ros): the node offering json_prolog's services, the detection
# topic and the plan services, talking to the server over HTTP. ROS 1 comes from Debian
# (bookworm packages it for its own python3), so this image is Debian's, not python:slim:
# a venv made with --system-site-packages sees rospy/genpy and holds the project.
# Build from the repository root:
#   docker build -f docker/ros.Dockerfile -t artprof-ros .
# Run: docker run --rm -e ROS_MASTER_URI=http://MASTER:11311 artprof-ros \
#        --server http://HOST:8000 --labels /labels.txt
# The same image runs the master: docker run --entrypoint rosmaster artprof-ros --core

# --- builder: the project's wheel and its client dependencies' wheels ------------------
FROM debian:bookworm-slim AS builder

# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3-venv python3-pip \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /src
# The context is the repository root; docker/ros.Dockerfile.dockerignore trims it.
COPY . .
# The node needs only the client's dependencies (httpx, websockets), not the server's.
RUN python3 -m venv /opt/build \
    && /opt/build/bin/pip wheel --no-cache-dir --no-deps --wheel-dir /wheels . \
    && /opt/build/bin/pip wheel --no-cache-dir --wheel-dir /wheels "httpx>=0.27" "websockets>=12"

# --- runtime: Debian's ROS 1 plus the wheels, no compilers ----------------------------
FROM debian:bookworm-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/artprof/bin:$PATH \
    ROS_HOME=/home/artprof/.ros \
    ARTPROF_ROS_MSG_CACHE=/opt/artprof/msgs

# The packages of scripts/system_packages.txt's ROS block.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
       python3-rospy python3-rosmaster python3-genpy python3-genmsg \
       ros-std-msgs python3-std-msgs ros-geometry-msgs python3-geometry-msgs \
       ros-sensor-msgs python3-sensor-msgs python3-venv \
    && rm -rf /var/lib/apt/lists/*

RUN groupadd --system --gid 10001 artprof \
    && useradd --system --uid 10001 --gid artprof --no-log-init --create-home \
       --home-dir /home/artprof --shell /usr/sbin/nologin artprof

# ROS's Python and the project meet here: Debian's python3 with its rospy, plus the
# project (without the server's dependencies) from the builder's wheels only. The
# message types are generated now, at build, into ARTPROF_ROS_MSG_CACHE.
# hadolint ignore=DL3013
RUN --mount=type=bind,from=builder,source=/wheels,target=/wheels \
    python3 -m venv --system-site-packages /opt/artprof \
    && /opt/artprof/bin/pip install --no-cache-dir --no-index --find-links=/wheels httpx websockets \
    && /opt/artprof/bin/pip install --no-cache-dir --no-index --find-links=/wheels --no-deps artprof \
    && /opt/artprof/bin/python -m artprof_bridge.ros.messages

USER 10001:10001
WORKDIR /home/artprof
# No EXPOSE: ROS picks the node's ports; the master (same image) listens on 11311.

ENTRYPOINT ["artprof-ros"]
CMD ["--help"]
