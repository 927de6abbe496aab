"""Detections into the ABox (paper §3): objects, their sightings, and association.

Semantics of :meth:`Perception.ingest` (one Detection3DArray = one atomic
``kb.apply``):

* Each detection's best-scoring hypothesis names its class (:mod:`.labels`); a label no
  object class has gives an ``artprof:Object`` that records ``artprof:detectedLabel`` and
  is reported ``unknown_label`` — never dropped.
* **Association.** A non-empty tracking ``id`` is authoritative: the object that has it,
  or a new one. Otherwise the nearest known object of the same class (for unknown labels:
  the same detected label) in the same frame, whose latest position is within
  ``association_radius``, is taken; none → a new object. Within one message every
  detection is a distinct object: an object is matched at most once per message (ties
  resolved nearest-first), so two apples in one frame stay two however close they are.
  A tracked object whose detector label changes is re-typed.
* Each sighting becomes a ``artprof:Perception`` with pose, score, frame and timestamp
  (the detection's own header when it has a stamp, else the message's). The object's
  ``latestDetection``, size (bbox x/y/z → length/width/height) and ``detectedLabel`` follow
  the newest sighting by timestamp; a late, older sighting is recorded but moves none
  of them back.
* At most ``detection_history`` perceptions are kept per object: the oldest are removed,
  every triple about them (or pointing at them) with them, in the same batch. A late
  sighting older than a full history is not written at all.

In-memory indexes (tracking ids, a per-class grid hash of latest positions, each
object's history) make association O(1)-ish however many objects are known. They are
exact while this class is the only writer of its triples; when anyone else writes
(``kb.generation`` moved by a write that was not ours) every object is re-checked against
the knowledge base the next time a detection touches it, so a retracted object is
forgotten and a sighting creates a new one instead of resurrecting it.
"""

from __future__ import annotations

import bisect
import heapq
import logging
import math
import re
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

from rdflib import Literal as RdfLiteral
from rdflib import URIRef
from rdflib.term import Node

from artprof_server.config import Settings
from artprof_server.kb import Batch, KnowledgeBase
from artprof_server.kb.ontology import local_name, most_specific_class
from artprof_server.perception import vocabulary as v
from artprof_server.perception.labels import LabelIndex, normalize
from artprof_server.perception.literals import hashed, hashed_double
from artprof_server.perception.messages import Detection3D, Detection3DArray, parse_message
from artprof_server.perception.views import ViewGeometry
from artprof_server.perception.vocabulary import float_value as _float

# Detections planned between voluntary releases of the GIL (see _plan). Unconditional:
# releasing only while an HTTP request was being answered made a bare stream 10-15 %
# faster, but whoever waits for the interpreter without being counted (the event loop,
# the subscriptions' dispatcher) then waits for the 1 ms switch interval at every step,
# and events came up to 4x later at p99 (bench/README.md, 2026-12-17).
YIELD_EVERY = 4

log = logging.getLogger("artprof.perception")

Status = Literal["new", "updated"]
GroupKey = tuple[URIRef, str, str | None]  # (class, frame, normalised unknown label)
Cell = tuple[int, int, int]

_UNSAFE = re.compile(r"[^A-Za-z0-9._~-]+")
_ZERO = hashed_double(0.0)
_NEGATIVE_ZERO = hashed_double(-0.0)
_KEEP = object()  # "leave unchanged" for _move's optional arguments
_SINGLE_VALUED = (v.LATEST_DETECTION, v.LENGTH, v.WIDTH, v.HEIGHT, v.DETECTED_LABEL)


