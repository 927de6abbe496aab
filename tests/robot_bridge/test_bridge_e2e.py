"""The robot bridge against a real server (uvicorn on 127.0.0.1) with real pybullet: the
paper's Experiment 2 sequences, determinism, operators added as knowledge, failures in
the simulator, the camera as a perception service, and a server restart mid-run."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import httpx
import pytest
from live_server import LiveServer, free_port

from artprof import Prolog
from artprof_bridge.demo import reset_server
from artprof_bridge.loop import Bridge, BridgeError, ExecutedStep, RetryPolicy
from artprof_bridge.paper import expected_sequence, paper_scenes
from artprof_server.config import Settings

A = "http://artprof.org/ontology#"
PNG = b"\x89PNG\r\n\x1a\n"


def operator_triples(name: str, service: str) -> list[tuple[str, str, object]]:
    """A new PickingUpAnObject operator for Apple, as knowledge (ontology/README.md)."""
    op = A + name
    return [
        (op, "rdf:type", "owl:NamedIndividual"),
        (op, "rdf:type", A + "Algorithm"),
        (op, A + "operatorAction", A + "PickingUpAnObject"),
        (op, A + "objectActedOn", A + "Apple"),
        (op, A + "serviceName", {"value": service}),
        (op, A + "serviceReq", {"value": name + "Req"}),
        (op, A + "serviceRes", {"value": "status"}),
        (op, A + "serviceSrv", {"value": name}),
    ]


@pytest.mark.parametrize("scene", paper_scenes())
def test_scene_yields_the_papers_sequence(
    client: Prolog, make_robot, tmp_path: Path, scene: str
) -> None:
    with Bridge(client, make_robot(scene), out_dir=tmp_path) as bridge:
        result = bridge.run()
    assert result.succeeded, result.reason
    assert result.sequence == expected_sequence(scene)
    # one captioned PNG per executed step: NN_<Action>.png, NN_<Action>_FAILED.png
    pngs = sorted(tmp_path.glob("*.png"))
    assert [p.name for p in pngs] == [
        f"{s.number:02d}_{s.action}{'' if s.succeeded else '_FAILED'}.png" for s in result.steps
    ]
    assert all(p.read_bytes()[:8] == PNG for p in pngs)
    # and the server has each one beside the step in the plan's trace
    for step in result.steps:
        url = f"{client.base_url}/plans/{step.plan_id}/steps/{step.plan_step}/picture"
        assert step.snapshot is not None
        assert httpx.get(url).content == step.snapshot.read_bytes()
    # the server's history agrees with what the robot did
    history = client.get_plan(result.plans[-1])["history"]
    assert [h["status"] for h in history] == [
        "succeeded" if s.succeeded else "failed" for s in result.steps
    ]


def test_scene2_failure_carries_the_simulators_reason(client: Prolog, make_robot) -> None:
    with Bridge(client, make_robot("scene2")) as bridge:
        result = bridge.run()
    first = result.steps[0]
    assert not first.succeeded and "not in the gripper" in first.reason


def test_scene1_twice_is_identical(server: LiveServer, make_robot) -> None:
    runs = []
    for _ in range(2):
        with Prolog(server.url) as client:
            reset_server(client)
            robot = make_robot("scene1")
            with Bridge(client, robot) as bridge:
                result = bridge.run()
            pose = robot.world.pose("apple_1")
            runs.append(
                (result.sequence, [s.succeeded for s in result.steps], pose[0].tolist(), pose[1])
            )
    assert runs[0] == runs[1]
    assert runs[0][0] == expected_sequence("scene1")


def test_an_operator_added_as_knowledge_is_the_one_used(client: Prolog, make_robot) -> None:
    client.assert_triples(operator_triples("pickingUpAppleTop", "pick_top"))
    ranking = client.operators("artprof:PickingUpAnObject", "artprof:Apple")["operators"]
    assert ranking[0]["operator"] == A + "pickingUpAppleTop" and ranking[0]["exact"]
    with Bridge(client, make_robot("scene1")) as bridge:
        result = bridge.run()
    assert result.succeeded, result.reason
    pick = result.steps[0]
    assert pick.action == "PickingUpAnObject" and pick.object == "apple_1"
    assert pick.operator == A + "pickingUpAppleTop" and pick.service == "pick_top"


def test_an_unknown_service_name_is_a_failed_step_not_a_crash(client: Prolog, make_robot) -> None:
    client.assert_triples(operator_triples("pickingUpAppleTeleport", "teleport"))
    with Bridge(client, make_robot("scene1")) as bridge:
        result = bridge.run()
    assert not result.succeeded
    assert result.steps, "the failing step was executed and reported"
    assert all(not s.succeeded and s.service == "teleport" for s in result.steps)
    assert "unknown primitive 'teleport'" in result.steps[0].reason
    # 1 attempt + the server's 3 retries of a failed, still executable action
    assert len(result.steps) == 4
    assert client.get_plan(result.plans[0])["status"] == "failed"


def test_a_pick_refused_as_out_of_reach_is_a_failed_step(client: Prolog, make_robot) -> None:
    """The apple is moved out of reach after the robot last looked: the planner (rightly,
    by what it knows) asks for the pick, the arm refuses it as out of reach, and the fresh
    frame reported with the failure lets the planner drive to the apple first."""
    import pybullet as p

    robot = make_robot("scene1")
    with Bridge(client, robot) as bridge:
        bridge.start()
        world = robot.world
        uid = world.entities["apple_1"].uid
        p.resetBasePositionAndOrientation(
            uid, [0.85, 0.5, 0.74], [0, 0, 0, 1], physicsClientId=world.client
        )
        world.step(60)
        result = bridge.run()
    first = result.steps[0]
    assert first.label == "PickingUpAnObject(apple_1) failed"
    assert "reach" in first.reason
    assert result.succeeded, result.reason
    assert result.sequence[1] == "NavigatingTo(apple_1)"
    assert result.sequence[-1] == "PuttingDownAnObject(apple_1, plate_1)"


def test_camera_is_the_synchronous_perception_service(client: Prolog, make_robot) -> None:
    with Bridge(client, make_robot("scene1")) as bridge:
        bridge.start()
        services = client.request("GET", "/perception/services")["services"]
        assert [s["name"] for s in services] == ["robot_camera"]
        found = client.all_solutions("comp_object_detect(artprof:'Apple', O)")
    assert [s["O"] for s in found] == [bridge.iri_of["apple_1"]]


def test_bridge_survives_a_server_restart(make_robot) -> None:
    """Stop the server after the box is opened in scene 3, bring a new one (empty store)
    up on the same port a moment later: the bridge retries, finds its plan gone, reports
    the world again and finishes the task from where the world is."""
    first = LiveServer(Settings(query_time_limit=5.0)).start()
    port = first.port
    servers = [first]
    restarted = threading.Event()

    def restart_after_open(step: ExecutedStep) -> None:
        if step.action == "OpeningABox" and not restarted.is_set():
            restarted.set()
            first.stop()

            def later() -> None:
                time.sleep(0.8)  # the bridge meets a refused connection first
                servers.append(LiveServer(Settings(query_time_limit=5.0), port).start())

            threading.Thread(target=later, daemon=True).start()

    lines: list[str] = []
    try:
        with (
            Prolog(first.url, timeout=10) as client,
            Bridge(
                client,
                make_robot("scene3"),
                retry=RetryPolicy(initial=0.05, max_delay=0.5, total=30.0),
                log=lines.append,
                on_step=restart_after_open,
            ) as bridge,
        ):
            result = bridge.run()
    finally:
        for live in servers[1:]:
            live.stop()
    assert restarted.is_set()
    assert result.succeeded, result.reason
    assert result.replans == 1 and len(result.plans) == 2
    assert any("unreachable" in line for line in lines)
    assert result.sequence == expected_sequence("scene3")


def test_an_unreachable_server_is_given_up_after_the_retry_time(make_robot) -> None:
    with (
        Prolog(f"http://127.0.0.1:{free_port()}", timeout=2) as client,
        Bridge(
            client, make_robot("scene1"), retry=RetryPolicy(initial=0.05, max_delay=0.1, total=0.5)
        ) as bridge,
    ):
        t0 = time.monotonic()
        with pytest.raises(BridgeError, match="unreachable"):
            bridge.run()
        assert time.monotonic() - t0 < 5


def test_scenes_run_again_and_again_on_one_server(client: Prolog, make_robot) -> None:
    """Issue 16: the bridge takes back what it reported in an earlier run (objects it
    marked artprof:reportedBy, their perception history, its own state) — no
    DELETE /graphs/abox between runs — and leaves what others told the server alone."""
    note = ("http://example.org/note", A + "on", "http://example.org/shelf")
    client.assert_triples([note])
    client.post_detections(
        {
            "header": {"stamp": {"sec": 10, "nanosec": 0}, "frame_id": "map"},
            "detections": [
                {
                    "id": "someone_elses_cup",
                    "results": [{"hypothesis": {"class_id": "cup", "score": 0.9}}],
                    "bbox": {
                        "center": {"position": {"x": 9.0, "y": 9.0, "z": 0.8}},
                        "size": {"x": 0.09, "y": 0.09, "z": 0.11},
                    },
                }
            ],
        }
    )
    for scene in ("scene1", "scene1", "scene4", "scene1"):
        with Bridge(client, make_robot(scene)) as bridge:
            result = bridge.run()
        assert result.succeeded, (scene, result.reason)
        assert result.sequence == expected_sequence(scene), scene
        apples = client.all_solutions("rdf(O, artprof:trackingId, literal(apple_1))")
        assert len(apples) == 1, (scene, apples)  # one apple, not one per run
    assert client.once("rdf('http://example.org/note', artprof:on, X)")  # not ours: kept
    assert client.once("rdf(O, artprof:trackingId, literal(someone_elses_cup))")
