"""``artprof-ros``: a ROS 1 node that puts an ARTProF server on a ROS master.

::

    ROS_MASTER_URI=http://127.0.0.1:11311 artprof-ros --server http://127.0.0.1:8000 \\
        --labels labels.txt

It talks to the server over HTTP only (the ``artprof`` client; bearer token from
``ARTPROF_TOKEN``) and offers:

==============================================  =====================================
``/json_prolog/simple_query`` and ``/rosprolog/query``   ``json_prolog_msgs/PrologQuery``
``{ns}/next_solution``                          ``json_prolog_msgs/PrologNextSolution``
``{ns}/finish``                                 ``json_prolog_msgs/PrologFinish``
``/artprof/create_plan``                        ``artprof_msgs/CreatePlan``
``/artprof/next_action``                        ``artprof_msgs/NextAction``
``/artprof/report_result``                      ``artprof_msgs/ReportResult``
``/artprof/detection_stats``                    ``artprof_msgs/DetectionStats``
topic ``/artprof/detections`` (subscribed)      ``vision_msgs/Detection3DArray``
==============================================  =====================================

Must run under ROS's Python (Debian's ``/usr/bin/python3``, or a venv made from it with
``--system-site-packages``): rospy comes from Debian, not PyPI. Message modules are
generated at first start (:mod:`.messages`). Exit status 2 for a usage or environment
problem (no rospy, bad ROS_IP / ROS_HOSTNAME, unreadable labels file).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path
from typing import Any

from artprof import Prolog, PrologException

from .conversion import LabelsError, detection_array_to_json, load_labels
from .forwarder import DetectionForwarder
from .messages import MessageGenerationError, ensure_messages
from .network import RosNetworkError, configure_ros_network
from .plan_bridge import PlanBridge, PlanReply, StepFields
from .prolog_bridge import JsonPrologBridge

SERVER_ENV = "ARTPROF_SERVER"
TOKEN_ENV = "ARTPROF_TOKEN"
DEFAULT_SERVER = "http://127.0.0.1:8000"

logger = logging.getLogger("artprof_ros")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="artprof-ros",
        description="A ROS 1 node offering json_prolog's services, a detection topic and "
        "plan services on top of an ARTProF server.",
    )
    parser.add_argument(
        "--server",
        default=os.environ.get(SERVER_ENV, DEFAULT_SERVER),
        metavar="URL",
        help=f"the server's URL (default ${SERVER_ENV} or {DEFAULT_SERVER}); the bearer "
        f"token comes from ${TOKEN_ENV}",
    )
    parser.add_argument(
        "--labels",
        type=Path,
        metavar="FILE",
        help="class-id labels for the detection topic: line i (from 0) is id i's label",
    )
    parser.add_argument(
        "--detections-topic",
        default="/artprof/detections",
        metavar="TOPIC",
        help="the vision_msgs/Detection3DArray topic (default /artprof/detections; "
        "'' to subscribe none)",
    )
    parser.add_argument(
        "--json-prolog-ns",
        default="/json_prolog",
        metavar="NS",
        help="namespace of json_prolog's services simple_query, next_solution, finish "
        "(default /json_prolog; '' for none)",
    )
    parser.add_argument(
        "--rosprolog-ns",
        default="/rosprolog",
        metavar="NS",
        help="namespace of rosprolog's services query, next_solution, finish "
        "(default /rosprolog; '' for none)",
    )
    parser.add_argument(
        "--plan-ns",
        default="/artprof",
        metavar="NS",
        help="namespace of create_plan, next_action, report_result, detection_stats "
        "(default /artprof)",
    )
    parser.add_argument("--node-name", default="artprof_ros", help="the ROS node name")
    parser.add_argument(
        "--queue-size",
        type=int,
        default=1000,
        metavar="N",
        help="detection messages waiting for the server before the oldest is dropped",
    )
    parser.add_argument(
        "--max-batch",
        type=int,
        default=100,
        metavar="N",
        help="detection messages sent to the server in one batch at most",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="seconds to wait for the server on each request (default 30)",
    )
    return parser


def _join(namespace: str, name: str) -> str:
    return namespace.rstrip("/") + "/" + name


def _fill_step(message: Any, fields: StepFields) -> Any:
    for name, value in vars(fields).items():
        setattr(message, name, value)
    return message


class RosNode:
    """The node's services and subscription (created after ``rospy.init_node``)."""

    def __init__(self, args: argparse.Namespace, labels: list[str]) -> None:
        import rospy
        from artprof_msgs.msg import PlanStep
        from artprof_msgs.srv import (
            CreatePlan,
            CreatePlanResponse,
            DetectionStats,
            DetectionStatsResponse,
            NextAction,
            NextActionResponse,
            ReportResult,
            ReportResultResponse,
        )
        from json_prolog_msgs.srv import (
            PrologFinish,
            PrologFinishResponse,
            PrologNextSolution,
            PrologNextSolutionResponse,
            PrologQuery,
            PrologQueryResponse,
        )
        from vision_msgs.msg import Detection3DArray

        self._rospy = rospy
        self._plan_step = PlanStep
        token = os.environ.get(TOKEN_ENV) or None
        self.prolog = Prolog(args.server, token=token, timeout=args.timeout)
        self.queries = JsonPrologBridge(self.prolog)
        self.plans = PlanBridge(self.prolog)
        self.labels = labels
        self.forwarder = DetectionForwarder(
            self.prolog, token=token, queue_size=args.queue_size, max_batch=args.max_batch
        ).start()

        def on_query(request: Any) -> Any:
            ok, message = self.queries.query(int(request.mode), request.id, request.query)
            return PrologQueryResponse(ok=ok, message=message)

        def on_next(request: Any) -> Any:
            status, solution = self.queries.next_solution(request.id)
            return PrologNextSolutionResponse(status=status, solution=solution)

        def on_finish(request: Any) -> Any:
            self.queries.finish(request.id)
            return PrologFinishResponse()

        self.services = []
        for namespace, query_name in (
            (args.json_prolog_ns, "simple_query"),
            (args.rosprolog_ns, "query"),
        ):
            if not namespace:
                continue
            self.services += [
                rospy.Service(_join(namespace, query_name), PrologQuery, on_query),
                rospy.Service(_join(namespace, "next_solution"), PrologNextSolution, on_next),
                rospy.Service(_join(namespace, "finish"), PrologFinish, on_finish),
            ]

        def plan_reply(response_type: type, reply: PlanReply, step_slot: str) -> Any:
            response = response_type(ok=reply.ok, message=reply.message)
            setattr(response, step_slot, _fill_step(PlanStep(), reply.step))
            if hasattr(response, "plan_id"):
                response.plan_id = reply.plan_id
            return response

        def on_create(request: Any) -> Any:
            reply = self.plans.create(
                request.task, request.object, request.location, request.maxlen, request.retries
            )
            return plan_reply(CreatePlanResponse, reply, "step")

        def on_next_action(request: Any) -> Any:
            return plan_reply(NextActionResponse, self.plans.next(request.plan_id), "step")

        def on_report(request: Any) -> Any:
            detections = None
            if request.with_detections:
                converted = detection_array_to_json(request.detections, self.labels)
                detections = converted.message
                if converted.unknown_class_ids:
                    logger.warning(
                        "report_result for plan %s: class ids without a label in --labels "
                        "left out of its detections: %s",
                        request.plan_id,
                        sorted(set(converted.unknown_class_ids)),
                    )
            reply = self.plans.report(
                request.plan_id,
                request.step,
                request.succeeded,
                request.reason,
                detections,
                request.facts_json,
            )
            return plan_reply(ReportResultResponse, reply, "next")

        def on_stats(request: Any) -> Any:
            del request
            return DetectionStatsResponse(**vars(self.forwarder.stats()))

        self.services += [
            rospy.Service(_join(args.plan_ns, "create_plan"), CreatePlan, on_create),
            rospy.Service(_join(args.plan_ns, "next_action"), NextAction, on_next_action),
            rospy.Service(_join(args.plan_ns, "report_result"), ReportResult, on_report),
            rospy.Service(_join(args.plan_ns, "detection_stats"), DetectionStats, on_stats),
        ]

        self.subscriber = None
        if args.detections_topic:

            def on_detections(message: Any) -> None:
                converted = detection_array_to_json(message, self.labels)
                self.forwarder.submit(converted.message, converted.unknown_class_ids)

            # queue_size=None: rospy calls back from its receive thread and never drops;
            # our own bounded queue drops (counted and warned) when the server is slower.
            self.subscriber = rospy.Subscriber(
                args.detections_topic, Detection3DArray, on_detections, queue_size=None
            )

    def shutdown(self) -> None:
        self.forwarder.stop(timeout=5.0)
        self.queries.finish("*")
        self.prolog.close()


