"""Live subscriptions over real sockets: uvicorn on 127.0.0.1, the shipped ontology and
rules, the ``websockets`` client for ``/events`` and httpx for the Server-Sent Events."""

from __future__ import annotations

import json
import socket as pysocket
import statistics
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from live_server import LiveServer
from websockets.exceptions import InvalidStatus
from websockets.sync.client import ClientConnection, connect

from artprof_server.config import Settings

sys.path.insert(0, str(Path(__file__).parents[1] / "perception"))
from perception_support import detection, message

APPLES = "rdfs_individual_of(X, artprof:'Apple')"
A = "http://artprof.org/ontology#"


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    running = LiveServer(Settings(query_time_limit=2.0, event_queue_size=3)).start()
    yield running
    running.stop()


@pytest.fixture(autouse=True)
def empty_abox(server: LiveServer) -> None:
    httpx.delete(f"{server.url}/graphs/abox", timeout=10).raise_for_status()


@pytest.fixture
def http(server: LiveServer) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=10) as client:
        yield client


def ws_url(server: LiveServer, path: str = "/events") -> str:
    return server.url.replace("http://", "ws://") + path


@pytest.fixture
def socket(server: LiveServer) -> Iterator[ClientConnection]:
    with connect(ws_url(server)) as ws:
        yield ws


def ask(ws: ClientConnection, message_: dict[str, Any]) -> dict[str, Any]:
    ws.send(json.dumps(message_))
    return receive(ws)


def receive(ws: ClientConnection, timeout: float = 5.0) -> dict[str, Any]:
    return json.loads(ws.recv(timeout=timeout))


def nothing_arrives(ws: ClientConnection, wait: float = 0.4) -> bool:
    try:
        got = ws.recv(timeout=wait)
    except TimeoutError:
        return True
    pytest.fail(f"unexpected message {got}")


def subscribe(ws: ClientConnection, query: str = APPLES, **options: Any) -> dict[str, Any]:
    reply = ask(ws, {"subscribe": {"query": query, **options}})
    assert "subscribed" in reply, reply
    return reply


def see_apple(http: httpx.Client, x: float = 1.0, stamp: float = 1000.0) -> str:
    r = http.post("/detections", json=message([detection("apple", x)], stamp))
    assert r.status_code == 200, r.text
    return r.json()["objects"][0]["object"]


def test_an_apple_detection_reaches_a_subscriber_within_100_ms(
    socket: ClientConnection, http: httpx.Client
) -> None:
    reply = subscribe(socket)
    assert reply["holds"] is False and reply["solutions"] == []
    delays = []
    seen: list[str] = []
    for n in range(5):
        start = time.perf_counter()
        apple = see_apple(http, x=float(n * 2), stamp=1000.0 + n)  # far apart: new apples
        event = receive(socket)
        delays.append(time.perf_counter() - start)
        assert event == {
            "subscription": reply["subscribed"],
            "added": [{"X": apple}],
            "removed": [],
        }
        seen.append(apple)
    assert len(set(seen)) == 5
    # the median write -> event delay, POST round trip included
    assert statistics.median(delays) < 0.100, delays


def test_removal_and_the_solutions_of_a_richer_goal(
    socket: ClientConnection, http: httpx.Client
) -> None:
    apple = see_apple(http, x=3.0)
    reply = subscribe(socket, f"{APPLES}, object_pose(X, pose(PX, _, _, _, _, _, _))")
    assert reply["solutions"] == [{"X": apple, "PX": 3.0}]
    sid = reply["subscribed"]
    see_apple(http, x=3.02, stamp=1001.0)  # the same apple, moved a little
    assert receive(socket) == {
        "subscription": sid,
        "added": [{"X": apple, "PX": 3.02}],
        "removed": [{"X": apple, "PX": 3.0}],
    }
    r = http.request(
        "DELETE",
        "/triples",
        json={"triples": [{"subject": apple, "predicate": "rdf:type", "object": f"{A}Apple"}]},
    )
    assert r.json()["removed"] == 1
    assert receive(socket) == {
        "subscription": sid,
        "added": [],
        "removed": [{"X": apple, "PX": 3.02}],
    }


