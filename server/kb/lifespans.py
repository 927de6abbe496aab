"""Facts with a lifespan: triples (and individuals) that expire.

A lifespan comes from the write (``Batch.lifespan``: ``"ttl"`` on ``POST /triples`` and
on a detection message, ``rdf_assert/4``'s ``lifespan(S)`` option) or, when the write
gives none, from the ontology:

* ``P artprof:lifespan S`` on a property: every triple with predicate ``P`` expires
  ``S`` seconds after it was (last) asserted;
* ``C artprof:lifespan S`` on a class: an individual typed ``C`` (or a subclass)
  expires ``S`` seconds after it was typed so — every triple with it as subject or
  object goes (the shipped ontology gives ``artprof:Perception`` sightings one).

Asserting a triple again renews its lifespan (or makes it permanent when the new write
has none). Expired facts are removed in one batch (per graph) through
:meth:`KnowledgeBase.apply`, so live subscribers see the expiry as one change and a
persistent store records it; an expiry round chooses what is due under the write lock,
so no renewal comes between choosing a fact and removing it.

On a durable store the schedule is durable too: every change to it (a fact given an
expiry, renewed, made permanent, expired) is committed in the same log row as the
batch that made it (:meth:`KnowledgeBase.add_record_hook`), as a wall-clock time, and
snapshots hold the schedule as of their position. After a restart the schedule is read
back: a fact whose time passed while the server was down is removed at once (one
batch), a pending one expires on time.

A fact a write removes before its time leaves the schedule with it (a triple when it
goes, an individual once no triple of its graph mentions it). A batch that is taken
back (its commit failed, its atomic section failed) takes its schedule changes back
too, and an expiry round the store refuses leaves its facts due.
"""

from __future__ import annotations

import heapq
import json
import logging
import threading
import time
from collections.abc import Callable
from typing import Literal as TypingLiteral

from rdflib import OWL, RDFS, BNode, Literal, URIRef
from rdflib.term import Node

from artprof_server.kb.knowledge_base import RDF_TYPE, Batch, KnowledgeBase, Triple
from artprof_server.kb.records import term_from_nt, term_to_nt, triple_from_nt
from artprof_server.kb.store import GraphName
from artprof_server.namespaces import ARTPROF

log = logging.getLogger("artprof.kb.lifespans")

LIFESPAN = ARTPROF.lifespan

# What expires: one triple of a graph, or everything about an individual in a graph.
Entry = tuple[TypingLiteral["triple", "individual"], GraphName, Triple | Node]

# A set lookup compares hashes in C; ``p == RDF_TYPE`` runs rdflib's Python ``__eq__``.
_IS_RDF_TYPE = frozenset({RDF_TYPE})
# What an individual can be; ``type(o) in`` it is a C-level test, where ``isinstance(o,
# Literal)`` goes through rdflib's ABC machinery (a tenth of a detection's removals' cost).
_RESOURCE_TYPES = frozenset({URIRef, BNode})


