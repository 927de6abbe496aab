"""A Python client no one wrote by hand: ``artprof_api_client`` is generated from
client/openapi.json by openapi-python-client (``scripts/generate_clients.py python``).

    PYTHONPATH=<generated dir> python generated_python.py http://127.0.0.1:8000 [token]

Prints one JSON line per step, for the test (and a reader) to check.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from artprof_api_client import AuthenticatedClient, Client
from artprof_api_client.api.health import health
from artprof_api_client.api.knowledge import assert_triples
from artprof_api_client.api.perception import post_detections
from artprof_api_client.api.plans import create_plan, next_action, report_result
from artprof_api_client.api.queries import create_query, finish_query, next_solution, run_query
from artprof_api_client.models import (
    ChangeResult,
    CreatePlan,
    CreateQuery,
    CreateQueryMode,
    CreateQueryResult,
    Detection3DArray,
    ErrorBody,
    FinishResult,
    Health,
    IngestResponse,
    LiteralIn,
    NextAction,
    NextSolutionResult,
    NextSolutionResultStatus,
    PlanCreated,
    ReportResult,
    ReportResultStatus,
    RunQuery,
    TripleBatch,
    TripleIn,
)

OBJECTS = "http://artprof.org/kb/object/"
ROBOT = "http://artprof.org/kb/robot/youbot1"
# The robot at the origin with a 0.6 m reach; the apple within reach, the plate not.
THINGS = {
    "apple_1": ("apple", 0.4, 0.1, 0.8, 0.08),
    "plate_1": ("plate", 2.0, 1.5, 0.75, 0.25),
}


def show(step: str, **values: Any) -> None:
    print(json.dumps({"step": step, **values}), flush=True)


def must(what: str, value: Any, expected: type) -> Any:
    """The generated ``sync`` returns the parsed 2xx model, an ErrorBody, or None."""
    if not isinstance(value, expected):
        raise SystemExit(f"{what}: expected {expected.__name__}, got {value!r}")
    return value


def detections(clock: int) -> Detection3DArray:
    return Detection3DArray.from_dict(
        {
            "header": {"stamp": {"sec": clock, "nanosec": 0}, "frame_id": "map"},
            "detections": [
                {
                    "id": name,
                    "results": [{"hypothesis": {"class_id": label, "score": 0.95}}],
                    "bbox": {
                        "center": {"position": {"x": x, "y": y, "z": z}},
                        "size": {"x": size, "y": size, "z": size},
                    },
                }
                for name, (label, x, y, z, size) in THINGS.items()
            ],
        }
    )


def facts(x: float, y: float) -> list[TripleIn]:
    def double(value: float) -> LiteralIn:
        return LiteralIn(value=value, datatype="xsd:double")

    return [
        TripleIn(subject=ROBOT, predicate="rdf:type", object_="artprof:YouBot"),
        TripleIn(subject=ROBOT, predicate="artprof:positionX", object_=double(x)),
        TripleIn(subject=ROBOT, predicate="artprof:positionY", object_=double(y)),
        TripleIn(subject=ROBOT, predicate="artprof:armReach", object_=double(0.6)),
    ]


def main(base_url: str, token: str | None = None) -> None:
    client: Client = (
        AuthenticatedClient(base_url=base_url, token=token, timeout=30.0)  # type: ignore[assignment]
        if token
        else Client(base_url=base_url, timeout=30.0)
    )
    with client as c:
        up = must("health", health.sync(client=c), Health)
        show("health", status=up.status, version=up.version)

        # json_prolog's incremental protocol: query, next_solution until none, finish.
        body = CreateQuery(query="member(X, [a, b, c])", mode=CreateQueryMode.INCREMENTAL)
        created = must("createQuery", create_query.sync(client=c, body=body), CreateQueryResult)
        solutions = []
        while True:
            step = must(
                "nextSolution", next_solution.sync(created.id, client=c), NextSolutionResult
            )
            if step.status == NextSolutionResultStatus.NO_SOLUTION:
                break
            solutions.append(step.solution.to_dict())
        done = must("finishQuery", finish_query.sync(created.id, client=c), FinishResult)
        show("query", id=created.id, solutions=solutions, finished=done.finished)

        # A documented error parses as the generated ErrorBody model.
        bad = must(
            "runQuery", run_query.sync(client=c, body=RunQuery(query="member(X, [a")), ErrorBody
        )
        show("error", error=bad.error, details=bad.details.to_dict())

        ingest = must(
            "postDetections", post_detections.sync(client=c, body=detections(1)), IngestResponse
        )
        show(
            "detections",
            objects=[
                {"object": o.object_, "class": o.class_, "status": o.status} for o in ingest.objects
            ],
        )
        must(
            "assertTriples",
            assert_triples.sync(client=c, body=TripleBatch(triples=facts(0.0, 0.0))),
            ChangeResult,
        )

        plan = must(
            "createPlan",
            create_plan.sync(client=c, body=CreatePlan(task="artprof:TakeAnAppleToPlate")),
            PlanCreated,
        )
        state = must("nextAction", next_action.sync(plan.id, client=c), NextAction)
        robot = (0.0, 0.0)
        actions = []
        for _ in range(20):
            if state.done:
                break
            action = state.action
            kind = action.type_.rsplit("#", 1)[-1]
            target = (action.object_acted_on or "").removeprefix(OBJECTS)
            actions.append(f"{kind}({target})")
            # As the scripted world does: every step succeeds; navigating moves the robot
            # next to its target, and the robot reports where it is now.
            if kind == "NavigatingTo" and target in THINGS:
                _, x, y, _, _ = THINGS[target]
                robot = (x - 0.3, y)
            report = ReportResult(status=ReportResultStatus.SUCCEEDED, facts=facts(*robot))
            state = must(
                "reportResult",
                report_result.sync(plan.id, state.step, client=c, body=report),
                NextAction,
            )
        show("plan", id=plan.id, done=state.done, status=str(state.status), actions=actions)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8000", *sys.argv[2:3])
