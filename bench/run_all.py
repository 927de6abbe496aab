"""Run every benchmark in this folder, one after the other, and print their tables.

    python bench/run_all.py            # all of them (a few minutes on 2 cores)
    python bench/run_all.py core demo  # some of them

Each benchmark is also runnable alone (``python bench/bench_<name>.py --help``).
Figures are medians; the machines are noisy, so compare ratios within one run.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = [
    "anchors",
    "core",
    "sparql",
    "perception",
    "operators",
    "planning",
    "events",
    "hints",
    "demo",
    "ros",
]


def main(argv: list[str]) -> int:
    names = argv or ORDER
    failed = []
    for name in names:
        script = HERE / f"bench_{name}.py"
        print(f"\n# bench_{name}.py\n", flush=True)
        start = time.monotonic()
        result = subprocess.run([sys.executable, str(script)], check=False)
        print(f"\n(bench_{name}.py took {time.monotonic() - start:.0f} s)", flush=True)
        if result.returncode != 0:
            failed.append(name)
    if failed:
        print(f"\nfailed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