def test_once_fires_exactly_once(socket: ClientConnection, http: httpx.Client) -> None:
    sid = subscribe(socket, on="true", once=True)["subscribed"]
    see_apple(http)
    assert receive(socket) == {"subscription": sid, "holds": True, "ended": True}
    http.delete("/graphs/abox")
    see_apple(http, stamp=1002.0)
    assert nothing_arrives(socket)
    assert ask(socket, {"unsubscribe": sid})["error"] == "not_found"


def test_true_false_toggle_over_the_socket(socket: ClientConnection, http: httpx.Client) -> None:
    ids = {on: subscribe(socket, on=on)["subscribed"] for on in ("true", "false", "toggle")}
    see_apple(http)
    got = {receive(socket)["subscription"] for _ in range(2)}
    assert got == {ids["true"], ids["toggle"]}
    assert nothing_arrives(socket, 0.2)
    http.delete("/graphs/abox")
    got_events = [receive(socket) for _ in range(2)]
    assert {e["subscription"] for e in got_events} == {ids["false"], ids["toggle"]}
    assert all(e["holds"] is False for e in got_events)


def test_a_cup_does_not_wake_an_apple_subscription(
    server: LiveServer, socket: ClientConnection, http: httpx.Client
) -> None:
    subscribe(socket)
    hub = server.services.events
    assert hub.wait_idle()
    before = hub.evaluations
    for n in range(10):
        r = http.post("/detections", json=message([detection("cup", n * 2.0)], 1000.0 + n))
        assert r.status_code == 200
    assert hub.wait_idle()
    assert hub.evaluations == before
    assert nothing_arrives(socket, 0.2)


def test_a_socket_sends_each_subscription_its_own_events_and_those_woken_together(
    socket: ClientConnection, http: httpx.Client
) -> None:
    """The socket drains the subscriptions that woke, not all it holds: each one's
    events reach it, two woken by one write both arrive, an unaffected one stays quiet."""
    apples = subscribe(socket)["subscribed"]
    cups = subscribe(socket, "rdfs_individual_of(X, artprof:'Cup')")["subscribed"]
    subscribe(socket, "rdfs_individual_of(X, artprof:'Bowl')")
    apple = see_apple(http)
    assert receive(socket) == {"subscription": apples, "added": [{"X": apple}], "removed": []}
    assert nothing_arrives(socket, 0.2)
    r = http.post(
        "/detections",
        json=message([detection("apple", 5.0), detection("cup", 9.0)], 1001.0),
    )
    assert r.status_code == 200, r.text
    seen = {o["label"]: o["object"] for o in r.json()["objects"]}
    events = {e["subscription"]: e for e in (receive(socket), receive(socket))}
    assert events == {
        apples: {"subscription": apples, "added": [{"X": seen["apple"]}], "removed": []},
        cups: {"subscription": cups, "added": [{"X": seen["cup"]}], "removed": []},
    }
    assert nothing_arrives(socket, 0.2)


def test_bad_messages_get_an_error_and_the_socket_stays_open(socket: ClientConnection) -> None:
    bad = ask(socket, {"subscribe": {"query": APPLES, "on": "sometimes"}})
    assert bad["error"] == "validation_error" and "subscribe.on" in bad["message"]
    assert ask(socket, {"hello": 1})["error"] == "validation_error"
    syntax = ask(socket, {"subscribe": {"query": "rdf(X,"}})
    assert syntax["error"] == "syntax_error" and syntax["details"]["line"] == 1
    assert ask(socket, {"unsubscribe": "nope"})["error"] == "not_found"
    sid = subscribe(socket)["subscribed"]
    assert ask(socket, {"unsubscribe": sid}) == {"unsubscribed": sid}


def test_closing_the_socket_ends_its_subscriptions(server: LiveServer) -> None:
    hub = server.services.events
    with connect(ws_url(server)) as ws:
        for _ in range(3):
            subscribe(ws)
        assert len(hub.subscriptions()) >= 3
    deadline = time.monotonic() + 5
    while hub.subscriptions() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert hub.subscriptions() == []


