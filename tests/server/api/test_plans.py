"""Dynamic task planning over HTTP: a scripted world answers each step as the robot would
(outcome + detections + its own state), through the app with the shipped ontology and
rules. Experiment 2's four scenes, failures, retries, a container added as knowledge
only, independent plans, the API's errors, and the temporary knowledge."""

from __future__ import annotations

import sys
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from artprof_server.api.app import create_app
from artprof_server.config import Settings
from artprof_server.services import Services

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "planning"))
from planning_world import OBJECT_NS, Thing, World, scene

TASK = "artprof:TakeAnAppleToPlate"
A = "http://artprof.org/ontology#"


def build_planning_app(settings: Settings) -> tuple[Any, Services]:
    """The app exactly as ``artprof-server`` builds it."""
    app = create_app(settings)
    return app, app.state.services


@pytest.fixture
async def http() -> AsyncIterator[httpx.AsyncClient]:
    app, _ = build_planning_app(Settings(query_time_limit=2.0))
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as c:
        yield c


async def observe(http: httpx.AsyncClient, world: World) -> None:
    """The robot's first look around and its own state, before any plan."""
    reply = await http.post("/detections", json=world.detections())
    assert reply.status_code == 200, reply.text
    reply = await http.post("/triples", json={"triples": world.facts()})
    assert reply.status_code == 200, reply.text


async def run_plan(
    http: httpx.AsyncClient, world: World, plan_id: str, limit: int = 40
) -> dict[str, Any]:
    """Execute steps until the plan is done; the final state."""
    state = (await http.get(f"/plans/{plan_id}/next")).json()
    for _ in range(limit):
        if state["done"]:
            return state
        ok = world.execute(state)
        reply = await http.post(
            f"/plans/{plan_id}/actions/{state['step']}/result", json=world.result(ok)
        )
        assert reply.status_code == 200, reply.text
        state = reply.json()
    raise AssertionError(f"plan did not end in {limit} steps: {world.log}")


async def plan_scene(
    http: httpx.AsyncClient, world: World, **body: Any
) -> tuple[dict[str, Any], dict[str, Any]]:
    await observe(http, world)
    reply = await http.post("/plans", json={"task": TASK, **body})
    assert reply.status_code == 201, reply.text
    created = reply.json()
    return created, await run_plan(http, world, created["id"])


PICK, PUT, NAV = (
    "PickingUpAnObject(apple_1)",
    "PuttingDownAnObject(apple_1, plate_1)",
    "NavigatingTo",
)
SCENES = {
    1: [PICK, f"{NAV}(plate_1)", PUT],
    2: [PICK, PICK, f"{NAV}(plate_1)", PUT],
    3: [f"{NAV}(box_1)", "OpeningABox(box_1)", PICK, f"{NAV}(plate_1)", PUT],
    4: [
        f"{NAV}(box_1)",
        "OpeningABox(box_1)",
        f"{NAV}(drawer_1)",
        "OpeningADrawer(drawer_1)",
        PICK,
        f"{NAV}(plate_1)",
        PUT,
    ],
}


@pytest.mark.parametrize("number", sorted(SCENES))
async def test_experiment_2_scenes(http: httpx.AsyncClient, number: int) -> None:
    world = scene(number)
    created, final = await plan_scene(http, world)
    assert final == {"done": True, "status": "succeeded", "reason": "every task step was achieved"}
    assert world.log == SCENES[number]
    assert world.holds is None
    plate = world.things["plate_1"]
    assert (world.things["apple_1"].x, world.things["apple_1"].y) == (plate.x, plate.y)
    # The knowledge agrees: the apple is on the plate, the gripper empty.
    reply = await http.post(
        "/query", json={"query": "rdf(O, artprof:on, P), \\+ rdf(_, artprof:holds, _)"}
    )
    assert reply.json()["solutions"] == [{"O": OBJECT_NS + "apple_1", "P": OBJECT_NS + "plate_1"}]
    history = (await http.get(f"/plans/{created['id']}")).json()
    assert history["status"] == "succeeded"
    assert [h["step"] for h in history["history"]] == list(range(1, len(SCENES[number]) + 1))


