"""The ``artprof`` command line: talk to an ARTProF server from a shell.

Each subcommand is one :class:`Subcommand` in :data:`SUBCOMMANDS`: a name, help, an
epilog with an example, a function adding its arguments and a function running it.
To add one, write those two functions and append an entry; :func:`main` does the rest
(global options, the client, error reporting and exit status).

Exit status: 0 on success, 1 when the server reports an error or cannot be reached
(``error: <code>: <message>`` on stderr), 2 on a usage error.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from ._base import RDF_CONTENT_TYPES, XSD
from ._client import Prolog
from ._exceptions import PrologException, PrologSyntaxError
from ._format import format_table
from ._version import __version__

DEFAULT_SERVER = "http://127.0.0.1:8000"
SERVER_ENV = "ARTPROF_SERVER"
TOKEN_ENV = "ARTPROF_TOKEN"

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2


class UsageError(Exception):
    """A usage problem found after parsing (exit status 2)."""


@dataclass(frozen=True)
class Context:
    """What a subcommand's ``run`` function gets besides its arguments."""

    prolog: Prolog
    out: TextIO
    err: TextIO


@dataclass(frozen=True)
class Subcommand:
    """One ``artprof NAME ...`` subcommand."""

    name: str
    help: str
    epilog: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, Context], int]


# --- query -----------------------------------------------------------------------


def _query_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("goal", metavar="GOAL", help="a Prolog goal (quote it for the shell)")
    parser.add_argument("--all", action="store_true", help="all solutions, not only the first")
    parser.add_argument(
        "--limit", type=_positive_int, metavar="N", help="at most N solutions (implies --all)"
    )
    parser.add_argument("--json", action="store_true", help="print the solutions as JSON")
    parser.add_argument(
        "--full-iris", action="store_true", help="do not shorten IRIs to prefix:local"
    )


def _run_query(args: argparse.Namespace, ctx: Context) -> int:
    limit: int | None = args.limit if args.limit is not None else (None if args.all else 1)
    body: dict[str, Any] = {"query": args.goal}
    if limit is not None:
        body["limit"] = limit
    try:
        result = ctx.prolog.request("POST", "/query", json=body)
    except PrologSyntaxError as exc:
        _print_error(exc, ctx.err)
        _point_at(args.goal, exc, ctx.err)
        return EXIT_ERROR
    solutions: list[dict[str, Any]] = result.get("solutions", []) if result else []
    more = bool(result.get("more")) if result else False

    if args.json:
        print(json.dumps(solutions, indent=2, ensure_ascii=False), file=ctx.out)
    elif not solutions:
        print("false.", file=ctx.out)
    elif all(not s for s in solutions):
        print("true.", file=ctx.out)
    else:
        prefixes = {} if args.full_iris else _prefixes_if_needed(ctx.prolog, solutions)
        print(format_table(solutions, prefixes), file=ctx.out)
    if more:
        hint = "--all or a larger --limit" if limit == 1 else "a larger --limit"
        print(f"(more solutions exist; use {hint})", file=ctx.err)
    return EXIT_OK


def _prefixes_if_needed(prolog: Prolog, solutions: list[dict[str, Any]]) -> dict[str, str]:
    """The server's prefix table, fetched only when some value looks like an IRI."""
    if "://" not in json.dumps(solutions):
        return {}
    try:
        return prolog.prefixes()
    except PrologException:
        return {}


def _point_at(goal: str, exc: PrologSyntaxError, err: TextIO) -> None:
    """Show the goal's line with a caret under the error column."""
    lines = goal.splitlines() or [goal]
    if exc.line is None or exc.column is None or not 1 <= exc.line <= len(lines):
        return
    print("  " + lines[exc.line - 1], file=err)
    print("  " + " " * max(exc.column - 1, 0) + "^", file=err)


# --- health ----------------------------------------------------------------------


def _health_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")


