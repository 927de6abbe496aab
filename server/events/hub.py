"""Live subscriptions: a goal's solutions pushed to subscribers when a write changes them.

No HTTP here. The :class:`EventHub` listens to every batch the knowledge base applies
(:meth:`KnowledgeBase.add_listener`) — whoever wrote it, a query's ``rdf_assert`` and
``rdf_retract`` included — and to every change of the clause database
(``assertz``/``retract``/... of a dynamic predicate, :attr:`Database.listeners`); the
listener, running under the write lock, only
finds the subscriptions the batch can affect (through the index of
:mod:`artprof_server.events.dependencies`) and marks them dirty. One dispatcher thread
re-evaluates the dirty subscriptions, compares the new solution set with the last one
and puts an event in each affected subscription's :class:`Outbox`. Many batches that
arrive while the dispatcher works coalesce into one re-evaluation per subscription.

Guarantees:

* Every event is computed from a state the knowledge base really was in, and the last
  event a subscriber gets (or its ``lost`` event's ``solutions``) matches the current
  state once writes pause: a write made while a goal was being evaluated is checked
  against the reads of that evaluation, and the goal evaluated again when they meet.
* A subscriber's outbox is bounded: when it is full (a slow consumer), its pending
  events are dropped and it gets one ``lost`` event with the current solutions instead.
* Schema-level writes (``ChangeSummary.schema``: the TBox, class hierarchies,
  operators) and rule changes (:meth:`EventHub.invalidate_all`) re-evaluate every
  subscription. Answers that come from outside the knowledge base (a perception service
  called by ``comp_object_detect/2``, the clock) do not trigger anything by themselves.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import secrets
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from artprof_server.access import Role, acting_as
from artprof_server.errors import ArtprofError, NotFound, ResourceLimitExceeded
from artprof_server.events.dependencies import (
    ANY,
    Key,
    meets,
    predicate_key,
    read_keys,
)
from artprof_server.kb import ChangeSummary, KnowledgeBase, Triple
from artprof_server.query import Engine, encode_solution

log = logging.getLogger("artprof.events")

Trigger = Literal["change", "true", "false", "toggle"]
TRIGGERS: tuple[Trigger, ...] = ("change", "true", "false", "toggle")
Event = dict[str, Any]
EncodedSolution = dict[str, Any]
Wake = Callable[[], None]

# How many recent batches' keys the hub remembers to check an evaluation that ran while
# they were applied; past that, the evaluation is simply repeated.
RECENT_BATCHES = 4096


Change = frozenset[Key] | tuple[tuple[Triple, ...], tuple[Triple, ...]] | None
_NONE: frozenset[Key] = frozenset()  # a batch no evaluation in flight has to check


def _nothing() -> None:
    return None


def _canonical(solution: EncodedSolution) -> str:
    return json.dumps(solution, sort_keys=True, separators=(",", ":"))


@dataclass
class Outbox:
    """The bounded queue of one subscription's events (thread-safe).

    ``limit`` events at most: when one more arrives, the pending events are dropped and
    the next :meth:`drain` yields one ``lost`` event with the subscription's solutions
    at that moment instead.
    """

    subscription: Subscription
    limit: int
    events: deque[Event] = field(default_factory=deque)
    lost: bool = False
    lost_count: int = 0

    def put(self, event: Event) -> None:
        """Queue an event (the caller holds the subscription's lock)."""
        if self.lost:
            return
        if len(self.events) >= self.limit:
            self.events.clear()
            self.lost = True
            self.lost_count += 1
            return
        self.events.append(event)

    def drain(self) -> list[Event]:
        """Every pending event, oldest first (the caller holds the subscription's lock)."""
        if self.lost:
            self.lost = False
            self.events.clear()
            sub = self.subscription
            lost: Event = {
                "subscription": sub.id,
                "lost": True,
                "holds": bool(sub.solutions),
                "solutions": list(sub.solutions.values()),
            }
            if sub.ended is not None:
                lost["ended"] = True
            return [lost]
        out = list(self.events)
        self.events.clear()
        return out


# The reasons a subscription ends by itself, with an event saying so (not asked to end).
_SELF_ENDS = frozenset({"once", "error"})


@dataclass(eq=False)
class Subscription:
    """One live goal. ``solutions`` is the last solution set sent (canonical JSON ->
    solution); ``ended`` is why it stopped (``"once"``, ``"error"``, ``"unsubscribed"``,
    ``"closed"``) or None while it runs."""

    id: str
    query: str
    on: Trigger
    once: bool
    owner: str | None
    queue_size: int = 100
    principal: str | None = None  # who made it (a token's owner name), for stream access
    wake: Wake = _nothing
    solutions: dict[str, EncodedSolution] = field(default_factory=dict)
    keys: frozenset[Key] = frozenset()
    ended: str | None = None
    initial: list[EncodedSolution] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)
    outbox: Outbox = field(init=False)
    detached_since: float | None = field(default_factory=time.monotonic)

    def __post_init__(self) -> None:
        self.outbox = Outbox(self, limit=self.queue_size)

    @property
    def holds(self) -> bool:
        return bool(self.solutions)

    def drain(self) -> list[Event]:
        with self.lock:
            return self.outbox.drain()

    def attach(self, wake: Wake) -> None:
        """A consumer (a socket, an event stream) takes the events from now on."""
        with self.lock:
            self.wake = wake
            self.detached_since = None
        wake()

    def detach(self) -> None:
        with self.lock:
            self.wake = _nothing
            self.detached_since = time.monotonic()


