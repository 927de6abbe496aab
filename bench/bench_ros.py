"""ROS 1 through artprof-ros: next_solution round trips and detections per second.

    python bench/bench_ros.py [--calls 500] [--messages 2000]

Starts ``artprof-server`` (child process), ``rosmaster --core`` and ``artprof-ros`` (in
ROS's Python venv, as tests/robot_bridge/ros builds it), then runs the ROS side of each
measurement in a separate rospy process (this same file with ``--ros-side``):

* ``next_solution`` round trip on an open incremental query, with a persistent
  ``rospy.ServiceProxy`` (one TCP connection) and a non-persistent one (rospy's default:
  a connection and header exchange per call), against ``POST /queries/{id}/next`` over
  keep-alive HTTP (the floor the node adds to);
* detections through the topic: ``--messages`` Detection3DArray messages published as
  fast as rospy can, timed until the node reports all of them forwarded (its
  ``/artprof/detection_stats``), against posting the same messages one by one over HTTP.

Needs the Debian packages of scripts/system_packages.txt (ROS block).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()
GOAL = "between(1, inf, X)"


# --- the ROS side (runs under ROS's Python) --------------------------------------------


def _ros_side(kind: str, count: int) -> dict[str, Any]:
    import rospy
    from artprof_msgs.srv import DetectionStats
    from json_prolog_msgs.srv import PrologFinish, PrologNextSolution, PrologQuery
    from vision_msgs.msg import Detection3D, Detection3DArray, ObjectHypothesisWithPose

    rospy.init_node("artprof_bench", anonymous=True, disable_signals=True)
    for name in ("/json_prolog/simple_query", "/artprof/detection_stats"):
        rospy.wait_for_service(name, timeout=60)
    if kind == "roundtrip":
        query = rospy.ServiceProxy("/json_prolog/simple_query", PrologQuery)
        finish = rospy.ServiceProxy("/json_prolog/finish", PrologFinish)
        out: dict[str, Any] = {}
        for persistent in (True, False):
            proxy = rospy.ServiceProxy(
                "/json_prolog/next_solution", PrologNextSolution, persistent=persistent
            )
            query_id = f"bench-{persistent}"
            assert query(mode=1, id=query_id, query=GOAL).ok
            for _ in range(20):
                proxy(id=query_id)
            times = []
            for _ in range(count):
                start = time.perf_counter()
                reply = proxy(id=query_id)
                times.append(time.perf_counter() - start)
                assert reply.status == 3
            finish(id=query_id)
            proxy.close()
            out["persistent" if persistent else "non-persistent"] = times
        return out
    stats = rospy.ServiceProxy("/artprof/detection_stats", DetectionStats)
    publisher = rospy.Publisher("/artprof/detections", Detection3DArray, queue_size=None)
    while publisher.get_num_connections() == 0:
        time.sleep(0.01)
    messages = []
    for i in range(count):
        message = Detection3DArray()
        message.header.stamp = rospy.Time(1_700_000_000 + i)
        message.header.frame_id = "map"
        detection = Detection3D()
        hypothesis = ObjectHypothesisWithPose()
        hypothesis.id, hypothesis.score = 0, 0.9
        detection.results.append(hypothesis)
        detection.bbox.center.position.x = 0.4 + 0.001 * (i % 10)  # one apple, jittering
        detection.bbox.center.orientation.w = 1.0
        detection.bbox.size.x = detection.bbox.size.y = detection.bbox.size.z = 0.08
        message.detections.append(detection)
        messages.append(message)
    before = stats()
    start = time.perf_counter()
    for message in messages:
        publisher.publish(message)
    published = time.perf_counter() - start
    while True:
        now = stats()
        if (
            now.forwarded
            + now.rejected
            + now.dropped
            - (before.forwarded + before.rejected + before.dropped)
            >= count
        ):
            break
        time.sleep(0.005)
    elapsed = time.perf_counter() - start
    return {
        "published_s": published,
        "elapsed_s": elapsed,
        "forwarded": now.forwarded - before.forwarded,
        "dropped": now.dropped - before.dropped,
        "rejected": now.rejected - before.rejected,
        "batches": now.batches - before.batches,
    }


# --- the orchestrator (runs in the project's venv) -------------------------------------


def _http_reference(url: str, calls: int, messages: int) -> dict[str, Any]:
    import artprof

    with artprof.Prolog(url) as prolog:
        reply = prolog.request("POST", "/queries", json={"query": GOAL, "mode": "incremental"})
        path = f"/queries/{reply['id']}/next"
        for _ in range(20):
            prolog.request("POST", path)
        times = []
        for _ in range(calls):
            start = time.perf_counter()
            prolog.request("POST", path)
            times.append(time.perf_counter() - start)
        prolog.request("DELETE", f"/queries/{reply['id']}")
        frame = {
            "header": {"stamp": {"sec": 1_700_100_000, "nanosec": 0}, "frame_id": "map"},
            "detections": [
                {
                    "results": [{"hypothesis": {"class_id": "apple", "score": 0.9}}],
                    "bbox": {
                        "center": {"position": {"x": 0.4, "y": 0.0, "z": 0.0}},
                        "size": {"x": 0.08, "y": 0.08, "z": 0.08},
                    },
                }
            ],
        }
        start = time.perf_counter()
        for i in range(messages):
            frame["header"]["stamp"]["sec"] = 1_700_100_000 + i
            prolog.post_detections(frame)
        posted = time.perf_counter() - start
    return {"next": times, "post_per_s": messages / posted}


def _ms(values: list[float]) -> tuple[float, float]:
    ordered = sorted(values)
    return statistics.median(ordered) * 1000, ordered[int(0.99 * (len(ordered) - 1))] * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=500, help="next_solution calls per proxy")
    parser.add_argument("--messages", type=int, default=2000, help="detection messages")
    parser.add_argument("--ros-side", nargs=2, metavar=("KIND", "COUNT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.ros_side:
        print(json.dumps(_ros_side(args.ros_side[0], int(args.ros_side[1]))))
        return

    sys.path.insert(0, str(HERE.parent))
    sys.path.insert(0, str(HERE.parents[1] / "tests" / "robot_bridge" / "ros"))
    from _common import print_table, server_process
    from ros_support import artprof_ros, generated_messages, ros_environment, ros_master, ros_venv

    python = ros_venv()
    with tempfile.TemporaryDirectory() as tmp, server_process() as url:
        home = Path(tmp)
        labels = home / "labels.txt"
        labels.write_text("apple\n")
        with ros_master(home) as master:
            env = ros_environment(master, home, home / "msgs")
            env["PYTHONPATH"] = generated_messages(python, env)
            # A queue that holds the whole burst: this measures throughput, not drops.
            node_args = ["--labels", str(labels), "--queue-size", str(args.messages + 1)]
            with artprof_ros(python, env, url, node_args, log_path=home / "node.log"):

                def ros_side(kind: str, count: int) -> dict[str, Any]:
                    done = subprocess.run(
                        [str(python), str(HERE), "--ros-side", kind, str(count)],
                        env=env,
                        capture_output=True,
                        text=True,
                        timeout=600,
                        check=True,
                    )
                    return json.loads(done.stdout.strip().splitlines()[-1])

                roundtrip = ros_side("roundtrip", args.calls)
                topic = ros_side("detections", args.messages)
            reference = _http_reference(url, args.calls, min(args.messages, 1000))

    floor, floor_p99 = _ms(reference["next"])
    rows: list[list[object]] = [["HTTP POST /queries/{id}/next (floor)", floor, floor_p99, 1.0]]
    for name in ("persistent", "non-persistent"):
        p50, p99 = _ms(roundtrip[name])
        rows.append([f"ROS next_solution, {name} proxy", p50, p99, p50 / floor])
    print_table(
        f"next_solution round trip, {args.calls} calls (ms)",
        ["path", "p50", "p99", "p50 / floor"],
        rows,
    )
    rate = topic["forwarded"] / topic["elapsed_s"]
    print_table(
        f"detections, {args.messages} messages of one detection",
        ["path", "messages/s", "batches", "dropped", "rejected"],
        [
            [
                "ROS topic → artprof-ros → server",
                rate,
                topic["batches"],
                topic["dropped"],
                topic["rejected"],
            ],
            ["HTTP POST /detections one by one", reference["post_per_s"], "-", "-", "-"],
        ],
    )
    print(f"(rospy published the {args.messages} messages in {topic['published_s']:.2f} s)")


if __name__ == "__main__":
    main()