async def test_steps_carry_reasons_depths_and_operators(http: httpx.AsyncClient) -> None:
    world = scene(4)
    created, _ = await plan_scene(http, world)
    detail = (await http.get(f"/plans/{created['id']}")).json()
    steps = {h["action"]["name"]: h for h in detail["history"]}
    nav_box = steps["NavigatingTo_001"]
    assert nav_box["depth"] == 2
    assert nav_box["action"]["objectActedOn"] == OBJECT_NS + "box_1"
    assert "pre-action for OpeningABox_001(box_1)" in nav_box["reason"]
    assert "within_reach(box_1) unmet" in nav_box["reason"]
    assert "navigate_next_to(box_1)" in nav_box["reason"]
    assert nav_box["operator"]["serviceName"] == "navigate" and nav_box["operator"]["exact"]
    open_box = steps["OpeningABox_001"]
    assert open_box["depth"] == 1
    assert "perceived(artprof:Apple) unmet" in open_box["reason"]
    assert (
        "containment_prior(artprof:fruitInBox, artprof:Fruit, artprof:Box, 1)"
        in (open_box["reason"])
    )
    assert open_box["operator"]["serviceName"] == "open_box_lid"
    assert "artprof:fruitInDrawer" in steps["OpeningADrawer_001"]["reason"]
    pick = steps["PickingUpAnObject_001"]
    assert pick["depth"] == 0 and pick["reason"] == "task step"
    # No operator is made for apples: the most similar object's (the orange's) is used.
    assert pick["operator"]["operator"] == A + "pickingUpOrange"
    assert pick["operator"]["serviceName"] == "pick_top"
    assert not pick["operator"]["exact"] and 0 < pick["operator"]["similarity"] < 1
    assert pick["action"]["objectActedOn"] == OBJECT_NS + "apple_1"  # resolved from Apple
    assert [a["name"] for a in detail["inserted"]] == [
        "OpeningABox_001",
        "NavigatingTo_001",
        "OpeningADrawer_001",
        "NavigatingTo_002",
        "NavigatingTo_003",
    ]
    assert {h["status"] for h in detail["history"]} == {"succeeded"}


async def test_the_apple_nowhere_fails_naming_what_was_tried(http: httpx.AsyncClient) -> None:
    world = scene(0)
    created, final = await plan_scene(http, world)
    assert final["done"] and final["status"] == "failed"
    reason = final["reason"]
    assert reason.startswith(
        "PickingUpAnObject_001(artprof:Apple) cannot execute: perceived(artprof:Apple) is unmet"
    )
    assert "tried [OpeningABox_001(box_1)] (containment_prior(artprof:fruitInBox" in reason
    assert "tried [OpeningADrawer_001(drawer_1)] (containment_prior(artprof:fruitInDrawer" in reason
    assert world.log == [
        f"{NAV}(box_1)",
        "OpeningABox(box_1)",
        f"{NAV}(drawer_1)",
        "OpeningADrawer(drawer_1)",
    ]
    listed = (await http.get("/plans")).json()["plans"]
    assert [(p["id"], p["status"]) for p in listed] == [(created["id"], "failed")]
    # A result for a plan that has ended is a conflict.
    reply = await http.post(
        f"/plans/{created['id']}/actions/5/result", json={"status": "succeeded"}
    )
    assert reply.status_code == 409


@pytest.mark.parametrize("number", [3, 4])
async def test_maxlen_1_is_too_small_for_scenes_3_and_4(
    http: httpx.AsyncClient, number: int
) -> None:
    world = scene(number)
    _, final = await plan_scene(http, world, maxlen=1)
    assert final["status"] == "failed"
    assert world.log == []  # nothing could be done: every navigation lies at depth 2
    assert "not explored, deeper than MAXLEN: [NavigatingTo(box_1)]" in final["reason"]
    assert "tried [OpeningABox_001(box_1)]" in final["reason"]


async def test_a_pick_that_always_fails_stops_after_the_retry_bound(
    http: httpx.AsyncClient,
) -> None:
    world = scene(1)
    world.faults[("pick", "apple_1")] = 100
    created, final = await plan_scene(http, world, retries=2)
    assert final["status"] == "failed"
    assert world.log == [PICK] * 3
    assert final["reason"].startswith(
        "PickingUpAnObject_001(apple_1) failed 3 time(s) (retry bound 2)"
    )
    detail = (await http.get(f"/plans/{created['id']}")).json()
    assert [h["attempt"] for h in detail["history"]] == [1, 2, 3]
    assert [h["status"] for h in detail["history"]] == ["failed"] * 3
    assert detail["history"][1]["reason"].startswith("retry 1 of 2")


