"""The ``artprof`` command line: talk to an ARTProF server from a shell.

Each subcommand is one :class:`Subcommand`: a name, help, an epilog with an example, a
function adding its arguments and a function running it. The client's own are in
:data:`SUBCOMMANDS`; another package adds one by naming a :class:`Subcommand` in the
``artprof.commands`` entry-point group (the server adds ``serve`` and ``openapi``, the
robot bridge ``demo``), so this module never imports them. :func:`main` does the rest
(global options, the client, error reporting and exit status).

Exit status: 0 on success, 1 when what was asked failed — the server reports an error
or cannot be reached (``error: <code>: <message>`` on stderr), or the plan that ``plan``
made or shows has failed — and 2 on a usage error.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, TextIO

from ._base import RDF_CONTENT_TYPES, XSD
from ._client import Prolog
from ._exceptions import PrologException, PrologSyntaxError
from ._format import format_table, shorten_iri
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
    server_given: bool = False  # --server was on the command line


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
    _print_warnings(result, ctx.err)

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
    if isinstance(reply, dict) and reply.get("removed") == 0:
        # asked to remove a triple that is not there: like rm of a missing file, a failure
        print("error: no such triple in the knowledge base; nothing was removed", file=ctx.err)
        return EXIT_ERROR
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


# --- operators / similarity / similarity-matrix ------------------------------------


def _operators_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "action", metavar="ACTION", help="action class, e.g. artprof:PickingUpAnObject"
    )
    parser.add_argument("object", metavar="OBJECT", help="object class or detected individual")
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")


def _run_operators(args: argparse.Namespace, ctx: Context) -> int:
    reply = ctx.prolog.operators(args.action, args.object)
    if args.json:
        print(json.dumps(reply, indent=2), file=ctx.out)
        return EXIT_OK
    prefixes = _prefixes_quietly(ctx.prolog)
    print(
        f"{_short(reply['action'], prefixes)} on {_short(reply['object'], prefixes)}:", file=ctx.out
    )
    rows = [
        {
            "rank": str(i),
            "operator": _short(op["operator"], prefixes),
            "for": _short(str(op.get("objectActedOn") or "-"), prefixes),
            "similarity": f"{op['similarity']:.3f}",
            "exact": "yes" if op["exact"] else "no",
            "serviceName": op.get("serviceName") or "-",
        }
        for i, op in enumerate(reply["operators"], 1)
    ]
    print(_text_table(rows) if rows else "(no operators)", file=ctx.out)
    return EXIT_OK if rows else EXIT_ERROR


def _similarity_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("a", metavar="A", help="object class or individual")
    parser.add_argument("b", metavar="B", help="object class or individual")
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")


def _run_similarity(args: argparse.Namespace, ctx: Context) -> int:
    reply = ctx.prolog.similarity(args.a, args.b)
    if args.json:
        print(json.dumps(reply, indent=2), file=ctx.out)
        return EXIT_OK
    prefixes = _prefixes_quietly(ctx.prolog)
    a, b = _short(reply["a"], prefixes), _short(reply["b"], prefixes)
    print(f"SIM({a}, {b}) = {reply['similarity']:.4f}", file=ctx.out)
    rows = [
        {
            "feature": _short(f["feature"], prefixes),
            "a": _value(f.get("a"), prefixes),
            "b": _value(f.get("b"), prefixes),
            "deviation": "-" if f.get("deviation") is None else f"{f['deviation']:.3f} d",
            "score": f"{f['score']:g}",
        }
        for f in reply["features"]
    ]
    print(_text_table(rows), file=ctx.out)
    print(f"sum = {reply['sum']:g}; SIM = 1 / (1 + exp(-{reply['k']:g} * sum))", file=ctx.out)
    return EXIT_OK


def _similarity_matrix_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("objects", metavar="OBJ", nargs="+", help="classes or individuals")
    parser.add_argument(
        "--out",
        type=Path,
        metavar="FILE.png",
        default=Path("similarity_matrix.png"),
        help="heat map to write (default: similarity_matrix.png)",
    )
    parser.add_argument("--no-plot", action="store_true", help="print the matrix only")


def _run_similarity_matrix(args: argparse.Namespace, ctx: Context) -> int:
    from .plots import format_matrix, plot_similarity_matrix, similarity_matrix

    if len(args.objects) < 2:
        raise UsageError("give at least two objects")
    matrix = similarity_matrix(ctx.prolog, args.objects)
    labels = [_label(name) for name in args.objects]
    print(format_matrix(labels, matrix), file=ctx.out)
    if not args.no_plot:
        try:
            written = plot_similarity_matrix(labels, matrix, args.out)
        except ImportError as exc:
            print(f"error: cannot plot ({exc}); pip install 'artprof[sim]'", file=ctx.err)
            return EXIT_ERROR
        print(f"heat map: {written}", file=ctx.out)
    return EXIT_OK


# --- detections --------------------------------------------------------------------


def _detections_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE.json", type=Path, help="a Detection3DArray JSON")
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")


def _run_detections(args: argparse.Namespace, ctx: Context) -> int:
    if not args.file.is_file():
        raise UsageError(f"no such file: {args.file}")
    try:
        message = json.loads(args.file.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise UsageError(f"{args.file}: not JSON ({exc})") from None
    reply = ctx.prolog.post_detections(message)
    if args.json:
        print(json.dumps(reply, indent=2), file=ctx.out)
        return EXIT_OK
    prefixes = _prefixes_quietly(ctx.prolog)
    detections = message.get("detections", []) if isinstance(message, dict) else []
    rows = [
        {
            "#": str(o["index"]),
            "id": str(detections[o["index"]].get("id", "")) if o["index"] < len(detections) else "",
            "label": o.get("label", ""),
            "object": _short(o["object"], prefixes),
            "class": _short(o["class"], prefixes),
            "status": o["status"] + (" (unknown label)" if o.get("unknown_label") else ""),
        }
        for o in reply.get("objects", [])
    ]
    print(_text_table(rows) if rows else "(no detections)", file=ctx.out)
    return EXIT_OK


# --- plan --------------------------------------------------------------------------


def _plan_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "words", metavar="TASK | show ID", nargs="+", help="a task class to plan, or show ID"
    )
    parser.add_argument("--object", metavar="IRI", help="override the task's objectActedOn")
    parser.add_argument("--location", metavar="IRI", help="override the task's toLocation")
    parser.add_argument("--maxlen", type=int, metavar="N", help="Algorithm 1's MAXLEN")
    parser.add_argument("--retries", type=int, metavar="N", help="retries of a failed action")
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")


def _run_plan(args: argparse.Namespace, ctx: Context) -> int:
    words: list[str] = args.words
    if words[0] == "show":
        if len(words) != 2:
            raise UsageError("usage: artprof plan show ID")
        return _show_plan(ctx, words[1], args.json)
    if len(words) != 1:
        raise UsageError("give one task class, or show ID")
    created = ctx.prolog.create_plan(
        words[0],
        object=args.object,
        location=args.location,
        maxlen=args.maxlen,
        retries=args.retries,
    )
    if args.json:
        print(json.dumps(created, indent=2), file=ctx.out)
        return _plan_exit(ctx.prolog.get_plan(created["id"]))
    print(f"plan {created['id']}: {created['task_instance']}", file=ctx.out)
    return _show_plan(ctx, created["id"], False)


def _plan_exit(plan: dict[str, Any]) -> int:
    """A plan that failed is a failed command (a script can test it); running or
    succeeded is not."""
    return EXIT_ERROR if plan.get("status") == "failed" else EXIT_OK


def _show_plan(ctx: Context, plan_id: str, as_json: bool) -> int:
    plan = ctx.prolog.get_plan(plan_id)
    if as_json:
        print(json.dumps(plan, indent=2), file=ctx.out)
        return _plan_exit(plan)
    prefixes = _prefixes_quietly(ctx.prolog)
    print(
        f"plan {plan['id']} ({_short(plan['task'], prefixes)}): {plan['status']}, "
        f"{plan['steps']} step(s) issued, maxlen {plan['maxlen']}, retries {plan['retries']}",
        file=ctx.out,
    )
    if plan.get("reason"):
        print(f"reason: {plan['reason']}", file=ctx.out)
    print(
        "task steps: " + ", ".join(_action_text(a, prefixes) for a in plan["actions"]), file=ctx.out
    )
    if plan["history"]:
        rows = [
            {
                "step": str(h["step"]),
                "action": _action_text(h["action"], prefixes),
                "operator": _short((h.get("operator") or {}).get("operator") or "-", prefixes),
                "depth": str(h["depth"]),
                "status": h["status"],
            }
            for h in plan["history"]
        ]
        print(_text_table(rows), file=ctx.out)
    current = plan.get("current") or {}
    if not current.get("done") and current.get("action"):
        op = (current.get("operator") or {}).get("serviceName") or "-"
        print(
            f"next: step {current['step']} {_action_text(current['action'], prefixes)} "
            f"[{op}] — {current.get('reason', '')}",
            file=ctx.out,
        )
    if plan.get("status") == "failed":
        print(f"plan {plan['id']} failed", file=ctx.err)
    return _plan_exit(plan)


def _action_text(action: dict[str, Any], prefixes: dict[str, str]) -> str:
    roles = [action.get("objectActedOn"), action.get("toLocation")]
    args = ", ".join(_short(r, prefixes) for r in roles if r)
    return f"{_short(action['type'], prefixes)}({args})"


# --- helpers of the knowledge subcommands ---------------------------------------------


def _prefixes_quietly(prolog: Prolog) -> dict[str, str]:
    try:
        return prolog.prefixes()
    except PrologException:
        return {}


def _short(iri: str, prefixes: dict[str, str]) -> str:
    return shorten_iri(iri, prefixes) or iri


def _value(value: Any, prefixes: dict[str, str]) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    return _short(str(value), prefixes)


def _label(name: str) -> str:
    """A short axis label: the local name of an IRI or prefix:local."""
    for sep in ("#", "/", ":"):
        if sep in name:
            name = name.rsplit(sep, 1)[-1]
    return name


def _text_table(rows: list[dict[str, str]]) -> str:
    keys = list(rows[0])
    widths = {k: max(len(k), *(len(r[k]) for r in rows)) for k in keys}
    lines = ["  ".join(k.ljust(widths[k]) for k in keys).rstrip()]
    lines.append("  ".join("-" * widths[k] for k in keys))
    lines.extend("  ".join(r[k].ljust(widths[k]) for k in keys).rstrip() for r in rows)
    return "\n".join(lines)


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
    Subcommand(
        "operators",
        "rank the operators of an action for an object (exact, then by similarity)",
        "examples:\n"
        "  artprof operators artprof:PickingUpAnObject artprof:Apple\n"
        "  artprof operators artprof:PickingUpAnObject http://artprof.org/kb/object/apple_1",
        _operators_arguments,
        _run_operators,
    ),
    Subcommand(
        "similarity",
        "explain SIM(A, B) feature by feature (Eq. 1)",
        "example:\n  artprof similarity artprof:Apple artprof:Orange",
        _similarity_arguments,
        _run_similarity,
    ),
    Subcommand(
        "similarity-matrix",
        "print the similarity matrix of objects and write its heat map",
        "example:\n"
        "  artprof similarity-matrix artprof:Apple artprof:Orange artprof:Cup --out sim.png",
        _similarity_matrix_arguments,
        _run_similarity_matrix,
    ),
    Subcommand(
        "detections",
        "post a Detection3DArray JSON file and show what each detection became",
        "example:\n  artprof detections frame.json",
        _detections_arguments,
        _run_detections,
    ),
    Subcommand(
        "plan",
        "create a plan for a task and show it, or show a plan",
        "examples:\n  artprof plan artprof:TakeAnAppleToPlate\n  artprof plan show 3f2a9c",
        _plan_arguments,
        _run_plan,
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

    # The default is resolved in main() (None here), so that a subcommand can tell an
    # explicit --server from the default (``artprof demo`` starts its own server then).
    parser.add_argument(
        "--server",
        metavar="URL",
        default=default(None),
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


PLUGIN_GROUP = "artprof.commands"

# Subcommands the distribution's other packages add, to say what is missing when a
# client-only install is asked for one.
_PROVIDED_ELSEWHERE = {
    "demo": "the robot bridge: pip install 'artprof[sim]'",
    "serve": "the server package",
    "openapi": "the server package",
}


def plugin_subcommands() -> tuple[list[Subcommand], dict[str, str]]:
    """The subcommands of the :data:`PLUGIN_GROUP` entry points, and why each one that
    could not be loaded failed, by name."""
    found: list[Subcommand] = []
    broken: dict[str, str] = {}
    for point in entry_points(group=PLUGIN_GROUP):
        try:
            command = point.load()
        except Exception as exc:  # a broken plugin must not take the other commands down
            broken[point.name] = f"{type(exc).__name__}: {exc}"
            continue
        if isinstance(command, Subcommand) and command.name == point.name:
            found.append(command)
        else:
            broken[point.name] = f"{point.value} is no Subcommand named {point.name!r}"
    return found, broken


def _missing_command(argv: Sequence[str], broken: dict[str, str], err: TextIO) -> int | None:
    """Exit status 1 with the reason when ``argv`` asks for a plugin subcommand that is
    not installed or failed to load; None otherwise (argparse answers the rest)."""
    words = [w for w in argv if not w.startswith("-")]
    for name in words[:2]:  # the command is the first word after global options' values
        if name in broken:
            print(f"error: artprof {name} could not be loaded: {broken[name]}", file=err)
            return EXIT_ERROR
        if name in _PROVIDED_ELSEWHERE and not any(
            p.name == name for p in entry_points(group=PLUGIN_GROUP)
        ):
            print(
                f"error: artprof {name} comes with {_PROVIDED_ELSEWHERE[name]}, "
                "which is not installed here",
                file=err,
            )
            return EXIT_ERROR
    return None


def build_parser(
    extra: Sequence[Subcommand] | None = None,
) -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`SUBCOMMANDS` and ``extra``
    (default: the installed plugins')."""
    parser = argparse.ArgumentParser(
        prog="artprof",
        description="Query and update an ARTProF knowledge server.",
        epilog='example:\n  artprof query "member(X, [1, 2])" --all',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    _global_options(parser, suppress=False)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    plugins = plugin_subcommands()[0] if extra is None else list(extra)
    for command in [*SUBCOMMANDS, *sorted(plugins, key=lambda c: c.name)]:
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
    hints = suggestions_of(exc.details)
    if hints and not any(h in exc.message for h in hints):
        print(f"did you mean: {', '.join(hints)}?", file=err)


def suggestions_of(details: Any) -> list[str]:
    """The server's "did you mean" candidates of an error (``details.suggestions``)."""
    found = details.get("suggestions") if isinstance(details, dict) else None
    return [str(s) for s in found] if isinstance(found, list) else []


def _print_warnings(reply: Any, err: TextIO) -> None:
    """A reply's ``warnings`` (e.g. an IRI the knowledge base never mentions, which
    otherwise just answers ``false.``) on stderr; each already says what was meant."""
    warnings = reply.get("warnings") if isinstance(reply, dict) else None
    for warning in warnings if isinstance(warnings, list) else []:
        print(f"warning: {warning}", file=err)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 server error, 2 usage)."""
    arguments = sys.argv[1:] if argv is None else list(argv)
    plugins, broken = plugin_subcommands()
    missing = _missing_command(arguments, broken, sys.stderr)
    if missing is not None:
        return missing
    parser = build_parser(plugins)
    args = parser.parse_args(arguments)
    out, err = sys.stdout, sys.stderr
    server_given = args.server is not None
    server = args.server or os.environ.get(SERVER_ENV) or DEFAULT_SERVER
    args.server = server
    try:
        with Prolog(server, token=args.token, timeout=args.timeout) as prolog:
            return int(args.run(args, Context(prolog, out, err, server_given)))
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
    # Run as artprof.cli, not as __main__: plugins build their Subcommand from artprof.cli.
    from artprof.cli import main as cli_main

    sys.exit(cli_main())
