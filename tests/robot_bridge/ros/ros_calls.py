"""ROS callers for the tests: run under ROS's Python as a separate process.

``python ros_calls.py SCENARIO 'JSON payload'`` does what a ROS program does — rospy
service proxies and publishers against the master in ``ROS_MASTER_URI`` — and prints
one JSON line of what it saw; the test asserts on it. The generated message modules
come from ``PYTHONPATH`` (as for any unchanged ROS program).
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import rospy
from artprof_msgs.srv import CreatePlan, DetectionStats, NextAction, ReportResult
from geometry_msgs.msg import Point, Quaternion, Vector3
from json_prolog_msgs.srv import PrologFinish, PrologNextSolution, PrologQuery
from vision_msgs.msg import Detection3D, Detection3DArray, ObjectHypothesisWithPose

TIMEOUT = 60.0


def proxies(ns: str, query_name: str, persistent: bool = False) -> tuple[Any, Any, Any]:
    names = (f"{ns}/{query_name}", f"{ns}/next_solution", f"{ns}/finish")
    for name in names:
        rospy.wait_for_service(name, timeout=TIMEOUT)
    return (
        rospy.ServiceProxy(names[0], PrologQuery, persistent=persistent),
        rospy.ServiceProxy(names[1], PrologNextSolution, persistent=persistent),
        rospy.ServiceProxy(names[2], PrologFinish, persistent=persistent),
    )


def drain(next_solution: Any, query_id: str, limit: int = 20) -> list[list[Any]]:
    """[status, solution] of successive next_solution calls, up to the first non-OK."""
    seen = []
    for _ in range(limit):
        reply = next_solution(id=query_id)
        solution = json.loads(reply.solution) if reply.status == 3 else reply.solution
        seen.append([reply.status, solution])
        if reply.status != 3:
            break
    return seen


def scenario_md5(_: Any) -> dict[str, Any]:
    return {
        "PrologQuery": PrologQuery._md5sum,
        "PrologNextSolution": PrologNextSolution._md5sum,
        "PrologFinish": PrologFinish._md5sum,
        "Detection3DArray": Detection3DArray._md5sum,
    }


def scenario_prolog(payload: dict[str, Any]) -> dict[str, Any]:
    """json_prolog's semantics through one namespace."""
    query, next_solution, finish = proxies(
        payload["ns"], payload["query_service"], payload.get("persistent", False)
    )
    out: dict[str, Any] = {}
    opened = query(mode=1, id="inc", query="member(X, [1, 2, 3])")
    out["incremental_open"] = [opened.ok, opened.message]
    out["incremental"] = drain(next_solution, "inc")
    again = next_solution(id="inc")
    out["after_exhausted"] = [again.status, again.solution]
    finish(id="inc")
    gone = next_solution(id="inc")
    out["after_finish"] = gone.status

    # Mode semantics through side effects: ALL_SOLUTIONS runs the goal to the end when
    # the query is opened, INCREMENTAL one solution per next_solution.
    # The facts are named after the namespace: each run starts with none of them.
    tag = payload["ns"].strip("/")
    seen_all = query(mode=0, id="all", query=f"between(1, 3, X), assertz(all_seen_{tag}(X))")
    count = query(mode=0, id="count_all", query=f"findall(_S, all_seen_{tag}(_S), L)")
    out["all_open"] = [seen_all.ok, count.ok]
    out["all_seen_before_next"] = drain(next_solution, "count_all")[0]
    out["all"] = drain(next_solution, "all")
    finish(id="count_all")
    finish(id="all")
    query(mode=1, id="lazy", query=f"between(1, 3, X), assertz(inc_seen_{tag}(X))")
    first = next_solution(id="lazy")
    query(mode=0, id="count_inc", query=f"findall(_S, inc_seen_{tag}(_S), L)")
    out["incremental_first"] = [first.status, json.loads(first.solution)]
    out["incremental_seen_after_one"] = drain(next_solution, "count_inc")[0]
    finish(id="lazy")
    finish(id="count_inc")

    query(mode=1, id="dup", query="member(X, [a])")
    duplicate = query(mode=1, id="dup", query="member(X, [b])")
    out["duplicate"] = [duplicate.ok, duplicate.message]
    out["dup_still_first"] = drain(next_solution, "dup")[0]
    finish(id="dup")

    bad = query(mode=1, id="syntax", query="member(X, [1, 2")
    out["syntax"] = [bad.ok, bad.message, next_solution(id="syntax").status]
    unknown = query(mode=1, id="unknown", query="no_such_predicate_here(X)")
    out["unknown_predicate"] = [unknown.ok, unknown.message]
    failing = query(mode=1, id="fails", query="X is 1 + foo")
    out["runtime_error_open"] = failing.ok
    failed = next_solution(id="fails")
    out["runtime_error"] = [failed.status, failed.solution]
    out["runtime_error_again"] = next_solution(id="fails").status
    finish(id="fails")
    out["runtime_error_after_finish"] = next_solution(id="fails").status
    out["unknown_mode"] = list((lambda r: [r.ok, r.message])(query(mode=7, id="m", query="true")))
    out["never_opened"] = next_solution(id="never-opened").status
    finish(id="never-opened")  # json_prolog's finish of an unknown id is no error
    return out