FRIDGE_KNOWLEDGE = [
    ("artprof:Fridge", "rdf:type", "owl:Class"),
    ("artprof:Fridge", "rdfs:subClassOf", "artprof:Container"),
    ("artprof:Fridge", "rdfs:label", {"value": "fridge"}),
    ("artprof:Fridge", "artprof:openingAction", "artprof:OpeningAFridge"),
    ("artprof:OpeningAFridge", "rdf:type", "owl:Class"),
    ("artprof:OpeningAFridge", "rdfs:subClassOf", "artprof:OpeningAContainer"),
    ("artprof:OpeningAFridge", "rdfs:label", {"value": "opening a fridge"}),
    ("artprof:openingFridge", "rdf:type", "artprof:Algorithm"),
    ("artprof:openingFridge", "artprof:operatorAction", "artprof:OpeningAFridge"),
    ("artprof:openingFridge", "artprof:objectActedOn", "artprof:Fridge"),
    ("artprof:openingFridge", "artprof:serviceName", {"value": "open_fridge_door"}),
    ("artprof:openingFridge", "artprof:serviceReq", {"value": "openingFridgeReq"}),
    ("artprof:openingFridge", "artprof:serviceRes", {"value": "status"}),
    ("artprof:openingFridge", "artprof:serviceSrv", {"value": "openFridgeDoor"}),
    ("artprof:fruitInFridge", "rdf:type", "artprof:ContainmentPrior"),
    ("artprof:fruitInFridge", "artprof:priorObjectClass", "artprof:Fruit"),
    ("artprof:fruitInFridge", "artprof:priorContainerClass", "artprof:Fridge"),
    ("artprof:fruitInFridge", "artprof:priorRank", {"value": 0}),
]


async def test_a_new_container_class_needs_only_knowledge(http: httpx.AsyncClient) -> None:
    reply = await http.post(
        "/triples",
        json={
            "graph": "tbox",
            "triples": [
                {"subject": s, "predicate": p, "object": o} for s, p, o in FRIDGE_KNOWLEDGE
            ],
        },
    )
    assert reply.status_code == 200, reply.text
    world = scene(1)
    world.things["fridge_1"] = Thing("fridge", -1.2, -1.2, z=0.9, size=0.7, is_open=False)
    apple = world.things["apple_1"]
    apple.x, apple.y, apple.inside = -1.2, -1.2, "fridge_1"
    created, final = await plan_scene(http, world)
    assert final["status"] == "succeeded", final["reason"]
    # Rank 0 puts the fridge before the (closed, empty) box.
    assert world.log == [
        f"{NAV}(fridge_1)",
        "OpeningAFridge(fridge_1)",
        PICK,
        f"{NAV}(plate_1)",
        PUT,
    ]
    detail = (await http.get(f"/plans/{created['id']}")).json()
    opening = detail["history"][1]
    assert opening["operator"]["serviceName"] == "open_fridge_door"
    assert (
        "containment_prior(artprof:fruitInFridge, artprof:Fruit, artprof:Fridge, 0)"
        in (opening["reason"])
    )
    # The effect of the inherited OpeningAContainer knowledge: the fridge is open.
    reply = await http.post(
        "/query",
        json={"query": f"rdf('{OBJECT_NS}fridge_1', artprof:isOpen, literal(type(_, V)))"},
    )
    assert reply.json()["solutions"] == [{"V": "true"}]


async def test_two_plans_at_once_do_not_interfere(http: httpx.AsyncClient) -> None:
    world = scene(1)
    await observe(http, world)
    first = (await http.post("/plans", json={"task": TASK})).json()
    second = (await http.post("/plans", json={"task": TASK})).json()
    assert first["id"] != second["id"]
    assert first["task_instance"] != second["task_instance"]
    assert not {a["iri"] for a in first["actions"]} & {a["iri"] for a in second["actions"]}
    step_a = (await http.get(f"/plans/{first['id']}/next")).json()
    step_b = (await http.get(f"/plans/{second['id']}/next")).json()
    assert step_a["step"] == step_b["step"] == 1
    assert step_a["action"]["iri"] != step_b["action"]["iri"]
    # Drive the first plan to the end; the second still waits at its step 1.
    final = await run_plan(http, world, first["id"])
    assert final["status"] == "succeeded"
    assert (await http.get(f"/plans/{second['id']}/next")).json() == step_b
    reply = await http.post(f"/plans/{second['id']}/actions/2/result", json={"status": "succeeded"})
    assert reply.status_code == 409
    # Deleting the first removes only its knowledge.
    assert (await http.delete(f"/plans/{first['id']}")).status_code == 200
    solutions = (
        await http.post("/query", json={"query": f"rdf(T, rdf:type, artprof:'{TASK[8:]}')"})
    ).json()["solutions"]
    assert solutions == [{"T": second["task_instance"]}]