def _run_health(args: argparse.Namespace, ctx: Context) -> int:
    reply = ctx.prolog.health()
    if args.json:
        print(json.dumps(reply, indent=2), file=ctx.out)
    else:
        for key, value in reply.items():
            shown = value if isinstance(value, str) else json.dumps(value)
            print(f"{key}: {shown}", file=ctx.out)
    return EXIT_OK if reply.get("status") == "ok" else EXIT_ERROR


# --- assert / retract ------------------------------------------------------------


def _triple_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("subject", metavar="S", help="subject IRI (full or prefix:local)")
    parser.add_argument("predicate", metavar="P", help="predicate IRI")
    parser.add_argument("object", metavar="O", nargs="?", help="object IRI (or use --literal)")
    parser.add_argument("--literal", metavar="VALUE", help="the object is this literal value")
    parser.add_argument("--datatype", metavar="IRI", help="datatype of the --literal")
    parser.add_argument("--lang", metavar="L", help="language tag of the --literal")


def _triple_from(args: argparse.Namespace) -> tuple[str, str, Any]:
    if args.literal is None:
        if args.object is None:
            raise UsageError("give an object IRI O, or --literal VALUE")
        if args.datatype or args.lang:
            raise UsageError("--datatype and --lang go with --literal")
        return (args.subject, args.predicate, args.object)
    if args.object is not None:
        raise UsageError("give an object IRI O or --literal VALUE, not both")
    if args.datatype and args.lang:
        raise UsageError("a literal has a --datatype or a --lang, not both")
    literal: dict[str, Any] = {"value": args.literal}
    if args.datatype:
        literal["datatype"] = args.datatype
    if args.lang:
        literal["lang"] = args.lang
    return (args.subject, args.predicate, literal)


def _run_assert(args: argparse.Namespace, ctx: Context) -> int:
    reply = ctx.prolog.assert_triples([_triple_from(args)])
    print(f"added {_count(reply, 'added')}", file=ctx.out)
    return EXIT_OK


def _run_retract(args: argparse.Namespace, ctx: Context) -> int:
    reply = ctx.prolog.retract_triples([_triple_from(args)])
    print(f"removed {_count(reply, 'removed')}", file=ctx.out)
    return EXIT_OK


def _count(reply: Any, key: str) -> str:
    return str(reply.get(key, "?")) if isinstance(reply, dict) else "?"


# --- load ------------------------------------------------------------------------


def _load_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", metavar="FILE", nargs="+", type=Path, help="files to load")
    parser.add_argument(
        "--content-type", metavar="TYPE", help="RDF media type, overriding the file suffix"
    )


def _run_load(args: argparse.Namespace, ctx: Context) -> int:
    plan: list[tuple[Path, str | None]] = []  # (file, RDF content type or None for rules)
    for file in args.files:
        if not file.is_file():
            raise UsageError(f"no such file: {file}")
        suffix = file.suffix.lower()
        if suffix == ".pl" and not args.content_type:
            plan.append((file, None))
        elif args.content_type or suffix in RDF_CONTENT_TYPES:
            plan.append((file, args.content_type or RDF_CONTENT_TYPES[suffix]))
        else:
            known = ", ".join([".pl", *RDF_CONTENT_TYPES])
            raise UsageError(
                f"{file}: unknown suffix {suffix!r} (known: {known}; or --content-type)"
            )
    for file, content_type in plan:
        if content_type is None:
            reply = ctx.prolog.load_rules(file.read_text(encoding="utf-8"), source=file.name)
            predicates = reply.get("predicates", []) if isinstance(reply, dict) else []
            print(f"{file}: rules for {', '.join(predicates) or 'no predicates'}", file=ctx.out)
        else:
            reply = ctx.prolog.load_ontology(file.read_bytes(), content_type)
            print(f"{file}: added {_count(reply, 'added')} triples", file=ctx.out)
    return EXIT_OK


# --- the table of subcommands ----------------------------------------------------

