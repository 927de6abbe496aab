"""``artprof-bridge``: run a task on a simulated robot against an ARTProF server.

::

    artprof-bridge --server http://127.0.0.1:8000 --scene scene3 --out runs/scene3

Prints each executed step as it happens and the executed sequence at the end. Exit
status 0 iff the plan succeeded (1: it failed; 2: usage or the server stayed
unreachable). ``artprof-bridge demo [...]`` is ``artprof demo [...]`` (the paper's
experiments; the bridge provides that command: :mod:`artprof_bridge.commands`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from artprof import Prolog, PrologException

from .loop import DEFAULT_TASK, Bridge, BridgeError, RetryPolicy
from .sim import SceneError, SimRobot

SERVER_ENV = "ARTPROF_SERVER"
TOKEN_ENV = "ARTPROF_TOKEN"
CAMERA_LISTEN_ENV = "ARTPROF_CAMERA_LISTEN"
CAMERA_URL_ENV = "ARTPROF_CAMERA_URL"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="artprof-bridge",
        description="Connect a simulated robot (pybullet) to an ARTProF server and run a task.",
    )
    server = os.environ.get(SERVER_ENV)
    parser.add_argument(
        "--server",
        required=server is None,
        default=server,
        metavar="URL",
        help=f"the server's URL (default: ${SERVER_ENV})",
    )
    parser.add_argument(
        "--scene",
        required=True,
        metavar="NAME|PATH",
        help="a packaged scene (scene1 ... scene4, experiment1) or a scene JSON file",
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="write a PNG per executed step")
    parser.add_argument("--task", default=DEFAULT_TASK, metavar="IRI", help="the task class")
    parser.add_argument(
        "--token", default=os.environ.get(TOKEN_ENV), help=f"bearer token (default: ${TOKEN_ENV})"
    )
    parser.add_argument(
        "--retry-time",
        type=float,
        default=30.0,
        metavar="S",
        help="how long to keep retrying an unreachable server (default 30 s)",
    )
    # From the environment too, so that a container's settings survive a new command
    # line (`docker compose run bridge --scene scene2` replaces the whole command).
    parser.add_argument(
        "--camera-listen",
        default=os.environ.get(CAMERA_LISTEN_ENV, "127.0.0.1:0"),
        metavar="HOST:PORT",
        help="where the camera service listens (default: $ARTPROF_CAMERA_LISTEN, else "
        "127.0.0.1 on any free port)",
    )
    parser.add_argument(
        "--camera-url",
        default=os.environ.get(CAMERA_URL_ENV),
        metavar="URL",
        help="the camera service's URL as the server reaches it, when that differs "
        "(e.g. http://bridge:8090 in docker compose; default: $ARTPROF_CAMERA_URL)",
    )
    parser.add_argument("--seed", type=int, default=0, help="simulation seed")
    parser.add_argument("--quiet", action="store_true", help="print only the final sequence")
    return parser


def _camera_address(listen: str, url: str | None) -> tuple[str, int, str | None]:
    host, _, port = listen.rpartition(":")
    try:
        return (host or "127.0.0.1", int(port), url)
    except ValueError:
        raise SystemExit(
            f"artprof-bridge: --camera-listen wants HOST:PORT, not {listen!r}"
        ) from None


def main(argv: list[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else argv
    if arguments[:1] == ["demo"]:
        from artprof.cli import main as artprof_main

        return artprof_main(arguments)
    args = build_parser().parse_args(arguments)
    log = None if args.quiet else (lambda line: print(line, flush=True))
    try:
        robot = SimRobot(args.scene, seed=args.seed)
    except SceneError as exc:
        print(f"artprof-bridge: {exc}", file=sys.stderr)
        return 2
    try:
        with (
            Prolog(args.server, token=args.token) as client,
            Bridge(
                client,
                robot,
                task=args.task,
                out_dir=args.out,
                retry=RetryPolicy(total=args.retry_time),
                camera_address=_camera_address(args.camera_listen, args.camera_url),
                log=log,
            ) as bridge,
        ):
            result = bridge.run()
    except BridgeError as exc:
        print(f"artprof-bridge: {exc}", file=sys.stderr)
        return 2
    except PrologException as exc:
        print(f"artprof-bridge: error: {exc.code}: {exc.message}", file=sys.stderr)
        return 2
    finally:
        robot.close()
    print(f"{result.scene}: plan {result.status} in {result.seconds:.2f} s ({result.reason})")
    for step in result.steps:
        print(f"  {step.label}")
    return 0 if result.succeeded else 1


if __name__ == "__main__":
    sys.exit(main())