async def test_next_is_repeatable_and_a_wrong_step_is_a_conflict(
    http: httpx.AsyncClient,
) -> None:
    world = scene(1)
    await observe(http, world)
    created = (await http.post("/plans", json={"task": TASK})).json()
    url = f"/plans/{created['id']}"
    first = (await http.get(f"{url}/next")).json()
    assert (await http.get(f"{url}/next")).json() == first
    assert first["step"] == 1 and first["done"] is False and first["status"] == "running"
    assert first["action"]["type"] == A + "PickingUpAnObject"
    for wrong in (0, 2, 99):
        reply = await http.post(f"{url}/actions/{wrong}/result", json={"status": "succeeded"})
        assert reply.status_code == 409, reply.text
        assert reply.json()["error"] == "conflict"
        assert reply.json()["details"]["current"] == 1
    assert (await http.get(f"{url}/next")).json() == first  # nothing changed
    reply = await http.post(f"{url}/actions/1/result", json={"status": "maybe"})
    assert reply.status_code == 422
    reply = await http.post(
        f"{url}/actions/1/result",
        json={
            "status": "succeeded",
            "facts": [{"subject": "x y", "predicate": "p", "object": "o"}],
        },
    )
    assert reply.status_code == 400  # an invalid fact: nothing applied, same step
    assert (await http.get(f"{url}/next")).json() == first


async def test_unknown_plan_and_task(http: httpx.AsyncClient) -> None:
    for method, path in [
        ("GET", "/plans/nope"),
        ("GET", "/plans/nope/next"),
        ("DELETE", "/plans/nope"),
        ("POST", "/plans/nope/actions/1/result"),
    ]:
        reply = await http.request(
            method, path, json={"status": "succeeded"} if method == "POST" else None
        )
        assert reply.status_code == 404, (method, path, reply.text)
    reply = await http.post("/plans", json={"task": "artprof:FlyingToTheMoon"})
    assert reply.status_code == 404
    assert A + "FlyingToTheMoon" in reply.json()["message"]
    reply = await http.post("/plans", json={"task": "artprof:Apple"})
    assert reply.status_code == 400  # known, but not a task
    reply = await http.post("/plans", json={"task": TASK, "maxlen": -1})
    assert reply.status_code == 422
    reply = await http.post("/plans", json={"task": TASK, "object": "artprof:NoSuchThing"})
    assert reply.status_code == 404


async def test_the_task_instance_is_temporary_knowledge(http: httpx.AsyncClient) -> None:
    world = scene(3)
    await observe(http, world)
    created = (await http.post("/plans", json={"task": TASK})).json()
    instance = created["task_instance"]
    assert instance.startswith(f"http://artprof.org/kb/plan/{created['id']}/")
    assert instance.endswith("/TakeAnAppleToPlate_001")

    async def query(text: str) -> list[dict[str, Any]]:
        reply = await http.post("/query", json={"query": text})
        assert reply.status_code == 200, reply.text
        return reply.json()["solutions"]

    assert await query("rdf(T, rdf:type, artprof:'TakeAnAppleToPlate')") == [{"T": instance}]
    roles = await query(f"rdf('{instance}', P, O), P \\== rdf:type, P \\== artprof:subAction")
    assert {(r["P"], r["O"]) for r in roles} == {
        (A + "objectActedOn", A + "Apple"),
        (A + "toLocation", A + "Plate"),
    }
    steps = await query(
        f"rdf('{instance}', artprof:subAction, S), rdf(S, rdf:type, C), "
        "rdf(S, artprof:objectActedOn, O)"
    )
    assert {(s["S"].rsplit("/", 1)[1], s["C"], s["O"]) for s in steps} == {
        ("PickingUpAnObject_001", A + "PickingUpAnObject", A + "Apple"),
        ("PuttingDownAnObject_001", A + "PuttingDownAnObject", A + "Apple"),
    }
    put = await query(
        f"rdf('{instance}', artprof:subAction, S), "
        "rdf(S, rdf:type, artprof:'PuttingDownAnObject'), rdf(S, artprof:toLocation, L)"
    )
    assert [p["L"] for p in put] == [A + "Plate"]
    # The inserted pre-actions are individuals too, linked to what they serve.
    inserted = await query(
        "rdf(P, artprof:preActionFor, F), rdf(P, rdf:type, C), rdf(P, artprof:objectActedOn, O)"
    )
    # (the first step is decided at creation: NavigatingTo(box_1), for the opening)
    by_class = {i["C"].rsplit("#", 1)[1]: i for i in inserted}
    assert {c: i["O"] for c, i in by_class.items()} == {
        "OpeningABox": OBJECT_NS + "box_1",
        "NavigatingTo": OBJECT_NS + "box_1",
    }
    assert by_class["OpeningABox"]["F"].endswith("/PickingUpAnObject_001")
    assert by_class["NavigatingTo"]["F"] == by_class["OpeningABox"]["P"]
    statuses = await query("rdf(P, artprof:actionStatus, literal(S))")
    assert sorted(s["S"] for s in statuses) == ["issued", "pending", "pending", "pending"]
    reply = await http.delete(f"/plans/{created['id']}")
    assert reply.status_code == 200 and reply.json()["removed"] > 10
    assert await query("rdf(T, rdf:type, artprof:'TakeAnAppleToPlate')") == []
    assert await query("rdf(P, artprof:preActionFor, _)") == []
    assert (await http.get(f"/plans/{created['id']}")).status_code == 404
    assert (await http.get("/plans")).json() == {"plans": []}