def scenario_finish_all(payload: dict[str, Any]) -> dict[str, Any]:
    query, next_solution, finish = proxies(payload["ns"], payload["query_service"])
    for name in ("a", "b", "c"):
        query(mode=1, id=name, query="member(X, [1, 2, 3])")
    firsts = [next_solution(id=name).status for name in ("a", "b", "c")]
    finish(id="*")
    after = [next_solution(id=name).status for name in ("a", "b", "c")]
    reopened = query(mode=1, id="a", query="member(X, [z])")
    reopened_first = json.loads(next_solution(id="a").solution)
    finish(id="a")
    return {"firsts": firsts, "after": after, "reopened": [reopened.ok, reopened_first]}


def detection_array(spec: dict[str, Any]) -> Detection3DArray:
    """A ROS 1 Detection3DArray from a compact spec (see the tests)."""
    message = Detection3DArray()
    message.header.stamp = rospy.Time(spec.get("sec", 1_700_000_000), spec.get("nsec", 0))
    message.header.frame_id = spec.get("frame", "map")
    for item in spec["detections"]:
        detection = Detection3D()
        for class_id, score in item["ids"]:
            hypothesis = ObjectHypothesisWithPose()
            hypothesis.id = class_id
            hypothesis.score = score
            detection.results.append(hypothesis)
        detection.bbox.center.position = Point(*item["pos"])
        if "orientation" in item:
            detection.bbox.center.orientation = Quaternion(*item["orientation"])
        detection.bbox.size = Vector3(*item["size"])
        message.detections.append(detection)
    return message


def stats(service: str = "/artprof/detection_stats") -> dict[str, int]:
    rospy.wait_for_service(service, timeout=TIMEOUT)
    reply = rospy.ServiceProxy(service, DetectionStats)()
    return {
        name: int(getattr(reply, name))
        for name in (
            "received",
            "forwarded",
            "dropped",
            "rejected",
            "unknown_class_ids",
            "batches",
            "queued",
        )
    }


def scenario_publish(payload: dict[str, Any]) -> dict[str, Any]:
    """Publish the messages (synchronously: queue_size=None), then wait until the node
    has handled all of them (forwarded, rejected or dropped) and return its counters."""
    before = stats()
    publisher = rospy.Publisher(payload["topic"], Detection3DArray, queue_size=None)
    deadline = time.monotonic() + TIMEOUT
    while publisher.get_num_connections() == 0:
        if time.monotonic() > deadline:
            raise SystemExit("no subscriber connected")
        time.sleep(0.02)
    messages = [detection_array(spec) for spec in payload["messages"]]
    repeat = int(payload.get("repeat", 1))
    started = time.perf_counter()
    for _ in range(repeat):
        for message in messages:
            publisher.publish(message)
    published = time.perf_counter() - started
    expected = before["received"] + repeat * len(messages)
    while True:
        now = stats()
        handled = now["forwarded"] + now["rejected"] + now["dropped"]
        if now["received"] >= expected and handled >= expected and now["queued"] == 0:
            break
        if time.monotonic() > deadline:
            raise SystemExit(f"the node did not handle every message: {now}")
        time.sleep(0.01)
    elapsed = time.perf_counter() - started
    delta = {name: now[name] - before[name] for name in now}
    delta["queued"] = now["queued"]
    return {"stats": delta, "published_s": published, "handled_s": elapsed}


