"""The server's subcommands of the ``artprof`` command line: ``artprof serve`` and
``artprof openapi``.

Registered in the ``artprof.commands`` entry-point group (pyproject.toml), which the
client's command line reads, so the client never imports the server.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import artprof
from artprof.cli import EXIT_OK, Context, Subcommand


def _openapi_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        default=Path(artprof.__file__).resolve().parent / "openapi.json",
        help="where to write the spec (default: the client package's openapi.json)",
    )
    parser.add_argument(
        "--from-server",
        action="store_true",
        help="fetch the live spec from --server instead of building it from the installed "
        "server package",
    )


def _run_openapi(args: argparse.Namespace, ctx: Context) -> int:
    if args.from_server:
        spec = ctx.prolog.request("GET", "/openapi.json")
        args.out.write_text(json.dumps(spec, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    else:
        from artprof_server.api.openapi import write_openapi

        write_openapi(args.out)
    print(f"wrote {args.out}", file=ctx.out)
    return EXIT_OK


def _serve_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", help="interface to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, help="port (default 8000)")
    parser.add_argument("--ontology", nargs="+", metavar="PATH", help="ontology files/folders")
    parser.add_argument("--rules", nargs="+", metavar="FILE", help="extra rule files")
    parser.add_argument("--log-level", default="info")


def _run_serve(args: argparse.Namespace, ctx: Context) -> int:
    from artprof_server.main import main as serve_main

    argv = ["--log-level", args.log_level]
    for flag, value in (("--host", args.host), ("--port", args.port)):
        if value is not None:
            argv += [flag, str(value)]
    for flag, values in (("--ontology", args.ontology), ("--rules", args.rules)):
        if values:
            argv += [flag, *values]
    return serve_main(argv)


OPENAPI = Subcommand(
    "openapi",
    "write the server's OpenAPI spec (client/openapi.json by default)",
    "examples:\n  artprof openapi\n"
    "  artprof --server http://robot:8000 openapi --from-server --out api.json",
    _openapi_arguments,
    _run_openapi,
)


SERVE = Subcommand(
    "serve",
    "run the knowledge server here (same as artprof-server)",
    "examples:\n  artprof serve --port 8000\n  artprof serve --ontology ontology my_kitchen.ttl",
    _serve_arguments,
    _run_serve,
)