async def test_a_rule_error_fails_the_plan_with_the_error(http: httpx.AsyncClient) -> None:
    world = scene(1)
    await observe(http, world)
    created = (await http.post("/plans", json={"task": TASK})).json()
    # A candidate rule that raises a type error when the planner asks it.
    broken = "pre_action_candidate(_, within_reach(_), [], broken) :- X is foo + 1, X > 0.\n"
    reply = await http.post(
        "/rules", content=broken, headers={"content-type": "text/plain"}, params={"source": "b"}
    )
    assert reply.status_code == 200, reply.text
    state = (await http.get(f"/plans/{created['id']}/next")).json()
    reply = await http.post(
        f"/plans/{created['id']}/actions/{state['step']}/result",
        json=world.result(world.execute(state)),
    )
    assert reply.status_code == 400, reply.text
    final = (await http.get(f"/plans/{created['id']}/next")).json()
    assert final["done"] and final["status"] == "failed"
    assert final["reason"].startswith("planning stopped by an error:")


async def test_an_object_that_rolls_away_is_followed(http: httpx.AsyncClient) -> None:
    """The grasp slips and the apple rolls out of reach: the failed pick no longer meets
    within_reach, so instead of a blind retry the planner navigates to the apple."""
    world = scene(1)
    world.faults[("pick", "apple_1")] = 1
    world.rolls["apple_1"] = (1.4, 0.0)
    _, final = await plan_scene(http, world)
    assert final["status"] == "succeeded"
    assert world.log == [PICK, f"{NAV}(apple_1)", PICK, f"{NAV}(plate_1)", PUT]


async def test_defaults_come_from_the_settings() -> None:
    app, _ = build_planning_app(Settings(query_time_limit=2.0, plan_max_depth=1, plan_retries=0))
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as http:
        created, final = await plan_scene(http, scene(3))
        assert (created["maxlen"], created["retries"]) == (1, 0)
        assert final["status"] == "failed"
        _, final = await plan_scene(http, scene(2))  # the slip is not retried
        assert final["status"] == "failed"
        assert "failed 1 time(s) (retry bound 0)" in final["reason"]


async def test_without_the_planning_rules_plans_are_refused() -> None:
    from artprof_ontology import DIRECTORY

    settings = Settings(ontology=[*DIRECTORY.glob("*.ttl"), DIRECTORY / "artprof.owl"])
    app, _ = build_planning_app(settings)
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as http:
        reply = await http.post("/plans", json={"task": TASK})
        assert reply.status_code == 400
        assert "unmet_precondition/2 is undefined" in reply.json()["message"]