class EventHub:
    """The live subscriptions of one server."""

    def __init__(
        self,
        kb: KnowledgeBase,
        engine: Engine,
        *,
        max_subscriptions: int = 10_000,
        max_per_owner: int = 1000,
        queue_size: int = 100,
        max_solutions: int = 10_000,
        time_limit: float | None = None,
    ) -> None:
        self.kb = kb
        self.engine = engine
        self.max_subscriptions = max_subscriptions
        self.max_per_owner = max_per_owner
        self.queue_size = queue_size
        self.max_solutions = max_solutions
        self.time_limit = time_limit
        self._subscriptions: dict[str, Subscription] = {}
        # Event stream subscriptions (no owning socket) that ended by themselves (their
        # once event, an error) while no stream was reading them: kept until a stream
        # reads their last events (discard_ended) or the idle timeout, so that those
        # events are not lost with them.
        self._ended_unread: dict[str, Subscription] = {}
        self._by_owner: dict[str, set[str]] = {}
        self._index: dict[Key, set[str]] = {}
        self._any: set[str] = set()
        self._dirty: set[str] = set()
        # (batch number, what it changed): None for "anything" (schema, rules), a key set
        # (a predicate's clauses), or the batch's (additions, removals) — kept only while
        # some evaluation is in flight, the only time they are looked at
        self._recent: deque[tuple[int, Change]] = deque(maxlen=RECENT_BATCHES)
        # which predicates have ("po", p, o) keys, and how many keys of each other kind
        # ("sp", "p", "s", "o") the index holds: a batch is looked up only for the kinds
        # some subscription has (a changed triple's literal object is hashed only when
        # an ("o", o) key may match it)
        self._po_predicates: dict[object, int] = {}
        self._kinds: dict[str, int] = {"sp": 0, "p": 0, "s": 0, "o": 0}
        self._seq = 0
        self._lock = threading.Lock()
        self._wakeup = threading.Condition(self._lock)
        self._counter = itertools.count(1)
        self._closed = False
        self._busy = False  # the dispatcher is evaluating
        self._evaluating = 0  # subscribe() calls evaluating their goal now
        self.evaluations = 0
        kb.add_listener(self._on_change)
        engine.database.listeners.append(self._on_predicate_change)
        self._thread = threading.Thread(target=self._run, name="artprof-events", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------ subscribing

    def __len__(self) -> int:
        return len(self._subscriptions)

    def subscribe(
        self,
        query: str,
        on: Trigger = "change",
        once: bool = False,
        owner: str | None = None,
    ) -> Subscription:
        """Open a subscription and evaluate its goal now (``initial`` is that state; no
        event is sent for it, later events are changes from it). Raises the query's
        errors (syntax, unknown predicate, time limit) and ResourceLimitExceeded past a
        bound."""
        if on not in TRIGGERS:
            raise ValueError(f"unknown trigger {on!r}")
        self._check_room(owner)
        sub = Subscription(
            id=f"s{next(self._counter)}-{secrets.token_hex(4)}",
            query=query,
            on=on,
            once=once,
            owner=owner,
            queue_size=self.queue_size,
        )
        with self._lock:
            self._evaluating += 1
            seq = self._seq
        try:
            solutions, keys = self._evaluate(query)
        except BaseException:
            with self._lock:
                self._evaluating -= 1
            raise
        sub.solutions = solutions
        sub.initial = list(solutions.values())  # events report changes from this state
        with self._lock:
            # Still counted as evaluating until it is indexed: the writes applied
            # meanwhile are recorded in full for the check below.
            self._evaluating -= 1
            self._check_room(owner)
            self._subscriptions[sub.id] = sub
            if owner is not None:
                self._by_owner.setdefault(owner, set()).add(sub.id)
            self._set_keys(sub, keys)
            if self._changed_since(seq, keys):
                self._dirty.add(sub.id)
                self._wakeup.notify()
        return sub

    def _check_room(self, owner: str | None) -> None:
        if len(self._subscriptions) >= self.max_subscriptions:
            raise ResourceLimitExceeded(
                f"the server has {self.max_subscriptions} subscriptions, its limit; end some first",
                limit=self.max_subscriptions,
            )
        if owner is not None and len(self._by_owner.get(owner, ())) >= self.max_per_owner:
            raise ResourceLimitExceeded(
                f"this connection has {self.max_per_owner} subscriptions, its limit; "
                "unsubscribe some first",
                limit=self.max_per_owner,
            )

    def get(self, subscription_id: str) -> Subscription:
        """A running subscription, or an event stream one that ended by itself with
        events nobody has read yet."""
        sub = self._subscriptions.get(subscription_id) or self._ended_unread.get(subscription_id)
        if sub is None:
            raise NotFound(
                f"no subscription with id {subscription_id!r}", subscription=subscription_id
            )
        return sub

    def discard_ended(self, subscription_id: str) -> None:
        """An ended subscription's last events were read: forget it."""
        with self._lock:
            self._ended_unread.pop(subscription_id, None)

    def unsubscribe(self, subscription_id: str, reason: str = "unsubscribed") -> Subscription:
        """End a subscription (NotFound for an unknown id); its pending events stay
        readable from the returned object."""
        with self._lock:
            sub = self._subscriptions.get(subscription_id)
            if sub is None:
                ended = self._ended_unread.pop(subscription_id, None)
                if ended is not None:  # ended by itself; its unread events go with it
                    return ended
                raise NotFound(
                    f"no subscription with id {subscription_id!r}", subscription=subscription_id
                )
            self._forget(sub, reason)
        return sub

    def close_owner(self, owner: str) -> int:
        """End every subscription of a connection (it closed); returns how many."""
        with self._lock:
            ids = list(self._by_owner.get(owner, ()))
            for sid in ids:
                sub = self._subscriptions.get(sid)
                if sub is not None:
                    self._forget(sub, "closed")
        return len(ids)

    def expire_detached(self, idle_timeout: float) -> int:
        """End subscriptions nobody has consumed for ``idle_timeout`` seconds (an event
        stream subscription whose client went away)."""
        now = time.monotonic()
        with self._lock:
            doomed = [
                sub
                for sub in self._subscriptions.values()
                if sub.owner is None
                and sub.detached_since is not None
                and now - sub.detached_since > idle_timeout
            ]
            for sub in doomed:
                self._forget(sub, "expired")
            unread = [
                sub
                for sub in self._ended_unread.values()
                if sub.detached_since is not None and now - sub.detached_since > idle_timeout
            ]
            for sub in unread:
                del self._ended_unread[sub.id]
        return len(doomed) + len(unread)

    def invalidate_all(self) -> None:
        """Re-evaluate every subscription (rules changed: they are not triples)."""
        with self._lock:
            self._seq += 1
            self._recent.append((self._seq, None))
            self._dirty.update(self._subscriptions)
            self._wakeup.notify()

    def close(self) -> None:
        with self._lock:
            self._closed = True
            for sub in list(self._subscriptions.values()):
                self._forget(sub, "closed")
            self._wakeup.notify()
        self.kb.remove_listener(self._on_change)
        with contextlib.suppress(ValueError):
            self.engine.database.listeners.remove(self._on_predicate_change)
        self._thread.join(timeout=5)

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Wait until no subscription is waiting for re-evaluation (for tests and
        benchmarks); False on timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if not self._dirty and not self._busy:
                    return True
            time.sleep(0.002)
        return False

    # --------------------------------------------------------- the listener

    def _on_change(self, summary: ChangeSummary) -> None:
        """Runs under the knowledge base's write lock: find, do not evaluate."""
        with self._lock:
            if not self._subscriptions and not self._evaluating:
                return  # nobody can be affected, nor is anyone evaluating a goal
            self._seq += 1
            in_flight = self._busy or self._evaluating
            if summary.schema:
                self._recent.append((self._seq, None))
            else:
                self._recent.append(
                    (self._seq, (summary.additions, summary.removals) if in_flight else _NONE)
                )
            before = len(self._dirty)
            if summary.schema:
                self._dirty.update(self._subscriptions)
            else:
                dirty = self._dirty
                dirty.update(self._any)
                self._mark(summary.additions, dirty)
                self._mark(summary.removals, dirty)
            if len(self._dirty) != before:
                self._wakeup.notify()

    def _mark(self, triples: tuple[Triple, ...], dirty: set[str]) -> None:
        """Add to ``dirty`` every subscription a read of which one of ``triples`` matches
        (the caller holds the lock): the keys of :func:`change_keys`, looked up only for
        the kinds of key the index holds, a ``("p", p)`` or ``("s", s)`` key once per
        predicate or subject of the batch."""
        index = self._index
        if not index:
            return
        get = index.get
        kinds = self._kinds
        for kind, position in (("p", 1), ("s", 0)):
            if kinds[kind]:
                for node in {t[position] for t in triples}:
                    hit = get((kind, node))
                    if hit:
                        dirty.update(hit)
        po = self._po_predicates
        by_sp, by_o = kinds["sp"], kinds["o"]
        if not (po or by_sp or by_o):
            return
        for s, p, o in triples:
            if by_sp:
                hit = get(("sp", s, p))
                if hit:
                    dirty.update(hit)
            if p in po:
                hit = get(("po", p, o))
                if hit:
                    dirty.update(hit)
            if by_o:
                hit = get(("o", o))
                if hit:
                    dirty.update(hit)

    def _on_predicate_change(self, predicate: tuple[str, int]) -> None:
        """Runs under the clause database's lock after ``assertz``/``retract``/... of
        ``predicate``: mark the subscriptions whose goal called it."""
        key = predicate_key(predicate)
        with self._lock:
            if not self._subscriptions and not self._evaluating:
                return
            self._seq += 1
            self._recent.append((self._seq, frozenset((key,))))
            before = len(self._dirty)
            self._dirty.update(self._any)
            hit = self._index.get(key)
            if hit:
                self._dirty.update(hit)
            if len(self._dirty) != before:
                self._wakeup.notify()

    def _changed_since(self, seq: int, keys: frozenset[Key]) -> bool:
        """Whether a batch applied after ``seq`` meets ``keys`` (the caller holds the
        lock)."""
        if self._seq == seq:
            return False
        recent = self._recent
        if not recent or recent[0][0] > seq + 1:
            return True  # forgotten: assume the worst
        for number, changed in reversed(recent):
            if number <= seq:
                break
            if changed is None or ANY in keys:
                return True
            if isinstance(changed, frozenset):
                if not changed.isdisjoint(keys):
                    return True
            elif meets(keys, itertools.chain(*changed)):
                return True
        return False

    # ------------------------------------------------------- the dispatcher

    def _run(self) -> None:
        while True:
            with self._lock:
                while not self._dirty and not self._closed:
                    self._wakeup.wait()
                if self._closed:
                    return
                batch = sorted(self._dirty)
                self._dirty.clear()
                self._busy = True
            try:
                # Subscriptions to the same goal (many clients asking "tell me about
                # apples") share one evaluation.
                by_goal: dict[str, list[Subscription]] = {}
                for sid in batch:
                    sub = self._subscriptions.get(sid)
                    if sub is not None and sub.ended is None:
                        by_goal.setdefault(sub.query, []).append(sub)
                for goal, subs in by_goal.items():
                    self._refresh(goal, subs)
            except Exception:  # never let the dispatcher die
                log.exception("live subscription dispatcher failed")
            finally:
                with self._lock:
                    self._busy = False

    def _refresh(self, goal: str, subs: list[Subscription]) -> None:
        """Evaluate ``goal`` once and bring each of its dirty subscriptions up to date."""
        seq = self._seq
        try:
            solutions, keys = self._evaluate(goal)
        except ArtprofError as exc:
            for sub in subs:
                with self._lock:
                    if sub.ended is None:
                        self._forget(sub, "error")
                with sub.lock:
                    sub.outbox.put(
                        {
                            "subscription": sub.id,
                            "ended": True,
                            "error": exc.code,
                            "message": exc.message,
                        }
                    )
                    wake = sub.wake
                wake()
            return
        for sub in subs:
            self._update(sub, seq, solutions, keys)

    def _update(
        self,
        sub: Subscription,
        seq: int,
        solutions: dict[str, EncodedSolution],
        keys: frozenset[Key],
    ) -> None:
        with self._lock:
            if sub.ended is not None:
                return
            self._set_keys(sub, keys)
            if self._changed_since(seq, keys):
                self._dirty.add(sub.id)
        event = self._event_for(sub, solutions)
        if event is None:
            with sub.lock:
                sub.solutions = solutions
            return
        if sub.once:
            event["ended"] = True
            with self._lock:
                if sub.ended is None:
                    self._forget(sub, "once")
        with sub.lock:
            sub.solutions = solutions
            sub.outbox.put(event)
            wake = sub.wake
        wake()

    def _event_for(self, sub: Subscription, solutions: dict[str, EncodedSolution]) -> Event | None:
        old = sub.solutions
        if sub.on == "change":
            added = [s for k, s in solutions.items() if k not in old]
            removed = [s for k, s in old.items() if k not in solutions]
            if not added and not removed:
                return None
            return {"subscription": sub.id, "added": added, "removed": removed}
        was, now = bool(old), bool(solutions)
        if was == now or (sub.on == "true" and not now) or (sub.on == "false" and now):
            return None
        return {"subscription": sub.id, "holds": now}

    def _evaluate(self, query: str) -> tuple[dict[str, EncodedSolution], frozenset[Key]]:
        """Every solution of the goal (distinct, by their JSON encoding) and the keys of
        the reads that found them."""
        found: dict[str, EncodedSolution] = {}
        # Read-only by construction: a goal that writes would trigger itself forever
        # (every write path demands the write role; Forbidden ends the subscription).
        with (
            acting_as(Role.READ),
            self.kb.recording_reads() as patterns,
            self.engine.database.recording_calls() as calls,
            self.engine.query(query, time_limit=self.time_limit) as q,
        ):
            for solution in q:
                encoded = encode_solution(solution)
                found.setdefault(_canonical(encoded), encoded)
                if len(found) > self.max_solutions:
                    raise ResourceLimitExceeded(
                        f"the goal has more than {self.max_solutions} solutions; "
                        "a subscription keeps them all, so narrow it",
                        limit=self.max_solutions,
                    )
        self.evaluations += 1
        return found, read_keys(patterns) | {predicate_key(key) for key in calls}

    # -------------------------------------------------------------- helpers

    def _set_keys(self, sub: Subscription, keys: frozenset[Key]) -> None:
        """Re-index a subscription under its new keys (the caller holds the lock)."""
        old = sub.keys
        if old == keys:
            return
        index = self._index
        for key in old - keys:
            members = index.get(key)
            if members is not None:
                members.discard(sub.id)
                if not members:
                    del index[key]
                    self._count_key(key, -1)
        for key in keys - old:
            members = index.get(key)
            if members is None:
                index[key] = {sub.id}
                self._count_key(key, +1)
            else:
                members.add(sub.id)
        if ANY in keys:
            self._any.add(sub.id)
        else:
            self._any.discard(sub.id)
        sub.keys = keys

    def _count_key(self, key: Key, step: int) -> None:
        """Keep :attr:`_po_predicates` and :attr:`_kinds` in step with the index's keys."""
        kind = key[0]
        if kind == "po":
            count = self._po_predicates.get(key[1], 0) + step
            if count:
                self._po_predicates[key[1]] = count
            else:
                del self._po_predicates[key[1]]
        elif kind in self._kinds:
            self._kinds[kind] += step

    def _forget(self, sub: Subscription, reason: str) -> None:
        """Drop a subscription from every index (the caller holds the lock)."""
        sub.ended = reason
        self._subscriptions.pop(sub.id, None)
        if sub.owner is None and reason in _SELF_ENDS and sub.detached_since is not None:
            self._ended_unread[sub.id] = sub
        self._set_keys(sub, frozenset())
        self._any.discard(sub.id)
        self._dirty.discard(sub.id)
        if sub.owner is not None:
            owned = self._by_owner.get(sub.owner)
            if owned is not None:
                owned.discard(sub.id)
                if not owned:
                    del self._by_owner[sub.owner]

    def subscriptions(self, owner: str | None = None) -> list[Subscription]:
        """The open subscriptions (of one connection)."""
        with self._lock:
            if owner is None:
                return list(self._subscriptions.values())
            return [self._subscriptions[s] for s in self._by_owner.get(owner, ())]