class _RosLogHandler(logging.Handler):
    """Our warnings into rosout (and the node's log), as ROS users look for them."""

    def emit(self, record: logging.LogRecord) -> None:
        import rospy

        text = self.format(record)
        if record.levelno >= logging.ERROR:
            rospy.logerr(text)
        elif record.levelno >= logging.WARNING:
            rospy.logwarn(text)
        else:
            rospy.loginfo(text)


def main(argv: list[str] | None = None) -> int:
    try:
        import rospy
    except ImportError:
        print(
            "artprof-ros: rospy is not importable from this Python "
            f"({sys.executable}). rospy comes from Debian (python3-rospy) for "
            "/usr/bin/python3: run artprof-ros from a venv made with "
            "'/usr/bin/python3 -m venv --system-site-packages' (see the README's ROS section).",
            file=sys.stderr,
        )
        return 2
    args = build_parser().parse_args(rospy.myargv(argv if argv is not None else sys.argv)[1:])
    if args.queue_size < 1 or args.max_batch < 1:
        print("artprof-ros: --queue-size and --max-batch must be at least 1", file=sys.stderr)
        return 2
    try:
        labels = load_labels(args.labels) if args.labels else []
        advertised = configure_ros_network(os.environ)
        ensure_messages()
    except (LabelsError, RosNetworkError, MessageGenerationError) as exc:
        print(f"artprof-ros: {exc}", file=sys.stderr)
        return 2
    rospy.init_node(args.node_name, anonymous=False)
    handler = _RosLogHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    for name in ("artprof_ros",):
        logging.getLogger(name).addHandler(handler)
        logging.getLogger(name).setLevel(logging.INFO)
    node = RosNode(args, labels)
    rospy.on_shutdown(node.shutdown)
    if args.detections_topic and not labels:
        logger.warning(
            "no --labels file: every class id on %s is unknown, so its detections are "
            "left out (and counted)",
            args.detections_topic,
        )
    try:
        node.prolog.health()
    except PrologException as exc:
        logger.warning("the ARTProF server at %s does not answer yet: %s", args.server, exc)
    logger.info(
        "artprof-ros ready: server %s, advertising %s, master %s",
        args.server,
        advertised,
        os.environ["ROS_MASTER_URI"],
    )
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
