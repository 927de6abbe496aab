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
    tested = {
        "lower_drawer",
        "apple_moved",
        "apple_relocated",
        "plate_moved",
        "plate_removed",
        "plate_gone",
        "two_apples",
        "tidy_drawer",
        "cupboard",
        "drawer_closed",
    }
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


def test_apple_moved_elsewhere_during_navigation_the_robot_drives_to_its_new_place(
    client: Prolog,
) -> None:
    """The apple is moved across the table while the robot drives to it: the frame after
    the drive shows it at its new place (out of reach again), and the next decision
    drives there, saying the world changed."""
    done = run(client, "apple_relocated")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("apple_relocated")["expected"]
    first, second = done.result.steps[0], done.result.steps[1]
    moved = first.details["world_events"][0]
    assert moved["kind"] == "move" and moved["object"] == "apple_1"
    steps = history(client, done.result.plans[-1])
    assert (
        "the world changed: within_reach(artprof:Apple) is unmet again after" in steps[1]["reason"]
    ), steps[1]["reason"]
    # the second drive went to where the apple was put, not where it had been
    new_x, new_y = moved["position"][:2]
    base = second.details["base"]
    assert ((base["x"] - new_x) ** 2 + (base["y"] - new_y) ** 2) ** 0.5 < 1.0
    assert second.details["distance"] <= 0.75


def test_plate_taken_away_during_the_pick_the_apple_goes_on_the_other_plate(
    client: Prolog,
) -> None:
    """plate_1 is removed from the simulation during the pick. The robot drives to where
    it was; the frame it reports there declares its view, which covers plate_1's place:
    plate_1 is recorded as not seen (artprof:unseenAt), so it no longer counts as
    perceived or located, and the put-down takes plate_2, saying why."""
    done = run(client, "plate_removed")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("plate_removed")["expected"]
    removed = done.result.steps[0].details["world_events"][0]
    assert removed["kind"] == "remove" and removed["object"] == "plate_1"
    put = history(client, done.result.plans[-1])[-1]
    assert put["action"]["toLocation"].endswith("/plate_2")
    assert "not counted: absent(plate_1, unseen_at(" in put["reason"], put["reason"]
    absent = client.all_solutions("rdf(P, artprof:trackingId, literal(plate_1)), absent(P)")
    assert len(absent) == 1


def test_the_only_plate_taken_away_the_plan_fails_saying_why(client: Prolog) -> None:
    done = run(client, "plate_gone")
    assert done.result.status == "failed"
    assert done.result.sequence == beyond_scene("plate_gone")["expected"]
    assert done.as_expected
    reason = done.result.reason
    assert "known(artprof:Plate) [absent(plate_1, unseen_at(" in reason, reason
    assert "no pre-action candidate for known(artprof:Plate)" in reason, reason


def test_a_drawer_shut_by_someone_is_opened_again_saying_why(client: Prolog) -> None:
    """Right after the robot opened drawer_1, someone pushes it shut (a world event of
    the scene, applied in pybullet). The robot's report has drawer_1 closed and its
    camera frame no apple; the next decision opens drawer_1 again (before the untried
    lower drawer), naming the opening the world undid."""
    done = run(client, "drawer_closed")
    assert done.result.succeeded, done.result.reason
    assert done.result.sequence == beyond_scene("drawer_closed")["expected"]
    shut = done.result.steps[1].details["world_events"][0]
    assert shut["kind"] == "close" and shut["object"] == "drawer_1"
    steps = history(client, done.result.plans[-1])
    assert [h["action"]["name"] for h in steps[1:3]] == ["OpeningADrawer_001", "OpeningADrawer_002"]
    assert steps[2]["reason"].endswith(
        "perceived(artprof:Apple) unmet; closed_again(drawer_1, opened_by(OpeningADrawer_001))"
    ), steps[2]["reason"]
    assert "drawer_2" not in " ".join(done.result.sequence)
    found = client.all_solutions("rdf(D, artprof:isOpen, literal(type(_, V)))")
    assert {s["D"].rsplit("/", 1)[-1]: s["V"] for s in found}["drawer_1"] == "true"
