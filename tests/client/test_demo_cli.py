"""``artprof demo`` as a user runs it: a subprocess that starts its own server, runs
Experiment 1 and scenes 1-4 in pybullet, and says ``match`` for each; then the new
scenes beyond the paper, in their own section."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pybullet")
pytest.importorskip("matplotlib")

PNG = b"\x89PNG\r\n\x1a\n"
STEPS = {"scene1": 3, "scene2": 4, "scene3": 5, "scene4": 7}


# A deadline against a hang, not a speed check: on a loaded 2-core machine the demo
# (with its captioned pictures) took 146 s; bench/ holds the speed figures.
@pytest.mark.timeout(900)
def test_demo_matches_the_paper(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = subprocess.run(
        [sys.executable, "-m", "artprof.cli", "demo", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=840,
        check=False,
    )
    text = result.stdout
    assert result.returncode == 0, text + result.stderr
    assert "MISMATCH" not in text
    assert "ALL MATCH" in text
    for scene in STEPS:
        assert f"{scene}: match" in text
    # Experiment 1's table: one "match" row per Table 4 object
    for name in ("Orange", "Cup", "Football", "Apple", "Waterbottle", "Watermelon"):
        assert any(
            line.startswith(name) and line.rstrip().endswith("match") for line in text.splitlines()
        )
    assert "total" in text and "server start" in text
    # the new scenes: marked as new, each as the knowledge predicts, never "match"
    from artprof_bridge.beyond import beyond_scenes

    assert "== Beyond the paper (NEW: not in the paper" in text
    for scene in beyond_scenes():
        assert f"{scene} (new): as the knowledge predicts" in text
        assert f"{scene}: match" not in text
    assert (out / "similarity_matrix.png").read_bytes()[:8] == PNG
    for scene, n in STEPS.items():
        pngs = sorted((out / scene).glob("*.png"))
        assert len(pngs) == n, (scene, pngs)
        assert pngs[0].name.startswith("01_") and all(p.read_bytes()[:8] == PNG for p in pngs)
    # scene2's failed pick has a name of its own (it was 01_PickingUpAnObject.png too)
    assert (out / "scene2" / "01_PickingUpAnObject_FAILED.png").is_file()
    # Experiment 1: every column named, which similarity the table shows, a picture per grasp
    header = next(line for line in text.splitlines() if line.startswith("object "))
    assert header.split("  ")[-1].strip() == "vs paper"
    assert "SIM(object, operator's class)" in header
    grasps = sorted((out / "experiment1").glob("*.png"))
    assert len(grasps) == 6 and all(p.read_bytes()[:8] == PNG for p in grasps)
    # the index shows every scene's strip beside the paper's sequence, with local links only
    index = (out / "index.html").read_text()
    for picture in [*grasps, *(out / scene for scene in STEPS)]:
        if picture.is_dir():
            for step in picture.glob("*.png"):
                assert f'src="{step.relative_to(out).as_posix()}"' in index
        else:
            assert f'src="{picture.relative_to(out).as_posix()}"' in index
    assert "the paper's sequence" in index and "http" not in index


def test_demo_against_a_given_server_runs_selected_scenes(tmp_path: Path) -> None:
    from live_server import running_server

    from artprof_server.config import Settings

    with running_server(Settings(query_time_limit=5.0)) as live:
        result = subprocess.run(
            [
                sys.executable,
                "-m",
                "artprof.cli",
                "--server",
                live.url,
                "demo",
                "--out",
                str(tmp_path),
                "--scenes",
                "scene1",
            ],
            capture_output=True,
            text=True,
            timeout=240,
            check=False,
        )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "starting artprof-server" not in result.stdout
    assert "scene1: match" in result.stdout and "scene2" not in result.stdout
