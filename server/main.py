"""``artprof-server``: run the knowledge server with uvicorn."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from pydantic import ValidationError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="artprof-server",
        description="Run the ARTProF knowledge server. Every option is also an ARTPROF_* "
        "environment variable (ARTPROF_HOST, ARTPROF_PORT, ARTPROF_ONTOLOGY='[\"a.ttl\"]').",
    )
    parser.add_argument("--host", help="interface to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, help="port (default 8000)")
    parser.add_argument(
        "--ontology",
        type=Path,
        nargs="+",
        metavar="PATH",
        help="ontology files or folders to load instead of the shipped ontology",
    )
    parser.add_argument("--rules", type=Path, nargs="+", metavar="FILE", help="extra rule files")
    parser.add_argument("--log-level", default="info")
    args = parser.parse_args(argv)

    logging.basicConfig(level=args.log_level.upper(), format="%(levelname)s %(name)s: %(message)s")
    from artprof_server.config import load_settings

    try:
        settings = load_settings(
            host=args.host, port=args.port, ontology=args.ontology, rules=args.rules
        )
    except ValidationError as exc:
        print(f"artprof-server: invalid settings:\n{exc}", file=sys.stderr)
        return 2

    import uvicorn
    from artprof_server.api.app import create_app
    from artprof_server.errors import ArtprofError

    try:
        app = create_app(settings)
    except ArtprofError as exc:
        print(f"artprof-server: cannot start: {exc}", file=sys.stderr)
        return 2
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=args.log_level)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