@dataclass(frozen=True, slots=True)
class DetectionOutcome:
    """What one detection of a message became."""

    index: int
    object: URIRef
    cls: URIRef
    status: Status
    label: str
    unknown_label: bool
    perception: URIRef | None
    """The sighting's Perception, or None when it was older than a full history."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "object": str(self.object),
            "class": str(self.cls),
            "status": self.status,
            "label": self.label,
            "unknown_label": self.unknown_label,
        }


@dataclass(frozen=True, slots=True)
class IngestResult:
    objects: list[DetectionOutcome]
    perceptions: int
    """Perception individuals written by this message."""
    added: int = 0
    removed: int = 0


@dataclass(slots=True)
class _Tracked:
    """What ingest remembers of one object; mirrors its triples in the knowledge base."""

    iri: URIRef
    cls: URIRef
    unknown_key: str | None
    frame: str
    x: float
    y: float
    z: float
    latest_ts: float
    tracking_id: str | None
    # (timestamp, arrival number, perception) in timestamp order; arrival breaks ties
    history: list[tuple[float, int, URIRef]] = field(default_factory=list)
    # The values the KB holds for the single-valued properties (LATEST_DETECTION, sizes,
    # DETECTED_LABEL), so replacing one needs no read.
    props: dict[URIRef, list[Node]] = field(default_factory=dict)
    cell: Cell | None = None
    epoch: int = 0

    @property
    def group(self) -> GroupKey:
        return (self.cls, self.frame, self.unknown_key)


def _without_perception(outcome: DetectionOutcome) -> DetectionOutcome:
    return DetectionOutcome(
        index=outcome.index,
        object=outcome.object,
        cls=outcome.cls,
        status=outcome.status,
        label=outcome.label,
        unknown_label=outcome.unknown_label,
        perception=None,
    )


class _Grid:
    """A grid hash of object positions per group: cells of ``radius`` edge, so every
    object within ``radius`` of a point lies in the 27 cells around the point's cell."""

    _NEIGHBOURS = tuple((dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1))

    def __init__(self, radius: float) -> None:
        self.cell_size = radius
        self._cells: dict[GroupKey, dict[Cell, set[URIRef]]] = {}

    # Cell coordinates are clamped to this: a position like 1e308 m divided by the cell
    # size is infinite, which has no integer cell (OverflowError). Objects that far out
    # share the edge cells, where the distance check still tells them apart.
    _CELL_BOUND = 1e15

    def cell_of(self, x: float, y: float, z: float) -> Cell:
        size, bound = self.cell_size, self._CELL_BOUND
        return (
            math.floor(min(max(x / size, -bound), bound)),
            math.floor(min(max(y / size, -bound), bound)),
            math.floor(min(max(z / size, -bound), bound)),
        )

    def insert(self, group: GroupKey, cell: Cell, iri: URIRef) -> None:
        self._cells.setdefault(group, {}).setdefault(cell, set()).add(iri)

    def discard(self, group: GroupKey, cell: Cell, iri: URIRef) -> None:
        cells = self._cells.get(group)
        if cells is None:
            return
        members = cells.get(cell)
        if members is not None:
            members.discard(iri)
            if not members:
                del cells[cell]
                if not cells:
                    del self._cells[group]

    def near(self, group: GroupKey, cell: Cell) -> Iterator[URIRef]:
        cells = self._cells.get(group)
        if not cells:
            return
        cx, cy, cz = cell
        for dx, dy, dz in self._NEIGHBOURS:
            members = cells.get((cx + dx, cy + dy, cz + dz))
            if members:
                yield from members

    def clear(self) -> None:
        self._cells.clear()


@dataclass(slots=True)
class _Item:
    """One detection on its way into the batch."""

    index: int
    detection: Detection3D
    label: str
    cls: URIRef
    unknown_key: str | None
    frame: str
    stamp: float
    x: float
    y: float
    z: float
    tracking_id: str | None
    target: _Tracked | None = None


