"""``artprof-server``: run the knowledge server with uvicorn."""

from __future__ import annotations

import argparse
import gc
import logging
import sys
from pathlib import Path

from pydantic import ValidationError
from pydantic_settings import SettingsError

OPERATIONS = ("backup", "restore", "check", "migrate")


def main(argv: list[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else argv
    if arguments[:1] == ["openapi"]:
        return write_spec(arguments[1:])
    if any(word in OPERATIONS for word in arguments):  # a subcommand: operate a store
        from artprof_server.operations import main as operate

        return operate(arguments)
    parser = argparse.ArgumentParser(
        prog="artprof-server",
        description="Run the ARTProF knowledge server. Every option is also an ARTPROF_* "
        "environment variable (ARTPROF_HOST, ARTPROF_PORT, ARTPROF_ONTOLOGY='[\"a.ttl\"]'). "
        "'artprof-server backup|restore|check --help' operate a durable store; "
        "'artprof-server openapi --out FILE' writes the OpenAPI spec.",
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
    args = parser.parse_args(arguments)

    logging.basicConfig(level=args.log_level.upper(), format="%(levelname)s %(name)s: %(message)s")
    from artprof_server.config import describe_settings_error, load_settings

    try:
        settings = load_settings(
            host=args.host, port=args.port, ontology=args.ontology, rules=args.rules
        )
    except (ValidationError, SettingsError) as exc:
        # Settings hide input values in their errors: a bad ARTPROF_TOKENS is not echoed.
        problems = "\n".join(f"  {line}" for line in describe_settings_error(exc))
        print(f"artprof-server: invalid settings:\n{problems}", file=sys.stderr)
        return 2

    import uvicorn

    from artprof_server.api.app import create_app
    from artprof_server.errors import ArtprofError

    try:
        app = create_app(settings)
    except ArtprofError as exc:
        print(f"artprof-server: cannot start: {exc}", file=sys.stderr)
        return 2
    tune_runtime()
    uvicorn.run(
        app,
        host=settings.host,
        port=settings.port,
        log_level=args.log_level,
        access_log=settings.access_log,
    )
    return 0


def write_spec(argv: list[str]) -> int:
    """``artprof-server openapi [--out FILE]``: the spec this server package serves."""
    parser = argparse.ArgumentParser(
        prog="artprof-server openapi", description="Write the server's OpenAPI spec."
    )
    parser.add_argument(
        "--out", type=Path, metavar="FILE", help="where to write it (default: standard output)"
    )
    args = parser.parse_args(argv)
    from artprof_server.api.openapi import openapi_document, render_document, write_openapi

    if args.out is None:
        sys.stdout.write(render_document(openapi_document()))
    else:
        write_openapi(args.out)
        print(f"wrote {args.out}")
    return 0


def tune_runtime() -> None:
    """Process settings for a long-running knowledge server.

    The heap is mostly triples and interned terms that live for the whole run: freezing
    what start-up loaded and raising the young-generation threshold keeps the cyclic GC
    from re-scanning it on every burst of allocations (a findall over 100k individuals
    ran 2x faster in bench/bench_core.py). A shorter GIL switch interval lets a short
    query get the interpreter while a long ingest batch runs in another thread.
    """
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 20, 100)
    sys.setswitchinterval(0.001)


if __name__ == "__main__":
    raise SystemExit(main())