SUBCOMMANDS: list[Subcommand] = [
    Subcommand(
        "query",
        "run a Prolog goal and print its solutions",
        "examples:\n"
        '  artprof query "member(X, [a, b, c])" --all\n'
        '  artprof query "triple(S, rdf:type, O)" --limit 10 --json',
        _query_arguments,
        _run_query,
    ),
    Subcommand(
        "health",
        "check that the server is up",
        "examples:\n  artprof health\n  artprof --server http://robot:8000 health --json",
        _health_arguments,
        _run_health,
    ),
    Subcommand(
        "assert",
        "add one triple",
        "examples:\n"
        "  artprof assert artprof:cup_1 rdf:type artprof:Cup\n"
        f"  artprof assert artprof:cup_1 artprof:height --literal 0.1 --datatype {XSD}double",
        _triple_arguments,
        _run_assert,
    ),
    Subcommand(
        "retract",
        "remove one triple",
        "example:\n  artprof retract artprof:cup_1 artprof:on artprof:table_1",
        _triple_arguments,
        _run_retract,
    ),
    Subcommand(
        "load",
        "load rule files (.pl) and ontologies (.ttl .owl .rdf .xml .nt)",
        "examples:\n  artprof load rules/kitchen.pl\n  artprof load objects.ttl extra.owl",
        _load_arguments,
        _run_load,
    ),
]


# --- parser and main -------------------------------------------------------------


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError("must be positive")
    return value


def _global_options(parser: argparse.ArgumentParser, *, suppress: bool) -> None:
    """--server/--token/--timeout; on subcommands with SUPPRESS defaults, so that they
    may be given after the subcommand too without resetting the top-level value."""

    def default(value: Any) -> Any:
        return argparse.SUPPRESS if suppress else value

    parser.add_argument(
        "--server",
        metavar="URL",
        default=default(os.environ.get(SERVER_ENV) or DEFAULT_SERVER),
        help=f"server URL (default: ${SERVER_ENV}, else {DEFAULT_SERVER})",
    )
    parser.add_argument(
        "--token",
        default=default(os.environ.get(TOKEN_ENV)),
        help=f"bearer token (default: ${TOKEN_ENV})",
    )
    parser.add_argument(
        "--timeout",
        type=_positive_float,
        metavar="SECONDS",
        default=default(60.0),
        help="seconds to wait for the server (default: 60)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`SUBCOMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="artprof",
        description="Query and update an ARTProF knowledge server.",
        epilog='example:\n  artprof query "member(X, [1, 2])" --all',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    _global_options(parser, suppress=False)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in SUBCOMMANDS:
        sub = subparsers.add_parser(
            command.name,
            help=command.help,
            description=command.help[:1].upper() + command.help[1:] + ".",
            epilog=command.epilog,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        _global_options(sub, suppress=True)
        command.add_arguments(sub)
        sub.set_defaults(run=command.run, subparser=sub)
    return parser


def _print_error(exc: PrologException, err: TextIO) -> None:
    text = f"error: {exc.code}: {exc.message}"
    if isinstance(exc, PrologSyntaxError) and exc.line is not None:
        where = f"line {exc.line}" + (f", column {exc.column}" if exc.column is not None else "")
        if where not in exc.message:
            text += f" ({where})"
    print(text, file=err)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 server error, 2 usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    out, err = sys.stdout, sys.stderr
    try:
        with Prolog(args.server, token=args.token, timeout=args.timeout) as prolog:
            return int(args.run(args, Context(prolog, out, err)))
    except UsageError as exc:
        args.subparser.print_usage(err)
        print(f"artprof {args.command}: error: {exc}", file=err)
        return EXIT_USAGE
    except PrologException as exc:
        _print_error(exc, err)
        return EXIT_ERROR
    except BrokenPipeError:  # e.g. piped into head
        sys.stderr.close()
        return EXIT_OK
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
