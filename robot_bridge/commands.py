"""The robot bridge's subcommand of the ``artprof`` command line: ``artprof demo``.

Registered in the ``artprof.commands`` entry-point group (pyproject.toml), which the
client's command line reads, so the client never imports the bridge; pybullet is imported
only when the demo runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from artprof.cli import EXIT_ERROR, Context, Subcommand


def _demo_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=Path("artprof-demo"),
        help="where the PNGs go (default: ./artprof-demo)",
    )
    parser.add_argument(
        "--scenes", nargs="+", metavar="SCENE", help="Experiment 2 scenes (default: scene1..4)"
    )


def _run_demo(args: argparse.Namespace, ctx: Context) -> int:
    try:
        # The bridge needs pybullet; the client package must import without it.
        from artprof_bridge.demo import main_demo
    except ImportError as exc:
        print(
            f"error: the demo needs the robot bridge ({exc}); pip install 'artprof[sim]'",
            file=ctx.err,
        )
        return EXIT_ERROR
    return main_demo(
        args.server if ctx.server_given else None,
        args.out,
        args.scenes,
        token=args.token,
        timeout=args.timeout,
        stream=ctx.out,
    )


DEMO = Subcommand(
    "demo",
    "run the paper's experiments in simulation (starts a server unless --server)",
    "examples:\n"
    "  artprof demo\n"
    "  artprof demo --out /tmp/demo --scenes scene1 scene3\n"
    "  artprof --server http://127.0.0.1:8000 demo",
    _demo_arguments,
    _run_demo,
)