class Lifespans:
    """The expiry schedule of one knowledge base, and the thread that enforces it."""

    def __init__(
        self,
        kb: KnowledgeBase,
        clock: Callable[[], float] = time.monotonic,
        *,
        start: bool = True,
        wall: Callable[[], float] = time.time,
    ) -> None:
        """``start=False``: no thread; the owner calls :meth:`expire_due` itself.
        ``clock`` schedules; ``wall`` dates what a durable store keeps."""
        self.kb = kb
        self.clock = clock
        self.wall = wall
        self._due: dict[Entry, float] = {}
        # How many of _due's entries are single triples: while none is, a batch's
        # additions cannot renew or make permanent anything, and are not looked up (a
        # lookup hashes the triple, literals' hashes being Python code: about a third of
        # this hook's time on a detection stream).
        self._due_triples = 0
        self._heap: list[tuple[float, int, Entry]] = []
        self._counter = 0
        self._defaults_at = -1
        self._property_defaults: dict[Node, float] = {}
        self._class_defaults: dict[Node, float] = {}
        self._class_cache: dict[Node, float | None] = {}
        self._lock = threading.Condition(threading.Lock())
        self._closed = False
        self.expired_batches = 0
        self._expiring: list[Entry] = []  # what the expiry batch being applied removes
        # What the batches not yet final did to the schedule, in order: (entry, its time
        # before, None when it had none). A batch the store refuses, or the atomic
        # section ``_logged_by`` when it fails, is taken back with its schedule changes.
        self._undo_log: list[tuple[Entry, float | None]] = []
        self._logged_by: object | None = None
        with kb.lock:
            self._restore(getattr(kb.store, "expiries", {}))
            kb.add_record_hook(self._on_batch, self._on_taken_back)
        self._thread = threading.Thread(target=self._run, name="artprof-lifespans", daemon=True)
        if start:
            self._thread.start()

    def __len__(self) -> int:
        """How many facts are scheduled to expire."""
        return len(self._due)

    # -------------------------------------------------------------- defaults

    def _refresh_defaults(self) -> None:
        """Read ``artprof:lifespan`` declarations (again after a schema change)."""
        if self._defaults_at == self.kb.schema_generation:
            return
        properties: dict[Node, float] = {}
        classes: dict[Node, float] = {}
        for subject, _, value in self.kb.triples(None, LIFESPAN, None):
            seconds = _seconds(value)
            if seconds is None:
                log.warning("ignoring artprof:lifespan %r of %s: not positive", value, subject)
                continue
            has_superclass = self.kb.value(subject, RDFS.subClassOf) is not None
            if has_superclass or not _CLASS_TYPES.isdisjoint(self.kb.direct_types(subject)):
                classes[subject] = seconds
            else:
                properties[subject] = seconds
        self._property_defaults = properties
        self._class_defaults = classes
        self._class_cache = {}
        self._defaults_at = self.kb.schema_generation

    def _class_default(self, cls: Node) -> float | None:
        found = self._class_cache.get(cls, 0.0)
        if found != 0.0:
            return found
        spans = [s for c, s in self._class_defaults.items() if c in self.kb.superclasses_of(cls)]
        found = min(spans) if spans else None
        self._class_cache[cls] = found
        return found

    # ------------------------------------------------------------ scheduling

    def _restore(self, stored: dict[str, float]) -> None:
        """Schedule what a durable store kept (wall-clock times: the time spent down
        counts; what is overdue goes at the first expiry round)."""
        offset = self.clock() - self.wall()
        with self._lock:
            for key, at in stored.items():
                self._set_due(_entry_from_key(key), at + offset)
            self._lock.notify()

    def _set_due(self, entry: Entry, at: float) -> None:
        """Schedule ``entry`` at ``at`` (the caller holds the lock). The batch hook's own
        loop does the same inline: it runs for every sighting."""
        if entry[0] == "triple" and entry not in self._due:
            self._due_triples += 1
        self._due[entry] = at
        self._counter += 1
        heapq.heappush(self._heap, (at, self._counter, entry))

    def _on_batch(
        self,
        batch: Batch,
        removed: list[tuple[GraphName, list[Triple]]],
        released: dict[GraphName, list[Node]],
    ) -> list[list[object]]:
        """Runs under the write lock with every applied batch, before the store commits
        it; returns the schedule's changes, committed with the batch."""
        # Only a durable store keeps the schedule's changes: for the others their keys
        # (JSON of N-Triples terms, per scheduled fact) are not made.
        durable = self.kb.store.persistent
        section = self.kb.section
        if section is None or section is not self._logged_by:
            self._undo_log = []  # the batches before this one are final
            self._logged_by = section
        changes: list[list[object]] = []
        if self._expiring:
            gone, self._expiring = self._expiring, []
            changes = [[_key(entry), None] for entry in gone] if durable else []
        if removed and self._due:
            changes += self._unschedule_removed(removed, released, durable)
        if batch.graph == "tbox" or not batch.additions:
            return changes
        self._refresh_defaults()
        explicit = batch.lifespan
        properties = self._property_defaults
        now = self.clock()
        scheduled: list[tuple[Entry, float | None]] = []
        # Only this hook adds triple entries (the expiry thread only takes them away), so
        # while there are none a triple without a lifespan has nothing to make permanent.
        renewable = self._due_triples > 0
        graph = batch.graph
        if explicit is not None or renewable:
            for triple in batch.additions:
                span = explicit if explicit is not None else properties.get(triple[1])
                scheduled.append((("triple", graph, triple), span))
        elif properties:  # only the triples of a property with a lifespan
            scheduled += [
                (("triple", graph, t), properties[t[1]])
                for t in batch.additions
                if t[1] in properties
            ]
        if self._class_defaults:
            for s, p, o in batch.additions:
                if p in _IS_RDF_TYPE:
                    class_span = self._class_default(o)
                    if class_span is not None:
                        scheduled.append((("individual", graph, s), class_span))
        wall = self.wall() if scheduled else 0.0
        undo = self._undo_log
        with self._lock:
            due = self._due
            soonest = self._heap[0][0] if self._heap else None
            for entry, span in scheduled:
                before = due.get(entry)
                if span is None:
                    # asserted again without one: permanent (only triples come here)
                    if before is not None:
                        del due[entry]
                        self._due_triples -= 1
                        undo.append((entry, before))
                        if durable:
                            changes.append([_key(entry), None])
                    continue
                at = now + span
                if before is None and entry[0] == "triple":
                    self._due_triples += 1
                undo.append((entry, before))
                due[entry] = at
                if durable:
                    changes.append([_key(entry), wall + span])
                self._counter += 1
                heapq.heappush(self._heap, (at, self._counter, entry))
            if self._heap and (soonest is None or self._heap[0][0] < soonest):
                self._lock.notify()
        return changes

    def _unschedule_removed(
        self,
        removed: list[tuple[GraphName, list[Triple]]],
        released: dict[GraphName, list[Node]],
        durable: bool,
    ) -> list[list[object]]:
        """Take off the schedule what a batch removed: a triple that went, and an
        individual that no triple of its graph mentions any more (its expiry would
        remove nothing). Without this a history-bounded stream of sightings, which
        removes one sighting for every one it adds, kept an entry per removed sighting
        until its time: an hour's worth for the shipped Perception lifespan."""
        undo = self._undo_log
        changes: list[list[object]] = []
        with self._lock:
            due = self._due
            if self._due_triples:
                for graph, triples in removed:
                    for triple in triples:
                        entry: Entry = ("triple", graph, triple)
                        at = due.pop(entry, None)
                        if at is not None:
                            self._due_triples -= 1
                            undo.append((entry, at))
                            if durable:
                                changes.append([_key(entry), None])
            if len(due) > self._due_triples:  # some individual is scheduled
                for graph, nodes in released.items():
                    # not literals: hashing one runs Python code, and none is an individual
                    resources = [n for n in nodes if type(n) in _RESOURCE_TYPES]
                    for node in resources:
                        entry = ("individual", graph, node)
                        if entry in due and not self.kb.mentions(node, graph):
                            undo.append((entry, due.pop(entry)))
                            if durable:
                                changes.append([_key(entry), None])
            if len(self._heap) > 2 * len(due) + 1024:
                # Most of the heap is entries taken off: rebuild it from the schedule (a
                # sorted list is a heap), so that it stays the schedule's size.
                first = self._counter + 1
                self._heap = sorted((at, n, e) for n, (e, at) in enumerate(due.items(), first))
                self._counter += len(due)
        return changes

    def _on_taken_back(self) -> None:
        """The batches not yet final were taken back (a refused commit, a failed atomic
        section): so is what they did to the schedule, newest first."""
        undo, self._undo_log = self._undo_log, []
        if not undo:
            return
        with self._lock:
            due = self._due
            for entry, before in reversed(undo):
                if before is not None:
                    self._set_due(entry, before)
                elif due.pop(entry, None) is not None and entry[0] == "triple":
                    self._due_triples -= 1
            self._lock.notify()

    # --------------------------------------------------------------- expiry

    def expire_due(self) -> int:
        """Remove every fact whose time has come, one batch per graph, all in one atomic
        section; returns how many triples went.

        What is due is chosen under the write lock and removed before it is released,
        so a write that renews a fact comes either before the round (and the fact is no
        longer due) or after it (and asserts it anew). A round that chose first and took
        the lock afterwards removed a fact renewed in between, after the renewal had
        been acknowledged."""
        if not self._anything_due(self.clock()):
            return 0  # without the write lock: most wake-ups find a renewed entry's old time
        doomed: dict[GraphName, list[tuple[Entry, float]]] = {}
        removed = 0
        try:
            with self.kb.atomic():
                now = self.clock()
                with self._lock:
                    heap, due = self._heap, self._due
                    while heap and heap[0][0] <= now:
                        at, _, entry = heapq.heappop(heap)
                        if due.get(entry) == at:  # not renewed since
                            del due[entry]
                            if entry[0] == "triple":
                                self._due_triples -= 1
                            doomed.setdefault(entry[1], []).append((entry, at))
                for graph, entries in doomed.items():
                    removals: list[Triple] = []
                    for (kind, _, what), _ in entries:
                        if kind == "triple":
                            removals.append(what)  # type: ignore[arg-type]
                        else:
                            removals += self.kb.triples(what, None, None)  # type: ignore[arg-type]
                            removals += self.kb.triples(None, None, what)  # type: ignore[arg-type]
                    # their schedule entries go with the batch
                    self._expiring = [entry for entry, _ in entries]
                    try:
                        removed += self.kb.apply(
                            Batch(
                                graph=graph,
                                removals=list(dict.fromkeys(removals)),
                                remove_from=graph,
                            )
                        ).removed
                    finally:
                        self._expiring = []
        except BaseException:
            # Nothing of the round was applied: what it was to remove stays due, and goes
            # at the next round.
            self._reschedule([pair for entries in doomed.values() for pair in entries])
            raise
        self.expired_batches += len(doomed)
        return removed

    def _anything_due(self, now: float) -> bool:
        """Whether a fact is due at ``now``; drops the heap's stale entries on the way
        (the old times of renewed or removed facts)."""
        with self._lock:
            heap, due = self._heap, self._due
            while heap:
                at, _, entry = heap[0]
                if due.get(entry) == at:
                    return at <= now
                heapq.heappop(heap)
            return False

    def _reschedule(self, entries: list[tuple[Entry, float]]) -> None:
        """Put entries back at their times, unless renewed meanwhile."""
        with self._lock:
            for entry, at in entries:
                if entry not in self._due:
                    self._set_due(entry, at)
            self._lock.notify()

    def _run(self) -> None:
        while True:
            with self._lock:
                while not self._closed:
                    wait = self._heap[0][0] - self.clock() if self._heap else None
                    if wait is not None and wait <= 0:
                        break
                    self._lock.wait(timeout=wait)
                if self._closed:
                    return
            try:
                self.expire_due()
            except Exception:  # the store failed: try again at the next due time
                log.exception("expiring facts failed")
                time.sleep(0.5)

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._lock.notify()
        if self._thread.is_alive():
            self._thread.join(timeout=5)


_CLASS_TYPES = frozenset({OWL.Class, RDFS.Class})


def _key(entry: Entry) -> str:
    """An entry as a durable store keeps it (one line of JSON, terms in N-Triples)."""
    kind, graph, what = entry
    if kind == "triple":
        terms: object = [term_to_nt(t) for t in what]  # type: ignore[union-attr]
    else:
        terms = term_to_nt(what)  # type: ignore[arg-type]
    return json.dumps([kind, graph, terms], ensure_ascii=False, separators=(",", ":"))


def _entry_from_key(key: str) -> Entry:
    kind, graph, terms = json.loads(key)
    if kind == "triple":
        return ("triple", graph, triple_from_nt(terms))
    return ("individual", graph, term_from_nt(terms))


def _seconds(value: Node) -> float | None:
    if isinstance(value, Literal):
        try:
            seconds = float(value.toPython())
        except (TypeError, ValueError):
            return None
        return seconds if seconds > 0 else None
    return None
