# syntax=docker/dockerfile:1
# ARTProF robot bridge (artprof-bridge): the pybullet simulation that talks to the server
# through the client. Build from the repository root:
#   docker build -f docker/bridge.Dockerfile -t artprof-bridge .
# Run: docker run --rm artprof-bridge --server http://HOST:8000 --scene scene1
# (ARTPROF_SERVER / ARTPROF_TOKEN are read as by the artprof client). With no arguments
# the image prints the bridge's usage: it needs to be told where the server is.

# --- builder: compilers live here only -------------------------------------------------
FROM python:3.11-slim AS builder

# Build tools for any dependency that has no wheel for this platform (pybullet, numpy
# and matplotlib have manylinux wheels for 3.11, so normally none is compiled).
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /src
# The context is the repository root; docker/bridge.Dockerfile.dockerignore trims it.
COPY . .
# A wheelhouse: the project's wheel with the sim extra, and every dependency's wheel.
RUN pip wheel --no-cache-dir --wheel-dir /wheels ".[sim]"

# --- runtime: the wheels only, no compilers --------------------------------------------
FROM python:3.11-slim

# Headless: pybullet runs in DIRECT mode and matplotlib renders with Agg.
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    MPLBACKEND=Agg

RUN groupadd --system --gid 10001 artprof \
    && useradd --system --uid 10001 --gid artprof --no-log-init --create-home \
       --home-dir /home/artprof --shell /usr/sbin/nologin artprof

# Install from the builder's wheelhouse only (no index), bind-mounted so the wheels
# leave no layer behind.
# hadolint ignore=DL3013
RUN --mount=type=bind,from=builder,source=/wheels,target=/wheels \
    pip install --no-cache-dir --no-index --find-links=/wheels "artprof[sim]"

# Numeric, so that runtimes checking runAsNonRoot can verify it (user artprof).
USER 10001:10001
WORKDIR /home/artprof
# No EXPOSE: the bridge only makes outgoing connections to the server.

ENTRYPOINT ["artprof-bridge"]
CMD ["--help"]
