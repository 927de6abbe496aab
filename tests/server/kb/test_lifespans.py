"""Lifespans: explicit ttl, ontology defaults on properties and classes, renewal, and
expiry as one batch. A settable clock decides what is due (expire_due); one test lets
the real thread expire on real time."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from rdflib import OWL, RDF, RDFS, Literal, URIRef

from artprof_server.kb import ChangeSummary, KnowledgeBase
from artprof_server.kb.lifespans import LIFESPAN, Lifespans
from artprof_server.namespaces import ARTPROF as A


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def kb() -> KnowledgeBase:
    kb = KnowledgeBase()
    kb.add(
        [
            (A.Sighting, RDF.type, OWL.Class),
            (A.Sighting, LIFESPAN, Literal(10.0)),
            (A.Glimpse, RDFS.subClassOf, A.Sighting),
            (A.seenAt, RDF.type, OWL.DatatypeProperty),
            (A.seenAt, LIFESPAN, Literal(5.0)),
        ],
        graph="tbox",
    )
    return kb


@pytest.fixture
def lifespans(kb: KnowledgeBase, clock: Clock) -> Iterator[Lifespans]:
    spans = Lifespans(kb, clock=clock, start=False)  # the test expires, not a thread
    yield spans
    spans.close()


def x(name: str) -> URIRef:
    return URIRef(f"http://x/{name}")


@contextmanager
def disk_full(kb: KnowledgeBase) -> Iterator[None]:
    """The SQLite store's disk is full inside the block: every commit fails (the fault
    injected as the group-commit tests inject it)."""
    engine = kb.store.engine  # type: ignore[attr-defined]

    def full_disk(rows: list[tuple[int, str]]) -> None:
        raise OSError("database or disk is full")

    engine.append_rows = full_disk
    try:
        yield
    finally:
        del engine.append_rows  # the class's own again


def test_an_explicit_lifespan_expires_the_triples_in_one_batch(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    kept = (x("a"), A.colour, Literal("red"))
    brief = [(x("a"), A.size, Literal(1)), (x("b"), A.size, Literal(2))]
    kb.add([kept])
    kb.add(brief, lifespan=3.0)
    batches: list[ChangeSummary] = []
    kb.add_listener(batches.append)
    clock.now += 2.9
    assert lifespans.expire_due() == 0
    clock.now += 0.2
    assert lifespans.expire_due() == 2
    assert [(b.removed, set(b.removals)) for b in batches] == [(2, set(brief))]
    assert kb.contains(*kept) and not any(kb.contains(*t) for t in brief)
    assert len(lifespans) == 0


def test_asserting_again_renews_or_makes_permanent(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    renewed, permanent = (x("a"), A.size, Literal(1)), (x("b"), A.size, Literal(2))
    kb.add([renewed, permanent], lifespan=3.0)
    clock.now += 2.0
    kb.add([renewed], lifespan=3.0)  # already there: nothing changes, the expiry moves
    kb.add([permanent])  # no lifespan now, and no default for A.size
    clock.now += 2.0
    assert lifespans.expire_due() == 0
    clock.now += 1.5
    assert lifespans.expire_due() == 1
    assert not kb.contains(*renewed) and kb.contains(*permanent)


def test_a_lifespan_given_again_after_an_expiry_can_still_be_made_permanent(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    """The hook skips the permanence check while no single triple is scheduled; the
    count it relies on must follow expiries and new lifespans (regression guard)."""
    first, second = (x("a"), A.size, Literal(1)), (x("b"), A.size, Literal(2))
    kb.add([first], lifespan=1.0)
    clock.now += 1.5
    assert lifespans.expire_due() == 1  # nothing scheduled now
    kb.add([first])  # permanent: nothing to check
    kb.add([second], lifespan=3.0)
    kb.add([second])  # asserted again without one: permanent
    clock.now += 5.0
    assert lifespans.expire_due() == 0
    assert kb.contains(*first) and kb.contains(*second)
    assert len(lifespans) == 0


def test_ontology_defaults_for_a_property_and_for_a_class(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    g = x("g1")
    kb.add(
        [
            (g, RDF.type, A.Glimpse),  # a subclass of Sighting: 10 s, all about g
            (g, A.score, Literal(0.9)),
            (x("obj"), A.latest, g),
            (x("obj"), A.seenAt, Literal(3.0)),  # 5 s
            (x("obj"), A.colour, Literal("red")),  # no default: stays
        ]
    )
    clock.now += 5.5
    assert lifespans.expire_due() == 1
    assert kb.objects(x("obj"), A.seenAt) == []
    clock.now += 5.0
    assert lifespans.expire_due() == 3
    assert kb.triples(g, None, None) == [] and kb.triples(None, None, g) == []
    assert kb.objects(x("obj"), A.colour) == [Literal("red")]


def test_a_new_default_in_the_ontology_applies_to_later_writes(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    kb.add([(x("a"), A.temperature, Literal(20))])
    kb.add([(A.temperature, LIFESPAN, Literal(1.0))], graph="tbox")
    kb.add([(x("b"), A.temperature, Literal(21))])
    clock.now += 2
    assert lifespans.expire_due() == 1
    assert kb.objects(x("a"), A.temperature) == [Literal(20)]


def test_the_thread_expires_on_real_time(kb: KnowledgeBase) -> None:
    spans = Lifespans(kb)
    try:
        kb.add([(x("a"), A.size, Literal(1))], lifespan=0.2)
        deadline = time.monotonic() + 10
        while kb.contains(x("a"), A.size, Literal(1)) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not kb.contains(x("a"), A.size, Literal(1))
        assert spans.expired_batches == 1
    finally:
        spans.close()


@pytest.mark.parametrize("snapshot", [True, False])
def test_expiries_survive_a_restart_of_a_durable_store(tmp_path, snapshot: bool) -> None:
    """On the SQLite store the schedule is kept with the batches (and in the snapshot
    when the server closes; from the log rows alone after a crash): after a restart a
    fact whose time passed while the server was down goes at the first expiry round,
    as one batch; a pending one expires on time; one made permanent stays."""
    from artprof_server.kb.sqlite_log import SQLiteStore

    clock = Clock()

    def wall() -> float:
        return clock.now + 1_700_000_000.0  # another origin than the monotonic clock

    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase(SQLiteStore(path))
    spans = Lifespans(kb, clock=clock, wall=wall, start=False)
    soon, later, kept = (
        (x("soon"), A.p, x("o")),
        (x("later"), A.p, x("o")),
        (x("kept"), A.p, x("o")),
    )
    kb.add([soon, kept], lifespan=5.0)
    kb.add([later], lifespan=100.0)
    kb.add([kept])  # asserted again without one: permanent
    spans.close()
    if snapshot:
        kb.store.close()  # a snapshot at close holds the schedule
    else:
        kb.store.engine.close()  # a crash: only the log rows hold it
    clock.now += 10.0  # the server was down for 10 s

    kb = KnowledgeBase(SQLiteStore(path))
    assert kb.store._snapshot_position == (kb.store.position if snapshot else 0)
    spans = Lifespans(kb, clock=clock, wall=wall, start=False)
    assert len(spans) == 2
    removed: list[ChangeSummary] = []
    kb.add_listener(removed.append)
    assert spans.expire_due() == 1
    assert [s.removed for s in removed] == [1] and spans.expired_batches == 1
    assert not kb.contains(*soon) and kb.contains(*later) and kb.contains(*kept)
    clock.now += 80.0
    assert spans.expire_due() == 0
    clock.now += 20.0
    assert spans.expire_due() == 1 and not kb.contains(*later)
    assert kb.contains(*kept) and len(spans) == 0
    spans.close()
    kb.store.close()
    reopened = SQLiteStore(path)
    assert reopened.expiries == {}  # the expiries removed their schedule entries
    reopened.close()


def test_a_fact_a_write_removes_leaves_the_schedule(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    """Regression: the schedule kept every entry until its time, also when a write had
    removed the fact; a history-bounded detection stream under the shipped one-hour
    Perception lifespan held an entry per evicted sighting for an hour."""
    g, brief = x("g1"), (x("a"), A.size, Literal(1))
    kb.add([(g, RDF.type, A.Glimpse), (g, A.score, Literal(0.9)), (x("obj"), A.latest, g)])
    kb.add([brief], lifespan=3.0)
    assert len(lifespans) == 2
    kb.remove([brief])
    assert len(lifespans) == 1
    kb.add([brief])  # back without a lifespan: permanent, as a new assertion is
    kb.remove([(g, RDF.type, A.Glimpse)])  # still mentioned: it keeps its expiry
    assert len(lifespans) == 1
    kb.remove([(g, A.score, Literal(0.9)), (x("obj"), A.latest, g)])  # gone entirely
    assert len(lifespans) == 0
    clock.now += 20.0
    assert lifespans.expire_due() == 0 and kb.contains(*brief)


def test_the_schedule_stays_the_size_of_what_is_scheduled(
    kb: KnowledgeBase, lifespans: Lifespans
) -> None:
    """A stream that keeps the last 10 sightings: the schedule, and the heap behind it,
    hold about those, not every sighting ever made."""
    for i in range(5_000):
        sighting = x(f"s{i}")
        batch = [(sighting, RDF.type, A.Glimpse), (sighting, A.score, Literal(i))]
        kb.add(batch)
        if i >= 10:
            old = x(f"s{i - 10}")
            kb.remove([(old, RDF.type, A.Glimpse), (old, A.score, Literal(i - 10))])
    assert len(lifespans) == 10
    assert len(lifespans._heap) <= 2 * 10 + 1024 + 1


def test_a_removal_taken_back_keeps_its_expiry(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    """An atomic section that raises puts its removals back; their facts expire when
    they would have."""
    g, brief = x("g1"), (x("a"), A.size, Literal(1))
    kb.add([(g, RDF.type, A.Sighting), (g, A.score, Literal(0.9))])  # the class's 10 s
    kb.add([brief], lifespan=3.0)
    with pytest.raises(RuntimeError), kb.atomic():
        kb.remove([(g, RDF.type, A.Sighting), (g, A.score, Literal(0.9)), brief])
        assert len(lifespans) == 0
        kb.add([brief], lifespan=50.0)
        raise RuntimeError("the section fails")
    assert len(lifespans) == 2 and kb.contains(*brief)
    clock.now += 3.5
    assert lifespans.expire_due() == 1 and not kb.contains(*brief)
    clock.now += 7.0
    assert lifespans.expire_due() == 2 and not kb.mentions(g)
    assert len(lifespans) == 0


def test_a_removal_the_store_refuses_keeps_its_expiry(tmp_path) -> None:
    """On a durable store a removal that cannot be committed (a full disk) is taken
    back with its schedule changes, and its fact expires on time; one that is committed
    takes its fact off the stored schedule too."""
    from artprof_server.errors import StoreError
    from artprof_server.kb.sqlite_log import SQLiteStore

    clock = Clock()
    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase(SQLiteStore(path))
    spans = Lifespans(kb, clock=clock, start=False)
    kept, gone = (x("kept"), A.p, x("o")), (x("gone"), A.p, x("o"))
    kb.add([kept, gone], lifespan=5.0)
    kb.remove([gone])
    assert len(spans) == 1
    with disk_full(kb), pytest.raises(StoreError, match="nothing was applied"):
        kb.remove([kept])
    assert kb.contains(*kept) and len(spans) == 1
    clock.now += 4.0
    assert spans.expire_due() == 0
    clock.now += 1.5
    assert spans.expire_due() == 1 and not kb.contains(*kept)
    kb.add([gone], lifespan=100.0)
    kb.remove([gone])  # committed: the stored schedule loses it as well
    spans.close()
    kb.store.close()
    reopened = SQLiteStore(path)
    assert reopened.expiries == {}
    reopened.close()


def test_a_removal_the_journal_refuses_keeps_its_expiry(tmp_path) -> None:
    """The same on the journal store, which commits each batch alone (a full disk)."""
    import resource
    import signal

    from artprof_server.errors import StoreError
    from artprof_server.kb.disk import DiskStore

    clock = Clock()
    kb = KnowledgeBase(DiskStore(tmp_path))
    spans = Lifespans(kb, clock=clock, start=False)
    kept = (x("kept"), A.p, x("o"))
    kb.add([kept], lifespan=5.0)
    size = (tmp_path / "journal.log").stat().st_size
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (size + 10, hard))
    try:
        with pytest.raises(StoreError, match="nothing was applied"):
            kb.remove([kept])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old_handler)
    assert kb.contains(*kept) and len(spans) == 1
    clock.now += 5.5
    assert spans.expire_due() == 1 and not kb.contains(*kept)
    spans.close()
    kb.store.close()


def test_an_expiry_the_store_refuses_is_tried_again(tmp_path) -> None:
    """Regression: an expiry round whose batch the store refused (a full disk) had taken
    its facts off the schedule already; they never expired until a restart. Now they
    stay due and go at the next round."""
    from artprof_server.errors import StoreError
    from artprof_server.kb.sqlite_log import SQLiteStore

    clock = Clock()
    kb = KnowledgeBase(SQLiteStore(tmp_path / "kb.sqlite3"))
    spans = Lifespans(kb, clock=clock, start=False)
    brief = (x("brief"), A.p, x("o"))
    kb.add([brief], lifespan=1.0)
    clock.now += 2.0
    with disk_full(kb), pytest.raises(StoreError, match="disk is full"):
        spans.expire_due()
    assert kb.contains(*brief) and len(spans) == 1
    assert spans.expire_due() == 1 and not kb.contains(*brief) and len(spans) == 0
    spans.close()
    kb.store.close()


@pytest.mark.parametrize("again", [100.0, None], ids=["renewed", "made-permanent"])
def test_a_renewal_the_store_refuses_leaves_the_old_expiry(tmp_path, again: float | None) -> None:
    """A batch that only renews a fact (or makes it permanent) changes nothing but the
    schedule; when its commit fails, the schedule change is taken back too."""
    from artprof_server.errors import StoreError
    from artprof_server.kb.sqlite_log import SQLiteStore

    clock = Clock()
    kb = KnowledgeBase(SQLiteStore(tmp_path / "kb.sqlite3"))
    spans = Lifespans(kb, clock=clock, start=False)
    fact = (x("fact"), A.p, x("o"))
    kb.add([fact], lifespan=5.0)
    with disk_full(kb), pytest.raises(StoreError, match="nothing was applied"):
        kb.add([fact], lifespan=again)
    assert len(spans) == 1
    clock.now += 5.5
    assert spans.expire_due() == 1 and not kb.contains(*fact)
    spans.close()
    kb.store.close()


def _renewed_while_its_expiry_round_waits(
    kb: KnowledgeBase, spans: Lifespans, clock: Clock
) -> None:
    """A fact is due and its expiry round starts while a writer holds the write lock;
    the writer asserts the fact again with a new lifespan (acknowledged), then lets go.
    A round that chooses what is due before it takes the lock has chosen the fact by
    then (its schedule entry is gone: waited for up to half a second); one that chooses
    under the lock is still waiting for it."""
    fact = (x("fact"), A.p, x("o"))
    kb.add([fact], lifespan=1.0)
    clock.now += 2.0
    with kb.lock:
        expiring = threading.Thread(target=spans.expire_due)
        expiring.start()
        deadline = time.monotonic() + 0.5
        while len(spans) and time.monotonic() < deadline:
            time.sleep(0.001)
        kb.add([fact], lifespan=100.0)  # renewed, and acknowledged
    expiring.join(timeout=10)
    assert not expiring.is_alive()


def test_a_fact_renewed_while_its_expiry_round_waits_is_kept(
    kb: KnowledgeBase, lifespans: Lifespans, clock: Clock
) -> None:
    """Regression: the expiry round chose what was due, then took the write lock; a
    renewal that came in between was acknowledged, and then the round removed the fact
    anyway (and with it the new schedule entry). The round now chooses under the lock."""
    fact = (x("fact"), A.p, x("o"))
    _renewed_while_its_expiry_round_waits(kb, lifespans, clock)
    assert kb.contains(*fact) and len(lifespans) == 1
    clock.now += 99.0
    assert lifespans.expire_due() == 0 and kb.contains(*fact)
    clock.now += 2.0
    assert lifespans.expire_due() == 1 and not kb.contains(*fact)


def test_a_fact_renewed_while_its_expiry_round_waits_is_kept_on_a_durable_store(
    tmp_path,
) -> None:
    """The same on a store that groups commits, and the new expiry survives a reopen."""
    from artprof_server.kb.sqlite_log import SQLiteStore

    clock = Clock()
    kb = KnowledgeBase(SQLiteStore(tmp_path / "kb.sqlite3"))
    spans = Lifespans(kb, clock=clock, start=False)
    fact = (x("fact"), A.p, x("o"))
    _renewed_while_its_expiry_round_waits(kb, spans, clock)
    assert kb.contains(*fact) and len(spans) == 1
    spans.close()
    kb.store.close()
    kb = KnowledgeBase(SQLiteStore(tmp_path / "kb.sqlite3"))
    spans = Lifespans(kb, clock=clock, start=False)
    assert kb.contains(*fact) and len(spans) == 1
    spans.close()
    kb.store.close()