def test_server_sent_events(server: LiveServer, http: httpx.Client) -> None:
    r = http.post("/subscriptions", json={"query": APPLES, "on": "change"})
    assert r.status_code == 201, r.text
    sid = r.json()["subscribed"]
    apple = see_apple(http)  # before the stream is opened: the event waits in the queue
    with http.stream("GET", f"/subscriptions/{sid}/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        assert http.get(f"/subscriptions/{sid}/events").status_code == 409
        lines = stream.iter_lines()
        assert next(lines) == "event: change"
        data = next(lines)
        assert json.loads(data.removeprefix("data: ")) == {
            "subscription": sid,
            "added": [{"X": apple}],
            "removed": [],
        }
        assert http.delete(f"/subscriptions/{sid}").json() == {"unsubscribed": sid}
        rest = list(lines)  # the stream ends with the subscription
        assert not any(line.startswith("data:") for line in rest)
    assert http.delete(f"/subscriptions/{sid}").status_code == 404
    assert http.get(f"/subscriptions/{sid}/events").status_code == 404
    bad = http.post("/subscriptions", json={"query": "nope(X)"})
    assert bad.status_code == 400 and bad.json()["error"] == "unknown_predicate"


def test_a_once_event_that_came_before_the_stream_waits_for_it(
    server: LiveServer, http: httpx.Client
) -> None:
    """Regression: a once subscription whose event came before its event stream was
    opened was forgotten with that event, and the stream got 404. Now the stream reads
    the event and ends; the subscription is gone after it."""
    r = http.post("/subscriptions", json={"query": APPLES, "on": "true", "once": True})
    sid = r.json()["subscribed"]
    see_apple(http)
    hub = server.services.events
    deadline = time.monotonic() + 5
    while any(s.id == sid for s in hub.subscriptions()) and time.monotonic() < deadline:
        time.sleep(0.01)  # until its event fired (and ended it), nobody reading
    assert not any(s.id == sid for s in hub.subscriptions()), "the once event never fired"
    with http.stream("GET", f"/subscriptions/{sid}/events") as stream:
        assert stream.status_code == 200
        data = [line for line in stream.iter_lines() if line.startswith("data:")]
    events = [json.loads(line.removeprefix("data: ")) for line in data]
    assert len(events) == 1 and events[0]["subscription"] == sid, events
    assert events[0]["holds"] is True and events[0]["ended"] is True, events
    assert http.get(f"/subscriptions/{sid}/events").status_code == 404  # read: gone


def test_an_ended_subscription_nobody_reads_is_deleted_or_expires(
    server: LiveServer, http: httpx.Client
) -> None:
    """Its unread events are kept for the idle timeout at most, and DELETE drops them."""
    hub = server.services.events
    made = []
    for _ in range(2):
        r = http.post("/subscriptions", json={"query": APPLES, "on": "true", "once": True})
        made.append(r.json()["subscribed"])
    see_apple(http)
    deadline = time.monotonic() + 5
    while any(s.id in made for s in hub.subscriptions()) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert http.delete(f"/subscriptions/{made[0]}").json() == {"unsubscribed": made[0]}
    assert http.get(f"/subscriptions/{made[0]}/events").status_code == 404
    assert hub.expire_detached(0.0) >= 1
    assert http.get(f"/subscriptions/{made[1]}/events").status_code == 404


def test_a_slow_consumer_is_told_it_lost_events_and_gets_the_current_state(
    http: httpx.Client,
) -> None:
    """The server's queue holds 3 events; 8 changes while nobody reads overflow it. The
    lost event carries the solutions the hub had evaluated when the stream drained; a
    write acknowledged but not yet evaluated then (a loaded machine) follows as a change
    event: nothing is missed."""
    sid = http.post("/subscriptions", json={"query": APPLES}).json()["subscribed"]
    apples = [see_apple(http, x=n * 2.0, stamp=1000.0 + n) for n in range(8)]
    with http.stream("GET", f"/subscriptions/{sid}/events") as stream:
        lines = stream.iter_lines()
        assert next(lines) == "event: lost"
        lost = json.loads(next(lines).removeprefix("data: "))
        assert lost["lost"] is True and lost["holds"] is True
        known = {s["X"] for s in lost["solutions"]}
        assert known <= set(apples) and len(known) >= 4  # past the overflow, at least
        newest = see_apple(http, x=50.0, stamp=1100.0)  # events flow again after it
        while newest not in known:
            assert next(lines) == ""
            assert next(lines) == "event: change"
            change = json.loads(next(lines).removeprefix("data: "))
            assert change["removed"] == [] and change["added"]
            known |= {s["X"] for s in change["added"]}
        assert known == {*apples, newest}
    http.delete(f"/subscriptions/{sid}")


def test_a_slow_websocket_reader_is_told_it_lost_events(server: LiveServer) -> None:
    """A socket client that stops reading: TCP fills up, the server's send waits, the
    subscription's queue overflows, and the client finds a lost event once it reads.
    (A small receive buffer and no compression: Linux would otherwise let loopback
    buffer 32 MB, and repeated text compresses to nothing.)"""
    raw = pysocket.socket()
    raw.setsockopt(pysocket.SOL_SOCKET, pysocket.SO_RCVBUF, 32_768)
    raw.connect(("127.0.0.1", server.port))
    with connect(ws_url(server), sock=raw, max_queue=1, compression=None) as ws:
        sid = subscribe(ws, "rdf(artprof:counter, artprof:positionX, V)")["subscribed"]
        big = "x" * 200_000  # each event carries it twice: buffers fill fast
        with httpx.Client(base_url=server.url, timeout=10) as http:
            for n in range(60):
                value = {"value": f"{big}{n}"}
                http.delete("/graphs/abox")
                http.post(
                    "/triples",
                    json={
                        "triples": [
                            {
                                "subject": "artprof:counter",
                                "predicate": "artprof:positionX",
                                "object": value,
                            }
                        ]
                    },
                )
        assert server.services.events.wait_idle()
        got = []
        while True:
            try:
                got.append(receive(ws, timeout=2.0))
            except TimeoutError:
                break
        assert any(event.get("lost") for event in got), [list(e) for e in got]
        final = got[-1]
        last = final["solutions"] if final.get("lost") else final["added"]
        assert last[0]["V"] == {"term": ["literal", f"{big}59"]}
        assert all(e["subscription"] == sid for e in got)


def test_one_thousand_subscriptions_under_load(server: LiveServer) -> None:
    """1,000 subscriptions on one socket (10 goals about 10 classes, 100 each) while
    detections stream from another thread: every subscription about a class that was
    seen reports it, the others stay silent, and the final states are exact."""
    classes = ["Apple", "Orange", "Banana", "Cup", "Plate"]  # streamed
    classes += ["Bowl", "Watermelon", "Football", "Bottle", "Ball"]  # never seen
    goals = {f"rdfs_individual_of(X, artprof:'{c}'), latest_detection(X, _)": c for c in classes}
    with connect(ws_url(server), max_queue=None) as ws:
        ids: dict[str, list[str]] = {}
        for n in range(1000):
            ws.send(json.dumps({"subscribe": {"query": list(goals)[n % 10]}}))
        for _ in range(1000):
            reply = receive(ws, timeout=30)
            assert "subscribed" in reply, reply
            ids.setdefault(goals[reply["query"]], []).append(reply["subscribed"])
        streamed = [c.lower() for c in classes[:5]]
        posted: list[str] = []

        def stream_detections() -> None:
            with connect(ws_url(server, "/detections/stream")) as feed:
                for n in range(100):
                    label = streamed[n % 5]
                    feed.send(json.dumps(message([detection(label, n * 1.0)], 2000.0 + n)))
                    posted.append(json.loads(feed.recv(timeout=30))["objects"][0]["object"])

        feeder = threading.Thread(target=stream_detections)
        feeder.start()
        state: dict[str, set[str]] = {}
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                event = receive(ws, timeout=3.0)
            except TimeoutError:
                if not feeder.is_alive():
                    break
                continue
            objects = state.setdefault(event["subscription"], set())
            objects |= {s["X"] for s in event.get("added", [])}
            objects -= {s["X"] for s in event.get("removed", [])}
        feeder.join()
    assert {c: len(ids[c]) for c in classes} == dict.fromkeys(classes, 100)
    for cls in classes:
        for sid in ids[cls]:
            expected = 20 if cls.lower() in streamed else 0
            assert len(state.get(sid, ())) == expected, (cls, sid)
    assert len(set(posted)) == 100


def test_the_token_guards_sockets_and_streams(live_server_factory: Any) -> None:
    guarded = live_server_factory(Settings(query_time_limit=1.0, api_token="s3cret"))
    # closed before the handshake completes: uvicorn answers the upgrade with a 403
    with pytest.raises(InvalidStatus) as refused, connect(ws_url(guarded)):
        pass
    assert refused.value.response.status_code == 403
    with pytest.raises(InvalidStatus), connect(ws_url(guarded) + "?token=wrong"):
        pass
    with connect(ws_url(guarded) + "?token=s3cret") as ws:
        assert "subscribed" in ask(ws, {"subscribe": {"query": APPLES}})
    assert httpx.post(f"{guarded.url}/subscriptions", json={"query": APPLES}).status_code == 401
    ok = httpx.post(
        f"{guarded.url}/subscriptions",
        json={"query": APPLES},
        headers={"Authorization": "Bearer s3cret"},
    )
    assert ok.status_code == 201


def test_roles_a_read_token_subscribes_but_its_goal_may_not_write(
    live_server_factory: Any,
) -> None:
    server = live_server_factory(
        Settings(query_time_limit=1.0, tokens={"reader": "read", "other": "read"})
    )
    as_reader = {"Authorization": "Bearer reader"}
    with connect(ws_url(server), additional_headers=as_reader) as ws:
        assert "subscribed" in ask(ws, {"subscribe": {"query": APPLES}})
        writing = ask(ws, {"subscribe": {"query": "rdf_assert(artprof:a, artprof:b, artprof:c)"}})
        assert writing["error"] == "forbidden", writing
    sid = httpx.post(
        f"{server.url}/subscriptions", json={"query": APPLES}, headers=as_reader
    ).json()["subscribed"]
    as_other = {"Authorization": "Bearer other"}
    # another token cannot read or end it
    assert httpx.delete(f"{server.url}/subscriptions/{sid}", headers=as_other).status_code == 404
    gone = httpx.get(f"{server.url}/subscriptions/{sid}/events", headers=as_other)
    assert gone.status_code == 404
    assert httpx.delete(f"{server.url}/subscriptions/{sid}", headers=as_reader).status_code == 200


def test_facts_with_a_ttl_expire_in_one_batch_that_subscribers_see(
    socket: ClientConnection, http: httpx.Client
) -> None:
    sid = subscribe(socket, "rdf(X, artprof:isOpen, literal(type(_, true)))")["subscribed"]
    doors = [
        {"subject": f"artprof:door{n}", "predicate": "artprof:isOpen", "object": {"value": True}}
        for n in range(3)
    ]
    r = http.post("/triples", json={"triples": doors, "ttl": 0.3})
    assert r.status_code == 200 and r.json()["added"] == 3
    added = receive(socket)
    assert len(added["added"]) == 3
    expired = receive(socket, timeout=10)  # one event: the three went in one batch
    assert expired["subscription"] == sid and len(expired["removed"]) == 3
    assert expired["added"] == []
    bad = http.post("/triples", json={"triples": doors, "ttl": 1.0, "graph": "tbox"})
    assert bad.status_code == 400 and "ttl" in bad.json()["message"]
    # a removal has no ttl: the field is not in its schema (TripleRemoval), so 422
    bad = http.request("DELETE", "/triples", json={"triples": doors, "ttl": 1.0})
    assert bad.status_code == 422 and "ttl" in bad.json()["message"]
    assert http.post("/triples", json={"triples": doors, "ttl": -1}).status_code == 422


def test_a_detection_with_a_ttl_is_forgotten_unless_seen_again(
    socket: ClientConnection, http: httpx.Client
) -> None:
    sid = subscribe(socket, on="toggle")["subscribed"]
    body = message([detection("apple", 7.0)], 1000.0)
    r = http.post("/detections", json={**body, "ttl": 0.4})
    assert r.status_code == 200, r.text
    assert receive(socket) == {"subscription": sid, "holds": True}
    assert receive(socket, timeout=10) == {"subscription": sid, "holds": False}
    remaining = http.post("/query", json={"query": "rdfs_individual_of(X, artprof:'Perception')"})
    assert remaining.json()["solutions"] == []


def query(http: httpx.Client, goal: str) -> dict[str, Any]:
    r = http.post("/query", json={"query": goal})
    assert r.status_code == 200, r.text
    return r.json()


def test_assertz_and_retract_in_a_query_notify_the_goals_that_call_the_predicate(
    server: LiveServer, socket: ClientConnection, http: httpx.Client
) -> None:
    """Writes to the clause database made by POST /query goals: a subscription whose goal
    calls the dynamic predicate (directly, or through a rule) hears of them; one whose
    goal does not is not even re-evaluated (the dependency index by predicate)."""
    query(http, "dynamic(noticed/1), dynamic(ignored/1)")
    http.post(
        "/rules",
        params={"source": "live_writes"},
        content=b"worth_a_look(X) :- noticed(X), X \\== dust.",
        headers={"Content-Type": "text/plain"},
    ).raise_for_status()
    direct = subscribe(socket, "noticed(X)")["subscribed"]
    indirect = subscribe(socket, "worth_a_look(X)")["subscribed"]
    unrelated = subscribe(socket, "ignored(X)")["subscribed"]
    hub = server.services.events
    assert hub.wait_idle()

    query(http, "assertz(noticed(apple_1))")
    got = {e["subscription"]: e for e in (receive(socket), receive(socket))}
    assert got[direct] == {"subscription": direct, "added": [{"X": "apple_1"}], "removed": []}
    assert got[indirect] == {"subscription": indirect, "added": [{"X": "apple_1"}], "removed": []}
    assert unrelated not in got

    query(http, "assertz(noticed(dust))")  # the rule filters it out: only the direct one
    assert receive(socket) == {"subscription": direct, "added": [{"X": "dust"}], "removed": []}
    assert nothing_arrives(socket, 0.3)

    assert hub.wait_idle()
    before = hub.evaluations
    # two writes to ignored/1: only its subscription is re-evaluated (once or twice, as
    # the two coalesce or not), and its set ends empty again: no event
    query(http, "assertz(ignored(cup_1)), retract(ignored(cup_1))")
    assert hub.wait_idle()
    assert before < hub.evaluations <= before + 2
    assert nothing_arrives(socket, 0.3)

    query(http, "retract(noticed(apple_1))")
    got = {e["subscription"]: e for e in (receive(socket), receive(socket))}
    assert got[direct] == {"subscription": direct, "added": [], "removed": [{"X": "apple_1"}]}
    assert got[indirect]["removed"] == [{"X": "apple_1"}]
    query(http, "retractall(noticed(_))")
    assert receive(socket) == {"subscription": direct, "added": [], "removed": [{"X": "dust"}]}
    assert nothing_arrives(socket, 0.3)


def test_rdf_assert_and_rdf_retract_in_a_query_notify_subscribers(
    server: LiveServer, socket: ClientConnection, http: httpx.Client
) -> None:
    # artprof:on is an observed property: its writes are no schema change (which would
    # re-evaluate every subscription)
    sid = subscribe(socket, "rdf(X, artprof:on, Y)")["subscribed"]
    cups = subscribe(socket, "rdfs_individual_of(X, artprof:'Cup')")["subscribed"]
    hub = server.services.events
    assert hub.wait_idle()
    before = hub.evaluations
    query(http, "rdf_assert('http://example.org/pie', artprof:on, 'http://example.org/plate')")
    assert receive(socket) == {
        "subscription": sid,
        "added": [{"X": "http://example.org/pie", "Y": "http://example.org/plate"}],
        "removed": [],
    }
    assert hub.wait_idle()
    assert hub.evaluations == before + 1  # the cup subscription was not re-evaluated
    query(http, "rdf_retract('http://example.org/pie', artprof:on, _)")
    assert receive(socket) == {
        "subscription": sid,
        "added": [],
        "removed": [{"X": "http://example.org/pie", "Y": "http://example.org/plate"}],
    }
    assert nothing_arrives(socket, 0.3)
    assert ask(socket, {"unsubscribe": cups})["unsubscribed"] == cups


def test_sparql_update_plans_and_rules_notify_subscribers(
    socket: ClientConnection, http: httpx.Client
) -> None:
    """Every write path counts: a SPARQL Update, a plan's creation (its task instance
    and steps in the plans graph) and a rule change."""
    on = subscribe(socket, "rdf(X, artprof:on, Y)")["subscribed"]
    plans = subscribe(socket, "rdfs_individual_of(T, artprof:'TakeAnAppleToPlate')")["subscribed"]
    update = (
        "PREFIX artprof: <http://artprof.org/ontology#> "
        "INSERT DATA { <http://example.org/cake> artprof:on <http://example.org/tray> }"
    )
    r = http.post("/sparql", content=update, headers={"Content-Type": "application/sparql-update"})
    assert r.status_code in (200, 204), r.text
    assert receive(socket) == {
        "subscription": on,
        "added": [{"X": "http://example.org/cake", "Y": "http://example.org/tray"}],
        "removed": [],
    }
    created = http.post("/plans", json={"task": "artprof:TakeAnAppleToPlate"})
    assert created.status_code == 201, created.text
    event = receive(socket)
    assert event["subscription"] == plans and len(event["added"]) == 1
    rule = http.post(
        "/rules",
        params={"source": "live_rule"},
        content=b"cake_place(Y) :- rdf('http://example.org/cake', artprof:on, Y).",
        headers={"Content-Type": "text/plain"},
    )
    assert rule.status_code == 200, rule.text
    placed = subscribe(socket, "cake_place(Y)")
    assert placed["solutions"] == [{"Y": "http://example.org/tray"}]
    # the same source posted again replaces its clauses: the goal's answer changes
    http.post(
        "/rules",
        params={"source": "live_rule"},
        content=b"cake_place(nowhere).",
        headers={"Content-Type": "text/plain"},
    ).raise_for_status()
    assert receive(socket) == {
        "subscription": placed["subscribed"],
        "added": [{"Y": "nowhere"}],
        "removed": [{"Y": "http://example.org/tray"}],
    }
    http.delete(f"/plans/{created.json()['id']}").raise_for_status()
    assert receive(socket) == {"subscription": plans, "added": [], "removed": event["added"]}


def test_another_replicas_write_reaches_a_subscriber(
    postgres_url: str, live_server_factory: Any
) -> None:
    """Two servers on one PostgreSQL log: a detection posted to one is an event on the
    other's socket."""
    settings = {"store": "postgres", "store_url": postgres_url, "store_poll_interval": 0.2}
    writer = live_server_factory(Settings(**settings, store_replica="a"))
    reader = live_server_factory(Settings(**settings, store_replica="b"))
    with connect(ws_url(reader)) as ws:
        sid = subscribe(ws)["subscribed"]
        r = httpx.post(f"{writer.url}/detections", json=message([detection("apple", 1.0)], 1.0))
        assert r.status_code == 200, r.text
        apple = r.json()["objects"][0]["object"]
        event = receive(ws, timeout=10.0)
        assert event == {"subscription": sid, "added": [{"X": apple}], "removed": []}
