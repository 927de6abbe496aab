"""Task instantiation reads (no rules): roles, steps and role filling from tasks.ttl."""

from __future__ import annotations

import re

import pytest
from rdflib import OWL, RDF, RDFS, BNode

from artprof_ontology import DIRECTORY
from artprof_server.errors import InvalidInput, NotFound
from artprof_server.kb import KnowledgeBase
from artprof_server.kb.knowledge_base import RDF_FORMATS_BY_SUFFIX
from artprof_server.namespaces import ARTPROF as A
from artprof_server.planning.tasks import read_task, step_roles


@pytest.fixture(scope="module")
def kb() -> KnowledgeBase:
    kb = KnowledgeBase()
    for path in sorted(DIRECTORY.iterdir()):
        if path.suffix.lower() in RDF_FORMATS_BY_SUFFIX:
            kb.load_file(path)
    return kb


def test_take_an_apple_to_plate(kb: KnowledgeBase) -> None:
    shape = read_task(kb, A.TakeAnAppleToPlate)
    assert shape.roles == {A.objectActedOn: A.Apple, A.toLocation: A.Plate}
    assert shape.steps == [A.PickingUpAnObject, A.PuttingDownAnObject]  # inherited order
    assert step_roles(kb, A.PickingUpAnObject, shape.roles) == {A.objectActedOn: A.Apple}
    assert step_roles(kb, A.PuttingDownAnObject, shape.roles) == shape.roles


def test_a_primitive_action_is_its_own_step(kb: KnowledgeBase) -> None:
    shape = read_task(kb, A.OpeningABox)
    assert shape.steps == [A.OpeningABox]
    assert shape.roles == {A.objectActedOn: A.Box}  # the nearest restriction wins


def test_unknown_and_non_tasks(kb: KnowledgeBase) -> None:
    with pytest.raises(NotFound, match=re.escape("unknown task http://artprof.org/ontology#Nope")):
        read_task(kb, A.Nope)
    with pytest.raises(InvalidInput, match="not a task class"):
        read_task(kb, A.Apple)
    with pytest.raises(InvalidInput, match="has no steps"):
        read_task(kb, A.Action)


def test_steps_from_unordered_sub_action_restrictions() -> None:
    kb = KnowledgeBase()
    restriction = BNode()
    kb.add(
        [
            (A.Task, RDF.type, OWL.Class),
            (A.Tidy, RDFS.subClassOf, A.Task),
            (A.Tidy, RDFS.subClassOf, restriction),
            (restriction, OWL.onProperty, A.subAction),
            (restriction, OWL.someValuesFrom, A.NavigatingTo),
        ]
    )
    assert read_task(kb, A.Tidy).steps == [A.NavigatingTo]
