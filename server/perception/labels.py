"""Detector labels to ontology classes.

A ``class_id`` names an object class (``artprof:Object`` or a class below it) when it
equals the class's local name, an ``rdfs:label`` or a ``skos:altLabel``, compared
case-insensitively and ignoring spaces, underscores and hyphens: ``apple``, ``Apple``,
``water bottle``, ``water_bottle`` and ``WaterBottle`` are one key. When two classes claim
one key, a local name beats an ``rdfs:label``, which beats an ``skos:altLabel``; among
equals the more specific class wins (a subclass over its superclass), then the smaller
IRI (deterministic).

Only classes below ``artprof:Object`` are candidates: the shape individual ``artprof:Disc``
or the class ``artprof:Perception`` must not become an object's type.
"""

from __future__ import annotations

import re

from rdflib import RDFS, SKOS, URIRef

from artprof_server.kb import KnowledgeBase
from artprof_server.kb.ontology import local_name
from artprof_server.perception.vocabulary import OBJECT

_IGNORED = re.compile(r"[\s_\-]+")

# Lower is stronger.
_LOCAL, _LABEL, _ALT = 0, 1, 2


def normalize(label: str) -> str:
    """The comparison key of a label: case-folded, without spaces, underscores, hyphens."""
    return _IGNORED.sub("", label).casefold()


class LabelIndex:
    """A snapshot of key -> class built from the knowledge base.

    ``signature`` is everything the index was derived from (the classes and their
    labels); comparing a fresh signature to the stored one tells whether to rebuild.
    """

    def __init__(self, kb: KnowledgeBase) -> None:
        self.signature = self.read_signature(kb)
        classes = self.signature[0]
        depth = {cls: len(kb.superclasses_of(cls)) for cls in classes}
        ranked: dict[str, tuple[int, int, str, URIRef]] = {}
        for cls, local, labels, alts in self.signature[1]:
            claims = [(normalize(local), _LOCAL)]
            claims += [(normalize(text), _LABEL) for text in labels]
            claims += [(normalize(text), _ALT) for text in alts]
            for key, strength in claims:
                if not key:
                    continue
                rank = (strength, -depth[cls], str(cls), cls)
                if key not in ranked or rank < ranked[key]:
                    ranked[key] = rank
        self._classes: dict[str, URIRef] = {key: rank[3] for key, rank in ranked.items()}

    @staticmethod
    def read_signature(
        kb: KnowledgeBase,
    ) -> tuple[frozenset[URIRef], tuple[tuple[URIRef, str, tuple[str, ...], tuple[str, ...]], ...]]:
        """The object classes and their labels, sorted (cost: two lookups per class)."""
        classes = frozenset(c for c in kb.subclasses_of(OBJECT) if isinstance(c, URIRef))
        rows = []
        for cls in sorted(classes):
            labels = tuple(sorted(str(o) for o in kb.objects(cls, RDFS.label)))
            alts = tuple(sorted(str(o) for o in kb.objects(cls, SKOS.altLabel)))
            rows.append((cls, local_name(cls), labels, alts))
        return classes, tuple(rows)

    def lookup(self, label: str) -> URIRef | None:
        """The class a detector label names, or None when no object class has it."""
        return self._classes.get(normalize(label))

    def __len__(self) -> int:
        return len(self._classes)