def scenario_stats(payload: dict[str, Any] | None) -> dict[str, int]:
    return stats(*([payload["stats_service"]] if payload else []))


def scenario_publish_unanswered(payload: dict[str, Any]) -> dict[str, Any]:
    """Publish to a node whose server does not answer: wait until the node has received
    every message and return its counters (nothing can be forwarded yet)."""
    service = payload["stats_service"]
    publisher = rospy.Publisher(payload["topic"], Detection3DArray, queue_size=None)
    deadline = time.monotonic() + TIMEOUT
    while publisher.get_num_connections() == 0:
        if time.monotonic() > deadline:
            raise SystemExit("no subscriber connected")
        time.sleep(0.02)
    for spec in payload["messages"]:
        publisher.publish(detection_array(spec))
    while stats(service)["received"] < len(payload["messages"]):
        if time.monotonic() > deadline:
            raise SystemExit(f"the node did not receive every message: {stats(service)}")
        time.sleep(0.02)
    return stats(service)


def step_fields(step: Any) -> dict[str, Any]:
    return {
        name: getattr(step, name)
        for name in (
            "done",
            "status",
            "step",
            "action",
            "action_type",
            "object",
            "location",
            "operator",
            "service_name",
            "similarity",
            "reason",
            "depth",
            "attempt",
        )
    }


def scenario_plan(payload: dict[str, Any]) -> dict[str, Any]:
    for name in ("create_plan", "next_action", "report_result"):
        rospy.wait_for_service(f"/artprof/{name}", timeout=TIMEOUT)
    create = rospy.ServiceProxy("/artprof/create_plan", CreatePlan)
    next_action = rospy.ServiceProxy("/artprof/next_action", NextAction)
    report = rospy.ServiceProxy("/artprof/report_result", ReportResult)
    out: dict[str, Any] = {}
    unknown = create(task="artprof:NoSuchTask", object="", location="", maxlen=-1, retries=-1)
    out["unknown_task"] = [unknown.ok, unknown.message]
    created = create(task=payload["task"], object="", location="", maxlen=-1, retries=-1)
    out["created"] = [created.ok, created.message, created.plan_id]
    out["first"] = step_fields(created.step)
    plan_id = created.plan_id
    out["next"] = step_fields(next_action(plan_id=plan_id).step)
    wrong = report(
        plan_id=plan_id,
        step=created.step.step + 1,
        succeeded=True,
        reason="",
        with_detections=False,
        detections=Detection3DArray(),
        facts_json="",
    )
    out["wrong_step"] = [wrong.ok, wrong.message]
    bad_facts = report(
        plan_id=plan_id,
        step=created.step.step,
        succeeded=True,
        reason="",
        with_detections=False,
        detections=Detection3DArray(),
        facts_json="{",
    )
    out["bad_facts"] = [bad_facts.ok, bad_facts.message]
    done = report(
        plan_id=plan_id,
        step=created.step.step,
        succeeded=True,
        reason="grasped it",
        with_detections=True,
        detections=detection_array(payload["frame"]),
        facts_json=json.dumps(payload["facts_after_pick"]),
    )
    out["after_pick"] = [done.ok, done.message]
    out["second"] = step_fields(done.next)
    failed = report(
        plan_id=plan_id,
        step=done.next.step,
        succeeded=False,
        reason="the path was blocked",
        with_detections=False,
        detections=Detection3DArray(),
        facts_json="",
    )
    out["after_failure"] = [failed.ok, failed.message]
    out["third"] = step_fields(failed.next)
    missing = next_action(plan_id="no-such-plan")
    out["unknown_plan"] = [missing.ok, missing.message]
    return out


SCENARIOS = {
    "md5": scenario_md5,
    "prolog": scenario_prolog,
    "finish_all": scenario_finish_all,
    "publish": scenario_publish,
    "stats": scenario_stats,
    "publish_unanswered": scenario_publish_unanswered,
    "plan": scenario_plan,
}


def main() -> None:
    argv = rospy.myargv(sys.argv)
    scenario, payload = argv[1], json.loads(argv[2]) if len(argv) > 2 else None
    rospy.init_node(f"artprof_test_{scenario}", anonymous=True, disable_signals=True)
    print(json.dumps(SCENARIOS[scenario](payload)), flush=True)
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
