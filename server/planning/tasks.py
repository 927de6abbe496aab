"""Task instantiation (§5.2): from a task class to temporary knowledge in the plans graph.

Reads the TBox with plain knowledge-base reads (no rules needed):

* **Roles.** ``objectActedOn``, ``toLocation`` and ``fromLocation`` of a task class are its
  ``owl:someValuesFrom`` / ``owl:hasValue`` restrictions on those properties, the nearest
  class first (``TakeAnAppleToPlate``'s ``objectActedOn some Apple`` beats the
  ``objectActedOn some Object`` of a superclass). A request may name an object or
  location instead (an individual or a class).
* **Steps.** The ``artprof:subActionSequence`` (an rdf:List) of the nearest class that has
  one; failing that, the classes of its ``subAction some X`` restrictions in IRI order;
  a primitive action class with neither is its own single step.
* **Role filling.** A step gets a role of the task when the step's class restricts that
  role (``PuttingDownAnObject`` restricts ``toLocation``; ``PickingUpAnObject`` does not).

A role whose value is a class (``Apple``) stays a class in the knowledge until the
action is issued; the planner then resolves it to a perceived individual.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field

from rdflib import OWL, RDF, RDFS, BNode, URIRef
from rdflib.term import Node

from artprof_server.errors import InvalidInput
from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF
from artprof_server.query import hints

ROLES: tuple[URIRef, ...] = (ARTPROF.objectActedOn, ARTPROF.toLocation, ARTPROF.fromLocation)
PLAN_NS = "http://artprof.org/kb/plan/"


@dataclass
class TaskShape:
    """What a task class says: its roles and the classes of its steps, in order."""

    task: URIRef
    roles: dict[URIRef, Node] = field(default_factory=dict)
    steps: list[URIRef] = field(default_factory=list)


def superclasses_nearest_first(kb: KnowledgeBase, cls: Node) -> Iterator[Node]:
    """``cls`` and its named superclasses, breadth first (nearest first), each once."""
    seen = {cls}
    queue: deque[Node] = deque([cls])
    while queue:
        node = queue.popleft()
        yield node
        for sup in sorted(kb.objects(node, RDFS.subClassOf), key=str):
            if isinstance(sup, URIRef) and sup not in seen:
                seen.add(sup)
                queue.append(sup)


def restriction_values(kb: KnowledgeBase, cls: Node, prop: URIRef) -> list[Node]:
    """The values of ``cls``'s own restrictions on ``prop`` (someValuesFrom, hasValue)."""
    found: list[Node] = []
    for sup in kb.objects(cls, RDFS.subClassOf):
        if isinstance(sup, BNode) and kb.contains(sup, OWL.onProperty, prop):
            for kind in (OWL.someValuesFrom, OWL.hasValue):
                found.extend(kb.objects(sup, kind))
    return sorted(found, key=str)


def role_value(kb: KnowledgeBase, cls: Node, prop: URIRef) -> Node | None:
    """The nearest restriction value of ``prop`` on ``cls`` or a superclass."""
    for node in superclasses_nearest_first(kb, cls):
        values = restriction_values(kb, node, prop)
        if values:
            return values[0]
    return None


def read_list(kb: KnowledgeBase, head: Node) -> list[Node]:
    items: list[Node] = []
    seen: set[Node] = set()
    while head != RDF.nil and head not in seen:
        seen.add(head)
        first = kb.value(head, RDF.first)
        if first is None:
            break
        items.append(first)
        head = kb.value(head, RDF.rest) or RDF.nil
    return items


def step_classes(kb: KnowledgeBase, task: URIRef) -> list[URIRef]:
    for node in superclasses_nearest_first(kb, task):
        head = kb.value(node, ARTPROF.subActionSequence)
        if head is not None:
            return [s for s in read_list(kb, head) if isinstance(s, URIRef)]
    for node in superclasses_nearest_first(kb, task):
        values = restriction_values(kb, node, ARTPROF.subAction)
        if values:
            return [v for v in values if isinstance(v, URIRef)]
    if kb.is_subclass_of(task, ARTPROF.PrimitiveAction):
        return [task]
    return []


def read_task(kb: KnowledgeBase, task: URIRef) -> TaskShape:
    """The :class:`TaskShape` of a task class; NotFound when the knowledge base knows
    nothing of ``task``, InvalidInput when it is not an action class with steps."""
    if not kb.triples(task, None, None):
        raise hints.unknown_iri(kb, task, "task")
    if not kb.is_subclass_of(task, ARTPROF.Task):
        raise InvalidInput(
            f"{task} is not a task class (rdfs:subClassOf artprof:Task)", iri=str(task)
        )
    steps = step_classes(kb, task)
    if not steps:
        raise InvalidInput(
            f"task {task} has no steps (no subActionSequence, no subAction restriction, "
            "not a PrimitiveAction)",
            iri=str(task),
        )
    shape = TaskShape(task, steps=steps)
    for prop in ROLES:
        value = role_value(kb, task, prop)
        if value is not None:
            shape.roles[prop] = value
    return shape


def step_roles(
    kb: KnowledgeBase, step: URIRef, task_roles: dict[URIRef, Node]
) -> dict[URIRef, Node]:
    """The task's roles that the step class restricts (see the module docstring)."""
    return {
        prop: value for prop, value in task_roles.items() if role_value(kb, step, prop) is not None
    }
