"""EventHub: events on change and on truth, incremental re-evaluation, bounds."""

from __future__ import annotations

import threading

import pytest
from rdflib import RDF, XSD, Literal, URIRef

from artprof_server.errors import QuerySyntaxError, ResourceLimitExceeded, UnknownPredicate
from artprof_server.events import Event, EventHub, Subscription
from artprof_server.kb import KnowledgeBase
from artprof_server.namespaces import ARTPROF as A

APPLES = "rdfs_individual_of(X, artprof:'Apple')"


def ind(name: str) -> URIRef:
    return URIRef(f"http://x/{name}")


def double(value: float) -> dict[str, object]:
    """An xsd:double literal as POST /query encodes it."""
    return {"term": ["literal", {"term": ["type", str(XSD.double), value]}]}


def events(hub: EventHub, sub: Subscription) -> list[Event]:
    assert hub.wait_idle(), "the dispatcher did not settle"
    return sub.drain()


def test_initial_solutions_and_an_added_then_removed_solution(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    sub = hub.subscribe(APPLES)
    assert list(sub.solutions.values()) == [{"X": "http://x/a1"}]
    assert events(hub, sub) == []
    kb.add([(ind("a2"), RDF.type, A.Apple)])
    assert events(hub, sub) == [
        {"subscription": sub.id, "added": [{"X": "http://x/a2"}], "removed": []}
    ]
    kb.remove([(ind("a1"), RDF.type, A.Apple)])
    assert events(hub, sub) == [
        {"subscription": sub.id, "added": [], "removed": [{"X": "http://x/a1"}]}
    ]


def test_a_cup_does_not_re_evaluate_an_apple_subscription(hub: EventHub, kb: KnowledgeBase) -> None:
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    sub = hub.subscribe(f"{APPLES}, rdf(X, artprof:positionX, literal(type(_, P)))")
    hub.wait_idle()
    before = hub.evaluations
    for n in range(20):
        kb.add([(ind(f"c{n}"), RDF.type, A.Cup), (ind(f"c{n}"), A.positionX, Literal(n))])
    assert events(hub, sub) == []
    assert hub.evaluations == before
    # the apple's own pose is read by the goal: that write re-evaluates it
    kb.add([(ind("a1"), A.positionX, Literal(1.5))])
    assert events(hub, sub) == [
        {
            "subscription": sub.id,
            "added": [{"X": "http://x/a1", "P": 1.5}],
            "removed": [],
        }
    ]
    assert hub.evaluations == before + 1


def test_a_write_that_leaves_the_solutions_alone_sends_nothing(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    sub = hub.subscribe(APPLES)
    kb.add([(ind("a1"), A.positionX, Literal(1.0))])  # read by nothing: not even evaluated
    kb.add([(ind("a1"), RDF.type, A.Apple)])  # already there: no change at all
    assert events(hub, sub) == []


def test_true_false_and_toggle_send_holds_on_transitions(hub: EventHub, kb: KnowledgeBase) -> None:
    subs = {on: hub.subscribe(APPLES, on=on) for on in ("true", "false", "toggle")}
    assert all(not s.holds for s in subs.values())
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    kb.add([(ind("a2"), RDF.type, A.Apple)])  # still true: no transition
    hub.wait_idle()
    got = {on: s.drain() for on, s in subs.items()}
    assert got == {
        "true": [{"subscription": subs["true"].id, "holds": True}],
        "false": [],
        "toggle": [{"subscription": subs["toggle"].id, "holds": True}],
    }
    kb.remove([(ind("a1"), RDF.type, A.Apple), (ind("a2"), RDF.type, A.Apple)])
    hub.wait_idle()
    got = {on: s.drain() for on, s in subs.items()}
    assert got == {
        "true": [],
        "false": [{"subscription": subs["false"].id, "holds": False}],
        "toggle": [{"subscription": subs["toggle"].id, "holds": False}],
    }


def test_once_fires_exactly_once_and_ends(hub: EventHub, kb: KnowledgeBase) -> None:
    sub = hub.subscribe(APPLES, on="true", once=True)
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    assert events(hub, sub) == [{"subscription": sub.id, "holds": True, "ended": True}]
    assert sub.ended == "once"
    assert len(hub) == 0
    kb.remove([(ind("a1"), RDF.type, A.Apple)])
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    assert events(hub, sub) == []


def test_a_slow_consumer_is_told_it_lost_events_and_gets_the_current_state(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    sub = hub.subscribe(APPLES)  # the hub's queue holds 4 events
    for n in range(10):
        kb.add([(ind(f"a{n}"), RDF.type, A.Apple)])
        hub.wait_idle()
    got = sub.drain()
    assert len(got) == 1
    assert got[0]["lost"] is True and got[0]["holds"] is True
    assert sorted(s["X"] for s in got[0]["solutions"]) == sorted(
        f"http://x/a{n}" for n in range(10)
    )
    kb.add([(ind("b"), RDF.type, A.Apple)])  # after the loss, events flow again
    assert events(hub, sub) == [
        {"subscription": sub.id, "added": [{"X": "http://x/b"}], "removed": []}
    ]


def test_bounds_per_owner_and_in_total(hub: EventHub) -> None:
    for _ in range(5):
        hub.subscribe(APPLES, owner="c1")
    with pytest.raises(ResourceLimitExceeded, match="this connection has 5"):
        hub.subscribe(APPLES, owner="c1")
    for n in range(45):
        hub.subscribe(APPLES, owner=f"o{n}")
    with pytest.raises(ResourceLimitExceeded, match="the server has 50"):
        hub.subscribe(APPLES)
    assert hub.close_owner("c1") == 5
    assert len(hub) == 45


def test_bad_goals_are_refused_at_once(hub: EventHub) -> None:
    with pytest.raises(QuerySyntaxError):
        hub.subscribe("rdf(X,")
    with pytest.raises(UnknownPredicate):
        hub.subscribe("no_such_thing(X)")
    assert len(hub) == 0


def test_an_error_while_re_evaluating_ends_the_subscription_with_an_error_event(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    sub = hub.subscribe("rdf(artprof:k, artprof:positionX, literal(V)) -> X is V + 1 ; X = none")
    kb.add([(A.k, A.positionX, Literal("text"))])
    got = events(hub, sub)
    assert len(got) == 1 and got[0]["ended"] is True and got[0]["error"] == "type_error"
    assert sub.ended == "error" and len(hub) == 0


def test_unsubscribe_and_unknown_ids(hub: EventHub, kb: KnowledgeBase) -> None:
    sub = hub.subscribe(APPLES)
    hub.unsubscribe(sub.id)
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    assert events(hub, sub) == []
    with pytest.raises(Exception, match="no subscription"):
        hub.unsubscribe(sub.id)


def test_a_schema_write_and_a_rule_change_re_evaluate(hub: EventHub, kb: KnowledgeBase) -> None:
    kb.add([(ind("p1"), RDF.type, A.Pear)])
    sub = hub.subscribe(APPLES)
    from rdflib import RDFS

    kb.add([(A.Pear, RDFS.subClassOf, A.Apple)], graph="tbox")  # pears are apples now
    assert events(hub, sub) == [
        {"subscription": sub.id, "added": [{"X": "http://x/p1"}], "removed": []}
    ]
    before = hub.evaluations
    hub.invalidate_all()
    assert events(hub, sub) == [] and hub.evaluations == before + 1


def test_the_last_state_matches_the_knowledge_after_concurrent_writes(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    """Writers racing the dispatcher: once writes stop, the solutions the subscriber
    has been told (initial + added - removed) are exactly the current ones."""
    hub.queue_size = 10_000
    sub = hub.subscribe(f"{APPLES}, rdf(X, artprof:positionX, literal(type(_, P))), P > 5")

    def writer(w: int) -> None:
        for n in range(200):
            node = ind(f"w{w}-{n % 7}")
            kb.add([(node, RDF.type, A.Apple)])
            kb.remove(kb.triples(node, A.positionX, None))
            kb.add([(node, A.positionX, Literal(n % 11))])

    threads = [threading.Thread(target=writer, args=(w,)) for w in range(3)]
    for t in threads:
        t.start()
    seen = {tuple(sorted(s.items())) for s in sub.solutions.values()}
    while any(t.is_alive() for t in threads):
        for event in sub.drain():
            seen |= {tuple(sorted(s.items())) for s in event["added"]}
            seen -= {tuple(sorted(s.items())) for s in event["removed"]}
    for t in threads:
        t.join()
    for event in events(hub, sub):
        seen |= {tuple(sorted(s.items())) for s in event["added"]}
        seen -= {tuple(sorted(s.items())) for s in event["removed"]}
    truth = {
        (("P", int(p)), ("X", str(x)))
        for x in kb.individuals_of(A.Apple)
        for p in kb.objects(x, A.positionX)
        if int(p) > 5
    }
    assert seen == truth


def test_reads_keyed_by_an_object_are_woken_by_exactly_that_object(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    """("o", literal) and ("po", p, o) keys: the listener looks a changed triple's object
    up only when the index holds such keys (for that predicate) — and then finds it."""
    kb.mark_volatile([A.detectedLabel, A.trackingId])  # observed: no schema writes
    pears = hub.subscribe("rdf(X, _, literal(pear))")  # ("o", "pear") keys
    cups = hub.subscribe("rdfs_individual_of(X, artprof:'Cup')")  # ("po", rdf:type, Cup)
    assert hub._kinds["o"] > 0 and RDF.type in hub._po_predicates
    hub.wait_idle()
    before = hub.evaluations
    kb.add([(ind("c1"), A.detectedLabel, Literal("cup")), (ind("a1"), RDF.type, A.Apple)])
    assert events(hub, pears) == [] and events(hub, cups) == []
    assert hub.evaluations == before
    kb.add([(ind("p1"), A.trackingId, Literal("pear")), (ind("c1"), RDF.type, A.Cup)])
    assert events(hub, pears) == [
        {"subscription": pears.id, "added": [{"X": "http://x/p1"}], "removed": []}
    ]
    assert events(hub, cups) == [
        {"subscription": cups.id, "added": [{"X": "http://x/c1"}], "removed": []}
    ]
    assert hub.evaluations == before + 2
    hub.unsubscribe(pears.id)
    hub.unsubscribe(cups.id)
    assert hub._po_predicates == {} and hub._kinds["o"] == 0  # the counts follow the index


def test_meets_is_change_keys_meeting_the_read_keys() -> None:
    from artprof_server.events.dependencies import ANY, change_keys, meets

    triples = [(ind("a"), A.detectedLabel, Literal("apple")), (ind("b"), RDF.type, A.Cup)]
    for keys in (
        frozenset({("po", A.detectedLabel, Literal("apple"))}),
        frozenset({("o", Literal("pear"))}),
        frozenset({("sp", ind("b"), RDF.type)}),
        frozenset({("s", ind("z"))}),
        frozenset({ANY}),
    ):
        assert meets(keys, triples) == (ANY in keys or bool(change_keys(triples) & keys))


def test_subscriptions_to_the_same_goal_share_one_evaluation(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    subs = [hub.subscribe(APPLES) for _ in range(4)]
    other = hub.subscribe(f"{APPLES}, X \\== nothing")
    hub.wait_idle()
    before = hub.evaluations
    kb.add([(ind("a1"), RDF.type, A.Apple)])
    for sub in subs:
        assert events(hub, sub) == [
            {"subscription": sub.id, "added": [{"X": "http://x/a1"}], "removed": []}
        ]
    assert events(hub, other)[0]["added"] == [{"X": "http://x/a1"}]
    assert hub.evaluations == before + 2  # one per distinct goal, not one per subscription


def test_reads_keyed_by_subject_predicate_or_both_are_woken_within_a_large_batch(
    hub: EventHub, kb: KnowledgeBase
) -> None:
    """("s", s), ("p", p) and ("sp", s, p) keys: the listener looks each kind up only
    while some subscription holds one (the predicates and subjects of a batch once each),
    and a batch of many triples wakes exactly the subscriptions one of them matches."""
    kb.mark_volatile([A.positionX, A.colour])
    by_subject = hub.subscribe("rdf('http://x/s1', _, X)")
    by_predicate = hub.subscribe("rdf(X, artprof:colour, _)")
    by_both = hub.subscribe("rdf('http://x/s2', artprof:positionX, X)")
    assert all(hub._kinds[kind] > 0 for kind in ("s", "p", "sp"))
    hub.wait_idle()
    before = hub.evaluations
    noise = [(ind(f"n{i}"), A.positionX, Literal(float(i))) for i in range(300)]
    kb.add([*noise, (ind("s2"), A.colour, Literal("red"))])  # colour: by_predicate only
    hub.wait_idle()
    assert hub.evaluations == before + 1
    assert events(hub, by_predicate) == [
        {"subscription": by_predicate.id, "added": [{"X": "http://x/s2"}], "removed": []}
    ]
    kb.add([*(t for t in noise[:50]), (ind("s2"), A.positionX, Literal(2.5))])
    kb.add([(ind("s1"), A.positionX, Literal(1.5)), *noise[50:60]])
    assert events(hub, by_both) == [
        {"subscription": by_both.id, "added": [{"X": double(2.5)}], "removed": []}
    ]
    assert events(hub, by_subject) == [
        {"subscription": by_subject.id, "added": [{"X": double(1.5)}], "removed": []}
    ]
    assert events(hub, by_predicate) == []
    kb.add([(ind(f"m{i}"), A.positionX, Literal(float(i))) for i in range(100)])
    hub.wait_idle()
    assert hub.evaluations == before + 3
    for sub in (by_subject, by_predicate, by_both):
        hub.unsubscribe(sub.id)
    assert hub._kinds == {"sp": 0, "p": 0, "s": 0, "o": 0}