async def test_the_robots_reason_for_a_failure_is_kept_in_the_history(
    http: httpx.AsyncClient,
) -> None:
    """Regression: the result schema had no field for the robot's own reason."""
    world = scene(1)
    await observe(http, world)
    created = (await http.post("/plans", json={"task": TASK})).json()
    state = (await http.get(f"/plans/{created['id']}/next")).json()
    reply = await http.post(
        f"/plans/{created['id']}/actions/{state['step']}/result",
        json={"status": "failed", "reason": "apple_1 slipped out of the grasp"},
    )
    assert reply.status_code == 200, reply.text
    history = (await http.get(f"/plans/{created['id']}")).json()["history"]
    assert history[0]["status"] == "failed"
    assert history[0]["outcome_reason"] == "apple_1 slipped out of the grasp"


async def test_a_plan_skips_a_step_whose_goal_already_holds(http: httpx.AsyncClient) -> None:
    """Regression: a plan created while the robot already held the apple (e.g. after a
    server restart mid-task) failed at PickingUpAnObject ("gripper free" unmet)."""
    world = scene(1)
    await observe(http, world)  # the apple is seen on the table ...
    world.holds = "apple_1"  # ... and then the robot has it in its gripper
    reply = await http.post("/triples", json={"triples": world.facts()})
    assert reply.status_code == 200, reply.text
    created = (await http.post("/plans", json={"task": TASK})).json()
    final = await run_plan(http, world, created["id"])
    assert final["status"] == "succeeded", final
    assert world.log == [f"{NAV}(plate_1)", PUT]


async def test_only_the_newest_ended_plans_are_kept() -> None:
    """A robot running for days makes many plans: the oldest ended ones (and their
    temporary knowledge) are forgotten, running ones never."""
    app, _ = build_planning_app(Settings(query_time_limit=2.0, plans_kept=2))
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://artprof.test") as http:
        ids = []
        for _ in range(4):  # nothing is known: each plan fails at once (ended)
            reply = await http.post("/plans", json={"task": TASK})
            assert reply.status_code == 201, reply.text
            ids.append(reply.json()["id"])
            assert (await http.get(f"/plans/{ids[-1]}/next")).json()["done"] is True
        listed = [p["id"] for p in (await http.get("/plans")).json()["plans"]]
        assert sorted(listed) == sorted(ids[-3:])  # two ended kept + the newest
        assert (await http.get(f"/plans/{ids[0]}")).status_code == 404
        query = {"query": "aggregate_all(count, rdf(_, rdf:type, artprof:'TakeAnAppleToPlate'), N)"}
        assert (await http.post("/query", json=query)).json()["solutions"] == [{"N": 3}]


async def test_a_drawer_shut_by_someone_after_it_was_opened_is_opened_again(
    http: httpx.AsyncClient,
) -> None:
    """Regression: while deciding the step after a report, the rules see that report's
    outcome as the action's status (the opening succeeded). Someone pushes drawer_1
    shut right after the robot opened it (its report says isOpen false): the next
    decision re-opens drawer_1, by ``closed_again/2``, before the untried drawer_2 (with
    the status still `issued` the rules did not know the plan had opened drawer_1 and
    went on to drawer_2)."""
    world = scene(4)
    world.things["drawer_2"] = Thing("drawer", -1.5, 2.2, z=0.5, size=0.4, is_open=False)
    await observe(http, world)
    created = (await http.post("/plans", json={"task": TASK})).json()
    state = (await http.get(f"/plans/{created['id']}/next")).json()
    shut = False
    for _ in range(20):
        if state["done"]:
            break
        ok = world.execute(state)
        result = world.result(ok)
        if not shut and world.log[-1] == "OpeningADrawer(drawer_1)":
            shut = True
            world.things["drawer_1"].is_open = False
            result = {**result, "detections": world.detections()}
            result["facts"].append(
                {
                    "subject": OBJECT_NS + "drawer_1",
                    "predicate": "artprof:isOpen",
                    "object": {"value": False, "datatype": "xsd:boolean"},
                }
            )
        reply = await http.post(
            f"/plans/{created['id']}/actions/{state['step']}/result", json=result
        )
        assert reply.status_code == 200, reply.text
        state = reply.json()
    assert state["status"] == "succeeded", world.log
    assert world.log == [
        *SCENES[4][:4],
        "OpeningADrawer(drawer_1)",
        *SCENES[4][4:],
    ]
    history = (await http.get(f"/plans/{created['id']}")).json()["history"]
    again = history[4]
    assert again["reason"].endswith(
        "perceived(artprof:Apple) unmet; closed_again(drawer_1, opened_by(OpeningADrawer_001))"
    ), again["reason"]
