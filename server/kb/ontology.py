"""Small questions about the ontology that several packages ask: one answer each.

* :func:`local_name` — the part of an IRI after its last ``#`` or ``/``.
* :func:`most_specific_classes` / :func:`most_specific_class` — of some classes, those no
  other of them is below (a subclass over its superclass).
* Is this node a class? Two questions with two names:
  :func:`is_declared_class` — typed ``owl:Class`` or ``rdfs:Class`` (the planner asks it
  of a role value: a class-valued role is resolved to an individual);
  :func:`is_class_or_has_superclass` — declared, or the subject of an
  ``rdfs:subClassOf`` (the similarity model and operator selection ask it: a class
  the ontology only places in the hierarchy is a class too).
* :func:`is_schema_term`, :func:`named_types` — owl:/rdf:/rdfs: terms, and an
  individual's domain classes without them.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from rdflib import OWL, RDF, RDFS, URIRef
from rdflib.term import Node

if TYPE_CHECKING:
    from artprof_server.kb.knowledge_base import KnowledgeBase

_SCHEMA_NAMESPACES = (str(OWL), str(RDF), str(RDFS))


def split_iri(text: str) -> tuple[str, str]:
    """An IRI's namespace (through its last ``#`` or ``/``) and local name (the namespace
    is empty and the local name the whole text when it has neither)."""
    cut = max(text.rfind("#"), text.rfind("/"))
    return (text[: cut + 1], text[cut + 1 :]) if cut >= 0 else ("", text)


def local_name(node: object) -> str:
    """The text after the IRI's last ``#`` or ``/`` (the whole text when it has none)."""
    return split_iri(str(node))[1]


def most_specific_classes(kb: KnowledgeBase, classes: Iterable[Node]) -> list[Node]:
    """The ``classes`` that no other of them is a subclass of, in the order given."""
    given = list(classes)
    return [
        cls
        for cls in given
        if not any(other != cls and kb.is_subclass_of(other, cls) for other in given)
    ]


def most_specific_class(kb: KnowledgeBase, classes: Iterable[Node]) -> Node | None:
    """The first of :func:`most_specific_classes` (None when there is none: no classes,
    or every one is below another, as in a cycle of equivalent classes)."""
    found = most_specific_classes(kb, classes)
    return found[0] if found else None


def is_declared_class(kb: KnowledgeBase, node: Node) -> bool:
    """True when ``node`` is typed ``owl:Class`` or ``rdfs:Class``."""
    types = kb.direct_types(node)
    return OWL.Class in types or RDFS.Class in types


def is_class_or_has_superclass(kb: KnowledgeBase, node: Node) -> bool:
    """True when ``node`` is declared a class (:func:`is_declared_class`) or has a
    superclass (``rdfs:subClassOf`` is only said of classes); an individual otherwise."""
    return is_declared_class(kb, node) or kb.value(node, RDFS.subClassOf) is not None


def is_schema_term(node: Node) -> bool:
    """True for owl:/rdf:/rdfs: terms (owl:NamedIndividual, owl:Thing, ...), which are not
    domain classes."""
    return str(node).startswith(_SCHEMA_NAMESPACES)


def named_types(kb: KnowledgeBase, individual: Node) -> list[Node]:
    """The individual's direct domain classes (no owl:NamedIndividual and the like),
    sorted by IRI."""
    return sorted(
        (t for t in kb.direct_types(individual) if isinstance(t, URIRef) and not is_schema_term(t)),
        key=str,
    )
