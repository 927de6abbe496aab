"""Regenerate the README's pictures: the web console and one captioned step.

    python scripts/readme_pictures.py            # writes docs/console.png, docs/step.png

Starts its own server (as ``artprof demo`` does), runs the bridge on scene 2 (a failed
grasp, then the recovery) with pictures, copies the captioned picture of the recovered
grasp to ``docs/step.png``, and photographs the console's plan trace in Debian's
Chromium driven by Playwright (``docs/console.png``).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from artprof import Prolog
from artprof_bridge.demo import EPOCH, LocalServer
from artprof_bridge.loop import Bridge
from artprof_bridge.sim import SimRobot

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs", help="folder for the PNGs")
    parser.add_argument("--scene", default="scene2")
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, LocalServer() as server:
        with (
            Prolog(server.url, timeout=60) as client,
            SimRobot(args.scene, epoch=EPOCH) as robot,
            Bridge(client, robot, out_dir=Path(tmp)) as bridge,
        ):
            result = bridge.run()
        if not result.succeeded:
            print(f"{args.scene} failed: {result.reason}", file=sys.stderr)
            return 1
        # The recovered grasp: the first pick that succeeded after a failed one.
        picks = [s for s in result.steps if s.action == "PickingUpAnObject"]
        chosen = next((s for s in picks if s.succeeded), result.steps[0])
        assert chosen.snapshot is not None
        shutil.copyfile(chosen.snapshot, args.out / "step.png")
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
            page = browser.new_page(viewport={"width": 1500, "height": 1000})
            page.goto(f"{server.url}/ui/#plans?id={result.plans[-1]}")
            page.wait_for_selector("#trace tbody tr")
            page.locator(f"#trace tr[data-step='{chosen.plan_step}'] button").click()
            page.wait_for_selector("#trace img.step")
            page.wait_for_function("document.querySelector('#trace img.step').complete")
            page.screenshot(path=str(args.out / "console.png"), full_page=False)
            browser.close()
    print(f"wrote {args.out / 'console.png'} and {args.out / 'step.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