class Perception:
    """Ingests detections into one knowledge base; thread-safe (one ingest at a time).

    Construct once per knowledge base: ``Perception(kb, settings)``; whoever needs it
    (the query built-ins, the planner) is given it by ``build_services``.
    """

    def __init__(self, kb: KnowledgeBase, settings: Settings) -> None:
        from artprof_server.perception.services import HostAllowList, PerceptionServices

        self.kb = kb
        self.settings = settings
        self.history_bound = settings.detection_history
        self.radius = settings.association_radius
        self.services = PerceptionServices(
            self,
            timeout=settings.perception_timeout,
            allowed_hosts=HostAllowList(settings.perception_hosts),
        )
        # Re-entrant: a plan step holds it around its whole transaction (taken before the
        # knowledge base's lock, as every ingest does) and ingests inside.
        self._lock = threading.RLock()
        self._objects: dict[URIRef, _Tracked] = {}
        self._by_track: dict[str, URIRef] = {}
        self._grid = _Grid(self.radius)
        self._labels: LabelIndex | None = None
        self._seen_generation = -1
        self._epoch = 0
        self._arrivals = 0
        self._next_perception = 1
        self._check_mints = False
        self._next_object: dict[str, int] = {}
        self._frames: dict[str, RdfLiteral] = {}
        self._doubles: dict[float, RdfLiteral] = {}
        self._label_literals: dict[str, RdfLiteral] = {}
        # Batches planned against a state that changed before they could be applied
        # (then planned again from the knowledge base).
        self.replans = 0
        with kb.lock:
            self._resync()
            self._seen_generation = self._generation()

    # ---------------------------------------------------------------- public

    def ingest(self, message: Detection3DArray | str | bytes | dict[str, Any]) -> IngestResult:
        """Record one Detection3DArray (validated first when given as JSON or a dict;
        :class:`~.messages.InvalidDetectionMessage` then, and nothing is applied)."""
        if not isinstance(message, Detection3DArray):
            message = parse_message(message)
        kb = self.kb
        with self._lock:
            # Plan without the KB lock, so queries are not held up behind a long message,
            # then apply under it if nobody wrote meanwhile (optimistic concurrency);
            # when somebody did, plan again from the truth, holding the lock.
            try:
                with kb.lock:
                    if self._generation() != self._seen_generation:
                        self._foreign_write()
                    planned_at = self._generation()
                batch, outcomes, written = self._plan(message)
                with kb.lock:
                    if self._generation() != planned_at:
                        self.replans += 1
                        self._resync()
                        self._foreign_write()
                        batch, outcomes, written = self._plan(message)
                    summary = kb.apply(batch)
                    self._seen_generation = self._generation()
                self._check_mints = False
            except BaseException:
                # The indexes were updated while planning; rebuild them from the KB, which
                # holds the truth (the batch was applied whole or not at all).
                log.exception("perception ingest failed; rebuilding indexes from the KB")
                with kb.lock:
                    self._resync()
                    self._seen_generation = self._generation()
                raise
        return IngestResult(outcomes, written, summary.added, summary.removed)

    def lookup_class(self, label: str) -> URIRef | None:
        """The object class a detector label names (None: unknown label)."""
        with self._lock, self.kb.lock:
            if self._generation() != self._seen_generation:
                self._foreign_write()
                self._seen_generation = self._generation()
            return self._label_index().lookup(label)

    @property
    def lock(self) -> threading.RLock:
        """Held by every ingest, before the knowledge base's lock: a caller that ingests
        inside its own atomic section takes it first (the same lock order)."""
        return self._lock

    def _generation(self) -> int:
        """What the optimistic check compares: writes to any graph but the plans graph
        (the planner's bookkeeping never touches what perception tracks)."""
        return self.kb.generation_excluding("plans")

    def resync(self) -> None:
        """Rebuild the indexes from the knowledge base (after a write of ours was taken
        back, e.g. a plan step that failed as a whole)."""
        with self._lock, self.kb.lock:
            self._resync()
            self._seen_generation = self._generation()

    def known_objects(self) -> int:
        """How many objects the association indexes hold."""
        return len(self._objects)

    # ---------------------------------------------------------------- planning

    def _label_index(self) -> LabelIndex:
        if self._labels is None:
            self._labels = LabelIndex(self.kb)
        return self._labels

    def _foreign_write(self) -> None:
        """Someone else wrote: labels may have changed (rebuild the index only if the
        classes or their labels differ) and any object may have been retracted (re-check
        each object on its next touch)."""
        self._epoch += 1
        self._check_mints = True
        if self._labels is not None:
            signature = LabelIndex.read_signature(self.kb)
            if signature != self._labels.signature:
                self._labels = None

    def _plan(self, message: Detection3DArray) -> tuple[Batch, list[DetectionOutcome], int]:
        labels = self._label_index()
        header = message.header
        default_stamp = header.stamp.seconds
        items: list[_Item] = []
        for index, det in enumerate(message.detections):
            if index % YIELD_EVERY == YIELD_EVERY - 1:
                # Let a waiting query thread have the interpreter: a big message is
                # background work, a query is someone waiting for an answer.
                time.sleep(0)
            hypothesis = det.best
            cls = labels.lookup(hypothesis.class_id)
            stamp, frame = default_stamp, header.frame_id
            if det.header is not None:
                if det.header.stamp.sec or det.header.stamp.nanosec:
                    stamp = det.header.stamp.seconds
                if det.header.frame_id:
                    frame = det.header.frame_id
            pos = det.bbox.center.position
            items.append(
                _Item(
                    index=index,
                    detection=det,
                    label=hypothesis.class_id,
                    cls=cls if cls is not None else v.OBJECT,
                    unknown_key=None if cls is not None else normalize(hypothesis.class_id),
                    frame=frame,
                    stamp=stamp,
                    x=pos.x,
                    y=pos.y,
                    z=pos.z,
                    tracking_id=det.id or None,
                )
            )
        self._associate(items)

        batch = Batch(graph="abox", lifespan=message.ttl)
        planned: set[URIRef] = set()
        dropped: set[URIRef] = set()
        outcomes: list[DetectionOutcome] = []
        for item in items:
            status: Status = "updated"
            target = item.target
            if target is None and item.tracking_id is not None:
                # an id seen for the first time earlier in this same message
                known = self._by_track.get(item.tracking_id)
                target = self._objects.get(known) if known is not None else None
            if target is None:
                target, status = self._create(item, batch), "new"
            perception = self._sight(target, item, batch, planned, dropped, new=status == "new")
            outcomes.append(
                DetectionOutcome(
                    index=item.index,
                    object=target.iri,
                    cls=target.cls,
                    status=status,
                    label=item.label,
                    unknown_label=item.unknown_key is not None,
                    perception=perception,
                )
            )
        if message.view is not None:
            self._record_misses(message, {o.object for o in outcomes}, batch)
        if dropped:
            # A perception planned in this very batch and evicted by a later sighting of
            # the same object (one tracking id repeated in a message): never write it.
            batch.additions = [
                t for t in batch.additions if t[0] not in dropped and t[2] not in dropped
            ]
            outcomes = [
                o if o.perception not in dropped else _without_perception(o) for o in outcomes
            ]
        return batch, outcomes, len(planned) - len(dropped)

    def _record_misses(self, message: Detection3DArray, seen: set[URIRef], batch: Batch) -> None:
        """Negative evidence (:mod:`.views`): each known object the message's view should
        have seen but did not gets ``artprof:unseenAt`` = the message's stamp (its one
        value; a later sighting is newer, which the rules compare)."""
        view = message.view
        assert view is not None
        geometry = ViewGeometry.of(view)
        frame = view.frame_id or message.header.frame_id
        stamp = message.header.stamp.seconds
        stamp_literal = v.double(stamp)
        for iri in list(self._objects):
            if iri in seen:
                continue
            state = self._alive(iri)
            if state is None or state.frame != frame or state.latest_ts >= stamp:
                continue
            extents = self._extents_of(state)
            radius = max(extents, default=0.0) / 2 if extents is not None else 0.0
            if not geometry.should_see(state.x, state.y, state.z, radius, extents):
                continue
            for old in self.kb.objects(iri, v.UNSEEN_AT):
                batch.remove(iri, v.UNSEEN_AT, old)
            batch.add(iri, v.UNSEEN_AT, stamp_literal)

    @staticmethod
    def _extents_of(state: _Tracked) -> tuple[float, float, float] | None:
        """The object's measured length, width and height (metres; its newest sighting's
        box), or None when a size is missing."""
        sizes: list[float] = []
        for predicate in v.SIZE_PREDICATES:
            found = [
                node.value
                for node in state.props.get(predicate, [])
                if isinstance(node, RdfLiteral) and isinstance(node.value, float)
            ]
            if not found:
                return None
            sizes.append(found[0])
        return (sizes[0], sizes[1], sizes[2])

    def _associate(self, items: list[_Item]) -> None:
        """Set ``item.target`` to the known object each detection is a sighting of."""
        claimed: set[URIRef] = set()
        for item in items:
            if item.tracking_id is None:
                continue
            iri = self._by_track.get(item.tracking_id)
            target = self._alive(iri) if iri is not None else None
            if target is not None:
                item.target = target
                claimed.add(target.iri)
        radius2 = self.radius * self.radius
        # An item can lose at most len(items) - 1 of its candidates to the message's other
        # items, so its len(items) nearest are all it may need: keeping only those bounds
        # the pairs by len(items)**2 however many objects crowd one spot (a client that
        # piled 10,000 sightings on one point made 10**8 pairs and 10 GB before).
        keep = len(items)
        pairs: list[tuple[float, int, URIRef]] = []
        for position, item in enumerate(items):
            if item.tracking_id is not None:
                continue
            group = (item.cls, item.frame, item.unknown_key)
            cell = self._grid.cell_of(item.x, item.y, item.z)
            candidates: list[tuple[float, int, URIRef]] = []
            for iri in self._grid.near(group, cell):
                if iri in claimed:
                    continue
                known = self._objects.get(iri)
                if known is None:
                    continue
                dx, dy, dz = known.x - item.x, known.y - item.y, known.z - item.z
                # products, not ** 2: a float power overflows with an error, a product to inf
                d2 = dx * dx + dy * dy + dz * dz
                if d2 <= radius2:
                    candidates.append((d2, position, iri))
            if len(candidates) > keep:
                candidates = heapq.nsmallest(keep, candidates, key=lambda pair: pair[0])
            pairs.extend(candidates)
        if not pairs:
            return
        pairs.sort(key=lambda pair: (pair[0], pair[1]))
        for _, position, iri in pairs:
            item = items[position]
            if item.target is not None or iri in claimed:
                continue
            target = self._alive(iri)
            if target is None:
                continue
            item.target = target
            claimed.add(iri)

    def _alive(self, iri: URIRef) -> _Tracked | None:
        """The object's state, re-checked against the KB if anyone else wrote since it was
        last checked; None (and forgotten) when its triples are gone."""
        state = self._objects.get(iri)
        if state is None or state.epoch == self._epoch:
            return state
        triples = self.kb.triples(iri, None, None)
        types = [o for _, p, o in triples if p == v.TYPE]
        if not types:
            self._forget(state)
            return None
        props: dict[URIRef, list[Node]] = {p: [] for p in _SINGLE_VALUED}
        for _, p, o in triples:
            if isinstance(p, URIRef) and p in props:
                props[p].append(o)
        if state.cls not in types:
            self._move(state, cls=self._most_specific(types))
        latest = props[v.LATEST_DETECTION]
        if latest and latest != state.props.get(v.LATEST_DETECTION):
            self._adopt_latest(state, latest[0])
        state.props = props
        state.epoch = self._epoch
        return state

    def _most_specific(self, types: list[Node]) -> URIRef:
        uris = [t for t in types if isinstance(t, URIRef)]
        found = most_specific_class(self.kb, uris)
        if isinstance(found, URIRef):
            return found
        return uris[0] if uris else v.OBJECT

    def _adopt_latest(self, state: _Tracked, perception: Node) -> None:
        """Take the position of a latest detection someone else set."""
        values = [self.kb.value(perception, p) for p in (v.POSITION_X, v.POSITION_Y, v.POSITION_Z)]
        if all(isinstance(x, RdfLiteral) and isinstance(x.value, float) for x in values):
            stamp = self.kb.value(perception, v.TIMESTAMP)
            frame = self.kb.value(perception, v.FRAME_ID)
            self._move(
                state,
                x=values[0].value,  # type: ignore[union-attr]
                y=values[1].value,  # type: ignore[union-attr]
                z=values[2].value,  # type: ignore[union-attr]
                frame=str(frame) if frame is not None else state.frame,
            )
            if isinstance(stamp, RdfLiteral) and isinstance(stamp.value, float):
                state.latest_ts = stamp.value

    # ------------------------------------------------------------ triples

    def _mint_object(self, item: _Item) -> URIRef:
        if item.tracking_id is not None:
            base = _UNSAFE.sub("_", item.tracking_id).strip("_") or "track"
            iri, n = URIRef(v.OBJECT_NS + base), 1
            while self._taken(iri):
                n += 1
                iri = URIRef(f"{v.OBJECT_NS}{base}_{n}")
            return iri
        local = _UNSAFE.sub("_", local_name(item.cls)) or "Object"
        n = self._next_object.get(local, 1)
        iri = URIRef(f"{v.OBJECT_NS}{local}_{n}")
        while self._taken(iri):
            n += 1
            iri = URIRef(f"{v.OBJECT_NS}{local}_{n}")
        self._next_object[local] = n + 1
        return iri

    def _taken(self, iri: URIRef) -> bool:
        return iri in self._objects or self.kb.value(iri, None) is not None

    def _mint_perception(self) -> URIRef:
        n = self._next_perception
        iri = URIRef(f"{v.PERCEPTION_NS}{n}")
        if self._check_mints:
            # A foreign write may have used the IRI (e.g. triples posted by a client);
            # only checked after one, since the check is a KB read per sighting.
            while self.kb.value(iri, None) is not None:
                n += 1
                iri = URIRef(f"{v.PERCEPTION_NS}{n}")
        self._next_perception = n + 1
        return iri

    def _common_double(self, value: float) -> RdfLiteral:
        """An xsd:double literal from a small cache of recently used values."""
        if value == 0.0:
            # 0.0 and -0.0 are one dict key but two literals ("0.0", "-0.0")
            return _ZERO if math.copysign(1.0, value) > 0 else _NEGATIVE_ZERO
        lit = self._doubles.get(value)
        if lit is None:
            if len(self._doubles) >= 16384:
                self._doubles.clear()
            lit = self._doubles[value] = hashed_double(value)
        return lit

    def _frame_literal(self, frame: str) -> RdfLiteral:
        lit = self._frames.get(frame)
        if lit is None:
            if len(self._frames) > 10_000:
                self._frames.clear()
            lit = self._frames[frame] = hashed(v.string(frame))
        return lit

    def _label_literal(self, label: str) -> RdfLiteral:
        lit = self._label_literals.get(label)
        if lit is None:
            if len(self._label_literals) > 10_000:
                self._label_literals.clear()
            lit = self._label_literals[label] = hashed(v.string(label))
        return lit

    def _create(self, item: _Item, batch: Batch) -> _Tracked:
        iri = self._mint_object(item)
        add = batch.additions.append
        add((iri, v.TYPE, item.cls))
        label = self._label_literal(item.label)
        add((iri, v.DETECTED_LABEL, label))
        if item.tracking_id is not None:
            add((iri, v.TRACKING_ID, v.string(item.tracking_id)))
            self._by_track[item.tracking_id] = iri
        state = _Tracked(
            iri=iri,
            cls=item.cls,
            unknown_key=item.unknown_key,
            frame=item.frame,
            x=item.x,
            y=item.y,
            z=item.z,
            latest_ts=-math.inf,
            tracking_id=item.tracking_id,
            props={p: [] for p in _SINGLE_VALUED},
            epoch=self._epoch,
        )
        state.props[v.DETECTED_LABEL] = [label]
        self._objects[iri] = state
        state.cell = self._grid.cell_of(item.x, item.y, item.z)
        self._grid.insert(state.group, state.cell, iri)
        return state

    def _replace(self, state: _Tracked, predicate: URIRef, value: Node, batch: Batch) -> None:
        old = state.props.get(predicate) or []
        # Cached literals make an unchanged value the same object: no rdflib __eq__.
        if len(old) == 1 and (old[0] is value or old[0] == value):
            return
        for node in old:
            batch.removals.append((state.iri, predicate, node))
        batch.additions.append((state.iri, predicate, value))
        state.props[predicate] = [value]

    def _sight(
        self,
        state: _Tracked,
        item: _Item,
        batch: Batch,
        planned: set[URIRef],
        dropped: set[URIRef],
        *,
        new: bool,
    ) -> URIRef | None:
        """Add the sighting's Perception to ``state``; returns it (None: not written)."""
        history = state.history
        bound = self.history_bound
        if len(history) >= bound and item.stamp < history[0][0]:
            return None  # older than every kept sighting of a full history
        det = item.detection
        perception = self._mint_perception()
        planned.add(perception)
        orientation = det.bbox.center.orientation
        # Literals that keep their hash (the index, the lifespans and the event hub hash
        # each of them a dozen times or more, see .literals), shared where values repeat:
        # orientation, score and size (identity quaternions, fixed-size boxes), the
        # position of an object that stays where it is (a simulator reports exactly the
        # same one every frame) and a message's stamp. A shared literal saves its
        # construction and makes the index's comparisons identity checks, where an equal
        # but distinct literal runs rdflib's __eq__ (Python) at each of its lookups.
        common = self._common_double
        batch.additions.extend(
            (
                (perception, v.TYPE, v.PERCEPTION),
                (perception, v.DETECTION_OF, state.iri),
                (perception, v.TIMESTAMP, common(item.stamp)),
                (perception, v.POSITION_X, common(item.x)),
                (perception, v.POSITION_Y, common(item.y)),
                (perception, v.POSITION_Z, common(item.z)),
                (perception, v.ORIENTATION_X, common(orientation.x)),
                (perception, v.ORIENTATION_Y, common(orientation.y)),
                (perception, v.ORIENTATION_Z, common(orientation.z)),
                (perception, v.ORIENTATION_W, common(orientation.w)),
                (perception, v.DETECTION_SCORE, common(det.best.score)),
                (perception, v.FRAME_ID, self._frame_literal(item.frame)),
            )
        )
        self._arrivals += 1
        entry = (item.stamp, self._arrivals, perception)
        if not history or entry > history[-1]:
            history.append(entry)
        else:
            bisect.insort(history, entry)

        if item.stamp >= state.latest_ts:
            # The newest sighting: the object's pose, size and label follow it.
            state.latest_ts = item.stamp
            self._replace(state, v.LATEST_DETECTION, perception, batch)
            size = det.bbox.size
            self._replace(state, v.LENGTH, common(size.x), batch)
            self._replace(state, v.WIDTH, common(size.y), batch)
            self._replace(state, v.HEIGHT, common(size.z), batch)
            if not new:
                self._replace(state, v.DETECTED_LABEL, self._label_literal(item.label), batch)
                retype = item.cls != state.cls and state.tracking_id is not None
                if retype:
                    # The tracker's identity stands; its class follows the detector.
                    batch.removals.append((state.iri, v.TYPE, state.cls))
                    batch.additions.append((state.iri, v.TYPE, item.cls))
                    self._move(state, cls=item.cls, unknown_key=item.unknown_key)
                self._move(state, frame=item.frame, x=item.x, y=item.y, z=item.z)

        while len(history) > bound:
            _, _, old = history.pop(0)
            if old in planned:
                dropped.add(old)
                continue
            batch.removals.extend(self.kb.triples(old, None, None))
            batch.removals.extend(self.kb.triples(None, None, old))
        return perception

    # ------------------------------------------------------------ indexes

    def _move(
        self,
        state: _Tracked,
        *,
        cls: URIRef | None = None,
        unknown_key: str | object | None = _KEEP,
        frame: str | None = None,
        x: float | None = None,
        y: float | None = None,
        z: float | None = None,
    ) -> None:
        """Change an object's class, frame or position, keeping the grid in step.

        A class other than ``artprof:Object`` clears the unknown-label key unless one is
        given."""
        old_group, old_cell = state.group, state.cell
        if cls is not None:
            state.cls = cls
            if unknown_key is _KEEP and cls != v.OBJECT:
                unknown_key = None
        if unknown_key is not _KEEP:
            state.unknown_key = unknown_key  # type: ignore[assignment]
        if frame is not None:
            state.frame = frame
        if x is not None and y is not None and z is not None:
            state.x, state.y, state.z = x, y, z
        cell = self._grid.cell_of(state.x, state.y, state.z)
        group = state.group
        if group != old_group or cell != old_cell:
            if old_cell is not None:
                self._grid.discard(old_group, old_cell, state.iri)
            self._grid.insert(group, cell, state.iri)
            state.cell = cell

    def _forget(self, state: _Tracked) -> None:
        self._objects.pop(state.iri, None)
        if state.cell is not None:
            self._grid.discard(state.group, state.cell, state.iri)
        if state.tracking_id is not None and self._by_track.get(state.tracking_id) == state.iri:
            del self._by_track[state.tracking_id]

    def _resync(self) -> None:
        """Rebuild every index from the knowledge base (at start, and after a failure):
        objects are the targets of ``detectionOf``; their latest detection gives the
        position used for association."""
        kb = self.kb
        self._objects.clear()
        self._by_track.clear()
        self._grid.clear()
        self._labels = None
        self._epoch += 1
        histories: dict[Node, list[tuple[float, int, URIRef]]] = {}
        highest = 0
        for perception, _, obj in kb.triples(None, v.DETECTION_OF, None):
            if not isinstance(perception, URIRef) or not isinstance(obj, URIRef):
                continue
            stamp = kb.value(perception, v.TIMESTAMP)
            ts = _float(stamp, 0.0)
            self._arrivals += 1
            histories.setdefault(obj, []).append((ts, self._arrivals, perception))
            text = str(perception)
            if text.startswith(v.PERCEPTION_NS) and text[len(v.PERCEPTION_NS) :].isdigit():
                highest = max(highest, int(text[len(v.PERCEPTION_NS) :]))
        self._next_perception = max(self._next_perception, highest + 1)
        for obj, history in histories.items():
            assert isinstance(obj, URIRef)
            history.sort()
            types = kb.objects(obj, v.TYPE)
            if not types:
                continue
            tracking = kb.value(obj, v.TRACKING_ID)
            labels = kb.objects(obj, v.DETECTED_LABEL)
            cls = self._most_specific(types)
            state = _Tracked(
                iri=obj,
                cls=cls,
                unknown_key=normalize(str(labels[0])) if cls == v.OBJECT and labels else None,
                frame="",
                x=0.0,
                y=0.0,
                z=0.0,
                latest_ts=-math.inf,
                tracking_id=str(tracking) if tracking is not None else None,
                history=history,
                epoch=self._epoch,
            )
            state.props = {p: kb.objects(obj, p) for p in _SINGLE_VALUED}
            latest = state.props[v.LATEST_DETECTION]
            self._objects[obj] = state
            if latest:
                self._adopt_latest(state, latest[0])
            if state.cell is None:
                state.cell = self._grid.cell_of(state.x, state.y, state.z)
                self._grid.insert(state.group, state.cell, obj)
            if state.tracking_id is not None:
                self._by_track[state.tracking_id] = obj
