"""The planning rules (ontology/rules/planning.pl) on hand-made knowledge."""

from __future__ import annotations

import pytest
from rdflib import OWL, RDF, RDFS, Literal, URIRef

from artprof_server.config import Settings
from artprof_server.namespaces import ARTPROF as A
from artprof_server.query import encode_solution
from artprof_server.services import Services, build_services

KB = "http://artprof.org/kb/test/"
ROBOT = URIRef(KB + "robot")


@pytest.fixture
def services() -> Services:
    services = build_services(Settings(query_time_limit=2.0))
    services.kb.add(
        [
            (ROBOT, RDF.type, A.YouBot),
            (ROBOT, A.positionX, Literal(0.0)),
            (ROBOT, A.positionY, Literal(0.0)),
            (ROBOT, A.armReach, Literal(0.6)),
        ]
    )
    return services


def seen(services: Services, name: str, cls: URIRef, x: float, y: float = 0.0) -> URIRef:
    obj, sighting = URIRef(KB + name), URIRef(KB + name + "_p")
    services.kb.add(
        [
            (obj, RDF.type, cls),
            (obj, A.latestDetection, sighting),
            (sighting, RDF.type, A.Perception),
            (sighting, A.positionX, Literal(x)),
            (sighting, A.positionY, Literal(y)),
        ]
    )
    return obj


def action(services: Services, name: str, cls: URIRef, obj: URIRef, loc: URIRef | None = None):
    iri = URIRef(KB + name)
    triples = [(iri, RDF.type, cls), (iri, A.objectActedOn, obj)]
    if loc is not None:
        triples.append((iri, A.toLocation, loc))
    services.kb.add(triples, graph="plans")
    return iri


def ask(services: Services, goal: str) -> list[dict]:
    return [encode_solution(s) for s in services.engine.run(goal)]


def unmet(services: Services, a: URIRef) -> object:
    found = ask(services, f"unmet_precondition('{a}', C)")
    return found[0]["C"] if found else None


def test_pick_preconditions_in_order(services: Services) -> None:
    pick = action(services, "pick", A.PickingUpAnObject, A.Apple)
    assert unmet(services, pick) == {"term": ["perceived", str(A.Apple)]}
    apple = seen(services, "apple", A.Apple, 0.9)
    assert unmet(services, pick) == {"term": ["within_reach", str(A.Apple)]}
    seen(services, "apple2", A.Apple, 0.5, 0.3)  # a second apple, within 0.6 m
    assert unmet(services, pick) is None
    services.kb.add([(ROBOT, A.holds, apple)])
    assert unmet(services, pick) == "gripper_free"


def test_within_reach_is_planar_distance_to_the_latest_detection(services: Services) -> None:
    near = seen(services, "near", A.Cup, 0.36, 0.48)  # exactly 0.6 m
    far = seen(services, "far", A.Cup, 0.0, -0.61)
    assert ask(services, f"satisfied(within_reach('{near}'))") == [{}]
    assert ask(services, f"satisfied(within_reach('{far}'))") == []
    assert ask(services, "resolve_object(artprof:'Cup', O)") == [{"O": str(near)}]


def test_a_new_opening_action_inherits_the_container_preconditions(services: Services) -> None:
    fridge_cls, opening = A.Fridge, A.OpeningAFridge
    services.kb.add(
        [
            (fridge_cls, RDF.type, OWL.Class),
            (fridge_cls, RDFS.subClassOf, A.Container),
            (opening, RDF.type, OWL.Class),
            (opening, RDFS.subClassOf, A.OpeningAContainer),
        ],
        graph="tbox",
    )
    fridge = seen(services, "fridge", fridge_cls, 2.0)
    act = action(services, "open", opening, fridge)
    conditions = ask(services, f"action_precondition('{act}', C)")
    assert [c["C"]["term"][0] for c in conditions] == [
        "known",
        "closed",
        "within_reach",
        "unobstructed",
    ]
    assert unmet(services, act) == {"term": ["within_reach", str(fridge)]}
    services.kb.add([(fridge, A.isOpen, Literal(True))])
    assert unmet(services, act) == {"term": ["closed", str(fridge)]}
    effects = ask(services, f"action_effect('{act}', E)")
    assert [e["E"]["term"][0] for e in effects] == ["del", "add"]


def test_containers_are_proposed_by_prior_rank_then_distance(services: Services) -> None:
    pick = action(services, "pick", A.PickingUpAnObject, A.Apple)
    seen(services, "drawer", A.Drawer, 0.5)
    far_box = seen(services, "far_box", A.Box, 3.0)
    near_box = seen(services, "near_box", A.Box, 1.0)
    open_box = seen(services, "open_box", A.Box, 0.2)
    services.kb.add([(open_box, A.isOpen, Literal(True))])
    found = ask(services, f"pre_action_candidate('{pick}', perceived(artprof:'Apple'), S, R)")
    sequences = [s["S"][0]["term"] for s in found]
    assert sequences == [
        ["action", str(A.OpeningABox), str(near_box)],
        ["action", str(A.OpeningABox), str(far_box)],
        ["action", str(A.OpeningADrawer), KB + "drawer"],
    ]
    assert found[0]["R"]["term"][:2] == ["containment_prior", str(A.fruitInBox)]


def test_put_down_needs_the_object_held_and_the_place_in_reach(services: Services) -> None:
    apple = seen(services, "apple", A.Apple, 0.3)
    plate = seen(services, "plate", A.Plate, 2.0)
    put = action(services, "put", A.PuttingDownAnObject, A.Apple, A.Plate)
    assert unmet(services, put) == {"term": ["held", str(A.Apple)]}
    services.kb.add([(ROBOT, A.holds, apple)])
    assert unmet(services, put) == {"term": ["within_reach", str(A.Plate)]}
    found = ask(services, f"pre_action_candidate('{put}', within_reach(artprof:'Plate'), S, R)")
    assert found == [
        {
            "S": [{"term": ["action", str(A.NavigatingTo), str(plate)]}],
            "R": {"term": ["navigate_next_to", str(plate)]},
        }
    ]
    assert ask(services, "resolve_object(artprof:'Apple', O)") == [{"O": str(apple)}]  # held


def test_a_class_role_is_the_candidate_of_least_cost_with_the_reason(
    services: Services,
) -> None:
    """choice_cost/2: within reach first, then distance, then closed containers to open;
    an unseen apple known to be in a closed box is a candidate too."""
    far = seen(services, "far", A.Apple, 0.9)
    near = seen(services, "near", A.Apple, 0.5)
    box = seen(services, "box", A.Box, 0.3, 0.2)
    unseen = URIRef(KB + "unseen")
    services.kb.add([(unseen, RDF.type, A.Apple), (unseen, A["in"], box)])
    found = ask(services, "resolve_choice(artprof:'Apple', O, chosen(_, C, over(Others)))")
    assert found[0]["O"] == str(near)
    assert found[0]["C"] == [0, 0.5, 0]
    others = [(o["term"][2], o["term"][1]) for o in found[0]["Others"]]
    assert others == [(str(unseen), [1, 0.36, 1]), (str(far), [1, 0.9, 0])]
    # once the box is open, the unseen apple has no container left to open
    services.kb.add([(box, A.isOpen, Literal(True))])
    assert ask(services, f"choice_cost('{unseen}', C)") == [{"C": [1, 0.36, 0]}]
