#!/usr/bin/env python3
"""Write the server's OpenAPI document to client/openapi.json (or the given path).

Run after any change to a route or schema:  .venv/bin/python scripts/export_openapi.py
``tests/contract/test_openapi_contract.py`` fails while the committed file is stale.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from artprof_server.api.openapi import write_openapi

DEFAULT = Path(__file__).resolve().parents[1] / "client" / "openapi.json"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", nargs="?", type=Path, default=DEFAULT)
    args = parser.parse_args(argv)
    write_openapi(args.path)
    print(f"wrote {args.path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
