# syntax=docker/dockerfile:1
# ARTProF knowledge server (artprof-server). Build from the repository root:
#   docker build -f docker/server.Dockerfile -t artprof-server .
# or with docker/compose.yaml. Settings are ARTPROF_* environment variables
# (server/config.py); the shipped ontology is loaded unless ARTPROF_ONTOLOGY says otherwise.

# --- builder: compilers live here only -------------------------------------------------
FROM python:3.11-slim AS builder

# Build tools for any dependency that has no wheel for this platform. Versions come from
# the base image's Debian release (the project pins nothing here).
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /src
# The context is the repository root; docker/server.Dockerfile.dockerignore trims it.
COPY . .
# A wheelhouse: the project's wheel plus a wheel of every dependency it resolves to.
RUN pip wheel --no-cache-dir --wheel-dir /wheels .

# --- runtime: the wheels only, no compilers --------------------------------------------
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    ARTPROF_HOST=0.0.0.0 \
    ARTPROF_PORT=8000

# Unprivileged user; /data is created owned by it so that a fresh named volume mounted
# there (compose: artprof-data) starts writable for the durable store.
RUN groupadd --system --gid 10001 artprof \
    && useradd --system --uid 10001 --gid artprof --no-log-init --create-home \
       --home-dir /home/artprof --shell /usr/sbin/nologin artprof \
    && mkdir -p /data \
    && chown artprof:artprof /data

# Install from the builder's wheelhouse only (no index): the same versions the builder
# resolved, and the wheels are bind-mounted, so they leave no layer behind.
# hadolint ignore=DL3013
RUN --mount=type=bind,from=builder,source=/wheels,target=/wheels \
    pip install --no-cache-dir --no-index --find-links=/wheels artprof

# Numeric, so that runtimes checking runAsNonRoot can verify it (user artprof).
USER 10001:10001
WORKDIR /home/artprof
EXPOSE 8000

# /health needs no token. python -c with urllib: slim images have no curl.
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import json, os, urllib.request; r = urllib.request.urlopen('http://127.0.0.1:' + os.environ.get('ARTPROF_PORT', '8000') + '/health', timeout=4); raise SystemExit(0 if json.load(r).get('status') == 'ok' else 1)"]

ENTRYPOINT ["artprof-server"]
CMD []
