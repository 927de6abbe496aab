#!/usr/bin/env python3
"""Write the server's OpenAPI and AsyncAPI documents to client/openapi.json and
client/asyncapi.json (or the given paths).

Run after any change to a route, schema or message:  .venv/bin/python scripts/export_openapi.py
``tests/contract/test_openapi_contract.py`` and ``test_asyncapi_contract.py`` fail while a
committed file is stale.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from artprof_server.api.asyncapi import write_asyncapi
from artprof_server.api.openapi import write_openapi

CLIENT = Path(__file__).resolve().parents[1] / "client"
DEFAULT = CLIENT / "openapi.json"
DEFAULT_ASYNCAPI = CLIENT / "asyncapi.json"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", nargs="?", type=Path, default=DEFAULT, help="the OpenAPI file")
    parser.add_argument(
        "--asyncapi", type=Path, default=DEFAULT_ASYNCAPI, metavar="PATH", help="the AsyncAPI file"
    )
    args = parser.parse_args(argv)
    write_openapi(args.path)
    print(f"wrote {args.path}")
    write_asyncapi(args.asyncapi)
    print(f"wrote {args.asyncapi}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
