"""Planning beyond the paper (issue 19), for real: a real server (uvicorn on 127.0.0.1),
the simulated robot in pybullet, HTTP only — what ``artprof demo`` runs in its "beyond
the paper" section."""

from __future__ import annotations

from artprof import Prolog
from artprof_bridge.beyond import beyond_scene, beyond_scenes, run_beyond_scene
from artprof_bridge.demo import EPOCH

A = "http://artprof.org/ontology#"


def run(client: Prolog, scene: str):
    return run_beyond_scene(client, scene, epoch=EPOCH)


def history(client: Prolog, plan_id: str) -> list[dict]:
    return client.get_plan(plan_id)["history"]


def test_every_new_scene_has_its_own_test_here() -> None:
    tested = {"lower_drawer", "apple_moved", "plate_moved", "two_apples", "tidy_drawer", "cupboard"}
    assert set(beyond_scenes()) == tested


def test_lower_drawer_closes_the_upper_drawer_first_and_says_why(client: Prolog) -> None:
    done = run(client, "lower_drawer")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("lower_drawer")["expected"]
    steps = history(client, done.result.plans[-1])
    close = next(h for h in steps if h["action"]["type"] == A + "ClosingADrawer")
    assert close["operator"]["serviceName"] == "close_drawer"
    assert close["depth"] == 2
    # the reason names the unmet condition and the Occlusion individual that explains it
    assert "unobstructed(drawer_2) unmet" in close["reason"], close["reason"]
    assert "hidden_by(drawer_2, drawer_1, artprof:openDrawerHidesLowerDrawers)" in close["reason"]
    # what the robot saw afterwards: the lower drawer open, the upper one closed
    found = client.all_solutions(
        "rdf(D, artprof:isOpen, literal(type(_, V))), rdfs_individual_of(D, artprof:'Drawer')"
    )
    states = {s["D"].rsplit("/", 1)[-1]: s["V"] for s in found}
    assert states == {"drawer_1": "false", "drawer_2": "true"}


def test_apple_moved_during_navigation_drops_the_box_opening(client: Prolog) -> None:
    done = run(client, "apple_moved")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("apple_moved")["expected"]
    assert "OpeningABox(box_1)" not in done.result.sequence
    plan = client.get_plan(done.result.plans[-1])
    dropped = [a for a in plan["inserted"] if a["status"] == "dropped"]
    assert [a["name"] for a in dropped] == ["OpeningABox_001"]
    assert "dropped before it was executed: perceived(artprof:Apple)" in dropped[0]["reason"]
    assert "holds now" in dropped[0]["reason"]
    # the pick used the latest perception: the apple where it was put, beside the box
    pick = next(h for h in plan["history"] if h["action"]["type"] == A + "PickingUpAnObject")
    assert pick["status"] == "succeeded"
    assert pick["action"]["objectActedOn"].endswith("/apple_1")


def test_two_apples_the_cheaper_one_is_taken_and_no_container_opened(client: Prolog) -> None:
    done = run(client, "two_apples")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("two_apples")["expected"]
    assert not any(s.action.startswith("Opening") for s in done.result.steps)
    pick = history(client, done.result.plans[-1])[0]
    assert pick["action"]["objectActedOn"].endswith("/apple_1")
    # the trace: the chosen apple's cost, and the other apple's (not within reach, ~2 m
    # away, in one closed container)
    assert "objectActedOn apple_1 chosen by choice_cost/2 [0, " in pick["reason"], pick["reason"]
    assert "over apple_2 [1, 2" in pick["reason"] and ", 1]" in pick["reason"]


def test_tidy_finish_closes_what_the_plan_opened(client: Prolog) -> None:
    done = run(client, "tidy_drawer")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("tidy_drawer")["expected"]
    plan = client.get_plan(done.result.plans[-1])
    # the declared last step of the task class, achieved by its goal
    assert [a["type"].rsplit("#", 1)[-1] for a in plan["actions"]] == [
        "PickingUpAnObject",
        "PuttingDownAnObject",
        "TidyingUp",
    ]
    close = plan["history"][-1]
    assert close["action"]["type"] == A + "ClosingADrawer"
    assert (
        "nothing_left_open(TidyingUp_001) unmet; opened_by(OpeningADrawer_001)" in close["reason"]
    )
    found = client.all_solutions("rdf(D, artprof:isOpen, literal(type(_, V)))")
    assert {s["D"].rsplit("/", 1)[-1]: s["V"] for s in found}["drawer_1"] == "false"


def test_a_cupboard_posted_as_knowledge_is_used_with_no_code_change(client: Prolog) -> None:
    known = "rdfs_subclass_of(artprof:'HingedDoorCupboard', artprof:'Container')"
    assert client.all_solutions(known) == []  # not in the shipped ontology
    done = run(client, "cupboard")  # posts scenes/knowledge/cupboard.ttl, then runs
    assert client.all_solutions(known) == [{}]
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("cupboard")["expected"]
    opening = history(client, done.result.plans[-1])[0]
    assert opening["action"]["type"] == A + "OpeningACupboardDoor"
    assert opening["operator"]["operator"] == A + "openingCupboardDoor"
    assert opening["operator"]["exact"] and opening["operator"]["serviceName"] == "open_box_lid"
    assert "containment_prior(artprof:fruitInCupboard" in opening["reason"]


def test_plate_moved_during_the_pick_the_next_decision_uses_what_is_seen(
    client: Prolog,
) -> None:
    """Someone takes the plate from the far table to the near one while the robot picks
    the apple up: the frame reported with the pick shows it there, so no drive."""
    done = run(client, "plate_moved")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("plate_moved")["expected"]
    assert done.result.steps[0].details["world_events"][0]["object"] == "plate_1"
    plan = client.get_plan(done.result.plans[-1])
    assert plan["inserted"] == []  # no NavigatingTo(plate_1) was ever needed
