"""artprof-ros end to end: a real ROS master, the server on uvicorn, the node, and ROS
callers (rospy service proxies and publishers) in separate processes of ROS's Python."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from live_server import LiveServer
from ros_support import REPO, RosNode, run_caller

import artprof

A = "http://artprof.org/ontology#"
PUBLISHED_MD5 = {
    "PrologQuery": "b98fb21a498cfd5b16c55f4b1f1cfa7d",
    "PrologNextSolution": "b101f472df7bcb78cc53cd5a17ecbda9",
    "PrologFinish": "bbfcda76036ebbe3d36caf7af80b260c",
}
OK, NO_SOLUTION, WRONG_ID, QUERY_FAILED = 3, 0, 1, 2
TOPIC = "/artprof/detections"
EXAMPLE = REPO / "robot_bridge" / "ros" / "examples" / "knowrob_json_prolog.py"


def count(server: LiveServer, goal: str) -> int:
    with artprof.Prolog(server.url) as prolog:
        return int(prolog.once(f"aggregate_all(count, {goal}, N)")["N"])


def test_the_types_have_the_published_md5sums(ros_python: Path, ros_env: dict[str, str]) -> None:
    md5 = run_caller(ros_python, ros_env, "md5")
    assert {name: md5[name] for name in PUBLISHED_MD5} == PUBLISHED_MD5


@pytest.mark.parametrize(
    ("ns", "query_service", "persistent"),
    [("/json_prolog", "simple_query", False), ("/rosprolog", "query", True)],
    ids=["json_prolog", "rosprolog-persistent"],
)
def test_json_prolog_semantics(
    ros_python: Path,
    ros_env: dict[str, str],
    node: RosNode,
    ns: str,
    query_service: str,
    persistent: bool,
) -> None:
    out = run_caller(
        ros_python,
        ros_env,
        "prolog",
        {"ns": ns, "query_service": query_service, "persistent": persistent},
    )
    assert out["incremental_open"] == [True, ""]
    assert out["incremental"] == [[OK, {"X": 1}], [OK, {"X": 2}], [OK, {"X": 3}], [NO_SOLUTION, ""]]
    assert out["after_exhausted"] == [NO_SOLUTION, ""]
    assert out["after_finish"] == WRONG_ID
    # ALL_SOLUTIONS ran the goal to its end when opened; INCREMENTAL one step per call.
    assert out["all_open"] == [True, True]
    assert out["all_seen_before_next"] == [OK, {"L": [1, 2, 3]}]
    assert out["all"] == [[OK, {"X": 1}], [OK, {"X": 2}], [OK, {"X": 3}], [NO_SOLUTION, ""]]
    assert out["incremental_first"] == [OK, {"X": 1}]
    assert out["incremental_seen_after_one"] == [OK, {"L": [1]}]
    assert out["duplicate"][0] is False and "'dup'" in out["duplicate"][1]
    assert out["dup_still_first"] == [OK, {"X": "a"}]
    ok, message, status = out["syntax"]
    assert ok is False and "syntax error" in message and "line 1" in message
    assert status == WRONG_ID
    assert out["unknown_predicate"][0] is False
    assert "no_such_predicate_here/1" in out["unknown_predicate"][1]
    assert out["runtime_error_open"] is True
    status, text = out["runtime_error"]
    assert status == QUERY_FAILED and "foo" in text
    assert out["runtime_error_again"] == QUERY_FAILED
    assert out["runtime_error_after_finish"] == WRONG_ID
    assert out["unknown_mode"][0] is False and "mode" in out["unknown_mode"][1]
    assert out["never_opened"] == WRONG_ID


def test_finish_star_finishes_this_nodes_queries_only(
    ros_python: Path, ros_env: dict[str, str], node: RosNode, ros_server: LiveServer
) -> None:
    with artprof.Prolog(ros_server.url) as prolog, prolog.query("member(Y, [p, q])") as other:
        out = run_caller(
            ros_python,
            ros_env,
            "finish_all",
            {"ns": "/json_prolog", "query_service": "simple_query"},
        )
        assert out["firsts"] == [OK, OK, OK]
        assert out["after"] == [WRONG_ID, WRONG_ID, WRONG_ID]
        assert out["reopened"] == [True, {"X": "z"}]
        assert [s["Y"] for s in other.solutions()] == ["p", "q"]  # an HTTP client's query


def _detection(ids: list[list[Any]], pos: list[float], size: float = 0.08) -> dict[str, Any]:
    return {"ids": ids, "pos": pos, "size": [size, size, size]}


def test_a_published_detection_becomes_an_object(
    ros_python: Path, ros_env: dict[str, str], node: RosNode, ros_server: LiveServer
) -> None:
    message = {
        "sec": 1_700_000_100,
        "frame": "map",
        "detections": [
            _detection([[0, 0.93], [1, 0.05]], [0.4, 0.1, 0.75]),  # apple (bowl unlikely)
            _detection([[3, 0.9]], [1.0, 1.0, 0.7]),  # id 3 has no label
            _detection([[42, 0.9]], [2.0, 1.0, 0.7]),  # beyond the labels file
        ],
    }
    out = run_caller(ros_python, ros_env, "publish", {"topic": TOPIC, "messages": [message]})
    assert out["stats"]["received"] == 1 and out["stats"]["forwarded"] == 1
    assert out["stats"]["unknown_class_ids"] == 2 and out["stats"]["rejected"] == 0
    with artprof.Prolog(ros_server.url) as prolog:
        found = prolog.all_solutions("rdfs_individual_of(O, artprof:'Apple'), object_pose(O, P)")
        assert len(found) == 1
        apple = found[0]["O"]
        stamp = prolog.once(
            f"rdf_has('{apple}', artprof:latestDetection, D), "
            "rdf_has(D, artprof:timestamp, literal(type(_, T)))"
        )
        assert stamp["T"] == pytest.approx(1_700_000_100)
    assert "class ids without a label" in node.log()
    assert "[3, 42]" in node.log()


def test_a_burst_is_batched_and_nothing_is_lost(
    ros_python: Path, ros_env: dict[str, str], node: RosNode, ros_server: LiveServer
) -> None:
    # 300 frames, each one bowl two metres from the previous one: 300 distinct bowls.
    messages = [
        {
            "sec": 1_700_001_000 + i,
            "frame": "burst",
            "detections": [_detection([[1, 0.9]], [2.0 * i, 0.0, 0.7], 0.2)],
        }
        for i in range(300)
    ]
    before = count(ros_server, "rdfs_individual_of(_, artprof:'Bowl')")
    out = run_caller(ros_python, ros_env, "publish", {"topic": TOPIC, "messages": messages})
    stats = out["stats"]
    assert stats["received"] == 300 and stats["forwarded"] == 300
    assert stats["dropped"] == 0 and stats["rejected"] == 0
    # Messages arrive faster than the server answers, so several share a request.
    assert stats["batches"] < 300
    assert count(ros_server, "rdfs_individual_of(_, artprof:'Bowl')") == before + 300


def test_a_refused_message_is_counted_and_warned(
    ros_python: Path, ros_env: dict[str, str], node: RosNode
) -> None:
    flat = {"detections": [{"ids": [[0, 0.9]], "pos": [0.0, 0.0, 0.0], "size": [0.1, 0.0, 0.1]}]}
    out = run_caller(ros_python, ros_env, "publish", {"topic": TOPIC, "messages": [flat]})
    assert out["stats"]["rejected"] == 1 and out["stats"]["forwarded"] == 0
    assert "the server refused a detection message" in node.log()
    assert "size" in node.log()


def test_a_plan_stepped_over_ros(
    ros_python: Path, ros_env: dict[str, str], node: RosNode, ros_server: LiveServer
) -> None:
    robot = "http://artprof.org/kb/robot/youbot1"
    with artprof.Prolog(ros_server.url) as prolog:
        for plan in prolog.list_plans():
            prolog.delete_plan(plan["id"])
        prolog.clear_graph("abox")
        prolog.assert_triples(
            [
                (robot, "rdf:type", A + "YouBot"),
                (robot, A + "positionX", 0.0),
                (robot, A + "positionY", 0.0),
                (robot, A + "armReach", 0.6),
            ]
        )
    frame = {
        "sec": 1_700_002_000,
        "detections": [
            _detection([[0, 0.9]], [0.4, 0.1, 0.75]),
            _detection([[2, 0.9]], [2.0, 1.5, 0.75], 0.22),
        ],
    }
    run_caller(ros_python, ros_env, "publish", {"topic": TOPIC, "messages": [frame]})
    with artprof.Prolog(ros_server.url) as prolog:
        apple = prolog.once("rdfs_individual_of(O, artprof:'Apple')")["O"]
    out = run_caller(
        ros_python,
        ros_env,
        "plan",
        {
            "task": "artprof:TakeAnAppleToPlate",
            "frame": frame,
            "facts_after_pick": [[robot, A + "holds", apple]],
        },
    )
    assert out["unknown_task"][0] is False and "NoSuchTask" in out["unknown_task"][1]
    ok, message, plan_id = out["created"]
    assert ok is True and message == "" and plan_id
    first = out["first"]
    assert first["done"] is False and first["step"] == 1
    assert first["action_type"] == A + "PickingUpAnObject"
    assert first["service_name"] == "pick_top" and first["object"] == apple
    assert out["next"] == first
    assert out["wrong_step"][0] is False and out["wrong_step"][1]
    assert out["bad_facts"][0] is False and "facts_json" in out["bad_facts"][1]
    assert out["after_pick"] == [True, ""]
    second = out["second"]
    assert second["step"] == 2 and second["action_type"] == A + "NavigatingTo"
    assert out["after_failure"] == [True, ""]
    assert out["third"]["step"] == 3 and out["third"]["action_type"] == A + "NavigatingTo"
    assert out["third"]["attempt"] == 2
    assert out["unknown_plan"][0] is False
    with artprof.Prolog(ros_server.url) as prolog:
        history = prolog.get_plan(plan_id)["history"]
    assert [h["status"] for h in history] == ["succeeded", "failed"]
    assert [h["outcome_reason"] for h in history] == ["grasped it", "the path was blocked"]
    assert history[0]["detections"] == 2


@pytest.mark.parametrize("namespace", ["json_prolog", "/rosprolog"])
def test_a_program_written_for_knowrobs_json_prolog_runs_unchanged(
    ros_python: Path, ros_env: dict[str, str], node: RosNode, namespace: str
) -> None:
    done = subprocess.run(
        [str(ros_python), str(EXAMPLE), "--namespace", namespace],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if not line.startswith("[INFO]")]
    assert lines[:4] == [f"Found solution. A = {i}, B = ['x', {i}]" for i in (1, 2, 3, 4)]
    assert lines[4] == 'once: {"X": "http://artprof.org/ontology#Apple"}'
    assert lines[5].startswith("all_solutions: ") and not lines[5].startswith("all_solutions: 0 ")
    assert lines[6].startswith("refused: Prolog query failed: syntax error")


def test_an_unresolvable_ros_hostname_is_refused_at_start(
    ros_python: Path, ros_env: dict[str, str], ros_server: LiveServer
) -> None:
    env = {key: value for key, value in ros_env.items() if key != "ROS_IP"}
    env["ROS_HOSTNAME"] = "no-such-host.invalid"
    done = subprocess.run(
        [str(ros_python.parent / "artprof-ros"), "--server", ros_server.url],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 2
    assert "ROS_HOSTNAME='no-such-host.invalid' does not resolve" in done.stderr
    assert "ROS_IP" in done.stderr


def test_outside_ros_python_the_node_says_how_to_run_it() -> None:
    # decided before running, so that a node failing for another reason fails the test
    if importlib.util.find_spec("rospy") is not None:
        pytest.skip("this Python has rospy: the message is for Pythons without it")
    done = subprocess.run(
        [str(Path(sys.executable).parent / "artprof-ros")],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert "rospy is not importable" in done.stderr
    assert done.returncode == 2
    assert "--system-site-packages" in done.stderr
