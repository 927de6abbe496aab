"""The knowledge subcommands of ``artprof``: operators, similarity, similarity-matrix,
detections, plan — subprocesses against a real server of their own."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from client_support import artprof_cli
from live_server import running_server

from artprof_server.config import Settings

FRAME = {
    "header": {"stamp": {"sec": 1_700_000_000, "nanosec": 0}, "frame_id": "map"},
    "detections": [
        {
            "id": "apple_1",
            "results": [{"hypothesis": {"class_id": "apple", "score": 0.9}}],
            "bbox": {
                "center": {"position": {"x": 0.4, "y": 0.1, "z": 0.75}},
                "size": {"x": 0.08, "y": 0.08, "z": 0.08},
            },
        }
    ],
}


@pytest.fixture(scope="module")
def url() -> Iterator[str]:
    with running_server(Settings(query_time_limit=5.0)) as live:
        yield live.url


def test_operators(url: str) -> None:
    result = artprof_cli(url, "operators", "artprof:PickingUpAnObject", "artprof:Apple")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == "artprof:PickingUpAnObject on artprof:Apple:"
    assert lines[3].split()[:2] == ["1", "artprof:pickingUpOrange"]


def test_similarity_explains_each_feature(url: str) -> None:
    result = artprof_cli(url, "similarity", "artprof:Apple", "artprof:Orange")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("SIM(artprof:Apple, artprof:Orange) = 0.")
    assert "feature" in result.stdout and "sum =" in result.stdout


def test_similarity_matrix_prints_and_plots(url: str, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "m.png"
    result = artprof_cli(
        url,
        "similarity-matrix",
        "artprof:Apple",
        "artprof:Orange",
        "artprof:Cup",
        "--out",
        str(png),
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["Apple", "Orange", "Cup"]
    assert [line.split()[0] for line in lines[1:4]] == ["Apple", "Orange", "Cup"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_detections_and_plan(url: str, tmp_path: Path) -> None:
    # No apple has been seen yet and nothing could hide one: the plan fails, and so does
    # the command (it exited 0 before issue 16). (Without a robot but with the apple seen,
    # the plan no longer fails: since issue 19 it navigates to the apple first.)
    created = artprof_cli(url, "plan", "artprof:TakeAnAppleToPlate", "--json")
    assert created.returncode == 1, created.stderr
    plan_id = json.loads(created.stdout)["id"]
    shown = artprof_cli(url, "plan", "show", plan_id)
    assert shown.returncode == 1
    assert shown.stdout.startswith(f"plan {plan_id} (artprof:TakeAnAppleToPlate): failed")
    assert "task steps: artprof:PickingUpAnObject" in shown.stdout
    assert f"plan {plan_id} failed" in shown.stderr
    frame = tmp_path / "frame.json"
    frame.write_text(json.dumps(FRAME))
    result = artprof_cli(url, "detections", str(frame))
    assert result.returncode == 0, result.stderr
    assert "apple_1" in result.stdout and "artprof:Apple" in result.stdout
    # With a robot beside the apple the plan runs: exit 0.
    robot = "http://artprof.org/kb/robot/cli_bot"
    facts = [(robot, "rdf:type", "artprof:YouBot")] + [
        (robot, f"artprof:{name}", {"value": value, "datatype": "xsd:double"})
        for name, value in [
            ("positionX", 0.3),
            ("positionY", 0.0),
            ("positionZ", 0.0),
            ("yaw", 0.0),
            ("armReach", 0.6),
        ]
    ]
    httpx.post(
        url + "/triples",
        json={"triples": [{"subject": s, "predicate": p, "object": o} for s, p, o in facts]},
    ).raise_for_status()
    running = artprof_cli(url, "plan", "artprof:TakeAnAppleToPlate")
    assert running.returncode == 0, running.stdout + running.stderr
    assert "): running" in running.stdout and "next: step 1" in running.stdout
    missing = artprof_cli(url, "plan", "show", "no_such_plan")
    assert missing.returncode == 1 and "not_found" in missing.stderr
    usage = artprof_cli(url, "plan", "show")
    assert usage.returncode == 2


@pytest.mark.parametrize(
    ("args", "meant"),
    [
        (["similarity", "artprof:Aple", "artprof:Orange"], "artprof:Apple"),
        (["operators", "artprof:PickingUpAnObjec", "artprof:Apple"], "artprof:PickingUpAnObject"),
        (["plan", "artprof:TakeAnAppleToPlat"], "artprof:TakeAnAppleToPlate"),
    ],
)
def test_a_misspelled_iri_fails_and_says_what_was_meant(
    url: str, args: list[str], meant: str
) -> None:
    result = artprof_cli(url, *args)
    assert result.returncode == 1
    first = result.stderr.splitlines()[0]
    assert first.startswith("error: not_found: unknown "), result.stderr
    assert f"did you mean {meant}" in first, result.stderr


def test_the_sample_detection_file_ships_and_is_accepted(url: str) -> None:
    sample = Path(__file__).resolve().parents[2] / "client" / "examples" / "detections.json"
    result = artprof_cli(url, "detections", str(sample))
    assert result.returncode == 0, result.stderr
    for shown in ("artprof:Apple", "artprof:Cup", "artprof:Plate", "apple_1", "cup_1"):
        assert shown in result.stdout
