#!/usr/bin/env python3
"""Generate API clients from client/openapi.json, as CI does, with their tools cached.

* ``python``: openapi-python-client, installed in its own virtualenv
  (``.ci-cache/opc-venv``): it pins httpx below the project's, so it never enters the
  project's environment.
* ``typescript``: openapi-typescript (types) + openapi-fetch (calls) + tsc, installed
  with ``npm ci`` from ``client/examples/ts/package-lock.json`` into ``.ci-cache/ts``;
  the example ``demo.ts`` is compiled with ``tsc --strict``.

Nothing generated is committed: an API change that breaks a generated client breaks
the test that generates it. Usage::

    python3 scripts/generate_clients.py python OUT_DIR
    python3 scripts/generate_clients.py typescript OUT_DIR
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "client" / "openapi.json"
CACHE = Path(os.environ.get("ARTPROF_CI_CACHE", ROOT / ".ci-cache"))
TS_SOURCE = ROOT / "client" / "examples" / "ts"

# Pinned so that a new generator release cannot change CI's verdict by itself.
OPENAPI_PYTHON_CLIENT = "openapi-python-client==0.29.1"
PYTHON_PACKAGE = "artprof_api_client"

# The generator runs ruff on its output by default; the result is never committed or
# linted, and the generator's venv has no ruff, so no post hooks.
OPC_CONFIG = f"""\
project_name_override: artprof-api-client
package_name_override: {PYTHON_PACKAGE}
post_hooks: []
"""


class ToolUnavailable(RuntimeError):
    """The generator could not be installed (no registry): tests skip, naming it."""


def _run(cmd: list[str | Path], **kwargs: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(  # type: ignore[call-overload,no-any-return]
        [str(c) for c in cmd], check=True, text=True, capture_output=True, **kwargs
    )


def _stamped(directory: Path, key: str) -> bool:
    stamp = directory / ".artprof-stamp"
    return stamp.exists() and stamp.read_text() == key


def _stamp(directory: Path, key: str) -> None:
    (directory / ".artprof-stamp").write_text(key)


# ---------------------------------------------------------------------------- python


def opc_python() -> Path:
    """The Python of the generator's own venv, created and installed on first use."""
    home = CACHE / "opc-venv"
    python = home / "bin" / "python"
    if _stamped(home, OPENAPI_PYTHON_CLIENT) and python.exists():
        return python
    shutil.rmtree(home, ignore_errors=True)
    venv.EnvBuilder(with_pip=True).create(home)
    try:
        _run([python, "-m", "pip", "install", "-q", "--disable-pip-version-check",
              OPENAPI_PYTHON_CLIENT])  # fmt: skip
    except subprocess.CalledProcessError as exc:
        shutil.rmtree(home, ignore_errors=True)
        raise ToolUnavailable(
            f"cannot install {OPENAPI_PYTHON_CLIENT} from PyPI: {exc.stderr[-800:]}"
        ) from None
    _stamp(home, OPENAPI_PYTHON_CLIENT)
    return python


def generate_python(out: Path, spec: Path = SPEC) -> Path:
    """Generate the client into ``out``; returns the directory to put on sys.path (the
    package itself is ``out/artprof_api_client``). The generator's warnings (operations
    with text bodies it cannot express, e.g. loadRules) are returned in ``out/warnings``."""
    python = opc_python()
    out.mkdir(parents=True, exist_ok=True)
    config = out / "opc-config.yaml"
    config.write_text(OPC_CONFIG)
    target = out / PYTHON_PACKAGE
    shutil.rmtree(target, ignore_errors=True)
    done = _run([python, "-m", "openapi_python_client", "generate", "--path", spec,
                 "--config", config, "--meta", "none", "--output-path", target])  # fmt: skip
    (out / "warnings").write_text(done.stdout + done.stderr)
    return out


# ------------------------------------------------------------------------ typescript


def ts_packages() -> Path:
    """``.ci-cache/ts`` with node_modules installed from the committed lock file (the
    TypeScript tools, and @asyncapi/parser for tests/contract/test_asyncapi_contract.py)."""
    home = CACHE / "ts"
    lock = (TS_SOURCE / "package-lock.json").read_bytes()
    key = hashlib.sha256(lock + (TS_SOURCE / "package.json").read_bytes()).hexdigest()
    if _stamped(home, key) and (home / "node_modules").is_dir():
        return home
    npm = shutil.which("npm")
    if npm is None:
        raise ToolUnavailable(
            "npm is not installed (needed for openapi-typescript, tsc, @asyncapi/parser)"
        )
    home.mkdir(parents=True, exist_ok=True)
    for name in ("package.json", "package-lock.json"):
        shutil.copy2(TS_SOURCE / name, home / name)
    try:
        _run([npm, "ci", "--no-audit", "--no-fund", "--cache", CACHE / "npm"], cwd=home)
    except subprocess.CalledProcessError as exc:
        raise ToolUnavailable(
            f"cannot install openapi-typescript/openapi-fetch/typescript/@asyncapi/parser "
            f"with npm ci: "
            f"{exc.stderr[-800:]}"
        ) from None
    _stamp(home, key)
    return home


def generate_typescript(out: Path, spec: Path = SPEC) -> Path:
    """Types from the spec (``out/schema.d.ts``), ``demo.ts`` compiled with ``tsc
    --strict`` into ``out/build``; returns the compiled ``demo.js``."""
    home = ts_packages()
    out.mkdir(parents=True, exist_ok=True)
    # node resolves openapi-fetch from the compiled file's folder upwards.
    modules = out / "node_modules"
    if not modules.exists():
        modules.symlink_to(home / "node_modules", target_is_directory=True)
    shutil.copy2(TS_SOURCE / "demo.ts", out / "demo.ts")
    shutil.copy2(TS_SOURCE / "tsconfig.json", out / "tsconfig.json")
    (out / "package.json").write_text('{"type": "module", "private": true}\n')
    bin_dir = home / "node_modules" / ".bin"
    # --default-non-nullable=false: a field with a default is optional in a request (the
    # server fills it in); openapi-typescript's default would make clients send it.
    _run([bin_dir / "openapi-typescript", spec, "-o", out / "schema.d.ts",
          "--default-non-nullable=false"], cwd=out)  # fmt: skip
    try:
        _run([bin_dir / "tsc", "-p", out / "tsconfig.json", "--strict"], cwd=out)
    except subprocess.CalledProcessError as exc:
        raise RuntimeError(f"tsc --strict failed:\n{exc.stdout}\n{exc.stderr}") from None
    return out / "build" / "demo.js"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Generate a client from client/openapi.json.")
    parser.add_argument("language", choices=["python", "typescript"])
    parser.add_argument("out", type=Path)
    args = parser.parse_args(argv)
    # The tools run in other working directories: make the output path absolute.
    args.out = args.out.resolve()
    if args.language == "python":
        print(generate_python(args.out) / PYTHON_PACKAGE)
    else:
        print(generate_typescript(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
