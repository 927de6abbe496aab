"""A bounded mixed load on a real server, and the consistency check after it (issue 10,
item 8): the CI test (tests/e2e/test_load.py) asserts what it finds, the benchmark
(bench/bench_load.py) prints the latencies.

``clients`` threads, each with its own keep-alive HTTP client, loop for ``duration``
seconds over one kind of request after another (reads, writes, detections, plans,
SPARQL, incremental queries), each thread in its own order. Every request's status and
latency is kept by kind; every write the server acknowledged is remembered, so that
:func:`check_consistency` can ask the server afterwards whether it is all there.
"""

from __future__ import annotations

import itertools
import random
import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import httpx

ARTPROF = "http://artprof.org/ontology#"
LOAD_NS = "http://artprof.org/load#"
TASK = "artprof:TakeAnAppleToPlate"
ROBOT = "http://artprof.org/kb/robot/load_robot"

# The scene the plan requests plan in: an apple, a plate and a robot that reaches both.
SCENE_DETECTIONS = {
    "header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "map"},
    "detections": [
        {
            "id": name,
            "results": [{"hypothesis": {"class_id": label, "score": 0.95}}],
            "bbox": {
                "center": {"position": {"x": x, "y": 0.0, "z": 0.8}},
                "size": {"x": 0.08, "y": 0.08, "z": 0.08},
            },
        }
        for name, label, x in (("load-apple", "apple", 0.4), ("load-plate", "plate", 0.6))
    ],
}
SCENE_FACTS = [
    {"subject": ROBOT, "predicate": "rdf:type", "object": "artprof:YouBot"},
    {
        "subject": ROBOT,
        "predicate": "artprof:positionX",
        "object": {"value": 0.0, "datatype": "xsd:double"},
    },
    {
        "subject": ROBOT,
        "predicate": "artprof:positionY",
        "object": {"value": 0.0, "datatype": "xsd:double"},
    },
    {
        "subject": ROBOT,
        "predicate": "artprof:armReach",
        "object": {"value": 2.0, "datatype": "xsd:double"},
    },
]

KINDS = ("query", "graphs", "write", "retract", "detection", "plan", "sparql", "incremental")


@dataclass
class LoadResult:
    """What the clients saw, and what the server acknowledged."""

    latencies: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    statuses: dict[str, dict[int, int]] = field(
        default_factory=lambda: defaultdict(lambda: defaultdict(int))
    )
    # requests answered otherwise than expected: (kind, status or exception, text)
    unexpected: list[tuple[str, str, str]] = field(default_factory=list)
    asserted: set[str] = field(default_factory=set)  # subjects acknowledged present
    retracted: set[str] = field(default_factory=set)  # subjects acknowledged removed
    tracked: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    last_position: dict[str, float] = field(default_factory=dict)
    plans_kept: set[str] = field(default_factory=set)
    plans_deleted: set[str] = field(default_factory=set)
    lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def requests(self) -> int:
        return sum(len(v) for v in self.latencies.values())

    def server_errors(self) -> list[tuple[str, int, int]]:
        return [
            (kind, status, count)
            for kind, counts in self.statuses.items()
            for status, count in counts.items()
            if status >= 500
        ]


class _Client:
    def __init__(self, url: str, number: int, result: LoadResult, headers: dict[str, str]):
        self.http = httpx.Client(base_url=url, timeout=30, headers=headers)
        self.number = number
        self.result = result
        self.counter = itertools.count()
        self.random = random.Random(number)
        self.mine: list[str] = []  # this client's asserted subjects, still present

    def _call(self, kind: str, method: str, path: str, expected: tuple[int, ...], **kw: Any):
        start = time.perf_counter()
        try:
            reply = self.http.request(method, path, **kw)
        except httpx.HTTPError as exc:
            took = time.perf_counter() - start
            with self.result.lock:
                self.result.latencies[kind].append(took)
                self.result.unexpected.append((kind, type(exc).__name__, str(exc)))
            return None
        took = time.perf_counter() - start
        with self.result.lock:
            self.result.latencies[kind].append(took)
            self.result.statuses[kind][reply.status_code] += 1
            if reply.status_code not in expected:
                self.result.unexpected.append((kind, str(reply.status_code), reply.text[:300]))
        return reply if reply.status_code in expected else None

    # --------------------------------------------------------------- the kinds

    def query(self) -> None:
        goal = "rdfs_individual_of(X, artprof:'Fruit')"
        self._call("query", "POST", "/query", (200,), json={"query": goal, "limit": 20})

    def graphs(self) -> None:
        self._call("graphs", "GET", "/graphs", (200,))

    def write(self) -> None:
        subject = f"{LOAD_NS}c{self.number}_{next(self.counter)}"
        triples = [
            {"subject": subject, "predicate": "rdf:type", "object": "artprof:Cup"},
            {
                "subject": subject,
                "predicate": "artprof:length",
                "object": {"value": 0.1, "datatype": "xsd:double"},
            },
        ]
        if self._call("write", "POST", "/triples", (200,), json={"triples": triples}):
            self.mine.append(subject)
            with self.result.lock:
                self.result.asserted.add(subject)

    def retract(self) -> None:
        if not self.mine:
            return self.write()
        subject = self.mine.pop(self.random.randrange(len(self.mine)))
        triples = [
            {"subject": subject, "predicate": "rdf:type", "object": "artprof:Cup"},
            {
                "subject": subject,
                "predicate": "artprof:length",
                "object": {"value": 0.1, "datatype": "xsd:double"},
            },
        ]
        reply = self._call("retract", "DELETE", "/triples", (200,), json={"triples": triples})
        if reply is not None:
            assert reply.json()["removed"] == 2, reply.text
            with self.result.lock:
                self.result.asserted.discard(subject)
                self.result.retracted.add(subject)
        else:
            self.mine.append(subject)

    def detection(self) -> None:
        track = f"load-cup-{self.number}"
        step = next(self.counter)
        x = 10.0 + self.number + (step % 10) * 0.01  # moves a centimetre at a time
        message = {
            "header": {"stamp": {"sec": 100 + step, "nanosec": 0}, "frame_id": "map"},
            "detections": [
                {
                    "id": track,
                    "results": [{"hypothesis": {"class_id": "cup", "score": 0.9}}],
                    "bbox": {
                        "center": {"position": {"x": x, "y": 5.0, "z": 0.8}},
                        "size": {"x": 0.08, "y": 0.08, "z": 0.1},
                    },
                }
            ],
        }
        reply = self._call("detection", "POST", "/detections", (200,), json=message)
        if reply is not None:
            [outcome] = reply.json()["objects"]
            with self.result.lock:
                self.result.tracked[track].add(outcome["object"])
                self.result.last_position[track] = x

    def plan(self) -> None:
        reply = self._call("plan", "POST", "/plans", (201,), json={"task": TASK})
        if reply is None:
            return
        plan_id = reply.json()["id"]
        self._call("plan", "GET", f"/plans/{plan_id}/next", (200,))
        if self.random.random() < 0.5 and self._call("plan", "DELETE", f"/plans/{plan_id}", (200,)):
            with self.result.lock:
                self.result.plans_deleted.add(plan_id)
            return
        with self.result.lock:
            self.result.plans_kept.add(plan_id)

    def sparql(self) -> None:
        query = (
            "PREFIX artprof: <http://artprof.org/ontology#> "
            "SELECT (COUNT(?c) AS ?n) WHERE { ?c a artprof:Cup }"
        )
        self._call(
            "sparql",
            "GET",
            "/sparql",
            (200,),
            params={"query": query},
            headers={"Accept": "application/sparql-results+json"},
        )

    def incremental(self) -> None:
        reply = self._call(
            "incremental",
            "POST",
            "/queries",
            (201,),
            json={"query": "rdfs_subclass_of(X, artprof:'Fruit')"},
        )
        if reply is None:
            return
        query_id = reply.json()["id"]
        self._call("incremental", "POST", f"/queries/{query_id}/next", (200,))
        self._call("incremental", "DELETE", f"/queries/{query_id}", (200,))

    def run(self, deadline: float) -> None:
        order = list(KINDS)
        self.random.shuffle(order)
        try:
            while time.monotonic() < deadline:
                for kind in order:
                    if time.monotonic() >= deadline:
                        break
                    getattr(self, kind)()
        finally:
            self.http.close()


def seed_scene(url: str, headers: dict[str, str] | None = None) -> None:
    """The apple, plate and robot the plan requests need (before the load starts)."""
    with httpx.Client(base_url=url, timeout=30, headers=headers or {}) as http:
        assert http.post("/detections", json=SCENE_DETECTIONS).status_code == 200
        reply = http.post("/triples", json={"triples": SCENE_FACTS})
        assert reply.status_code == 200, reply.text
        reply = http.post("/plans", json={"task": TASK})
        assert reply.status_code == 201, f"the scene does not plan: {reply.text}"
        http.delete(f"/plans/{reply.json()['id']}")


def run_load(
    url: str, *, clients: int = 8, duration: float = 30.0, headers: dict[str, str] | None = None
) -> LoadResult:
    """``clients`` threads of mixed requests against ``url`` for ``duration`` seconds."""
    result = LoadResult()
    workers = [_Client(url, n, result, headers or {}) for n in range(clients)]
    deadline = time.monotonic() + duration
    threads = [threading.Thread(target=w.run, args=(deadline,), daemon=True) for w in workers]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=duration + 120)
    assert not any(t.is_alive() for t in threads), "a load client never finished"
    return result


def check_consistency(
    url: str, result: LoadResult, headers: dict[str, str] | None = None
) -> list[str]:
    """What the server holds against what it acknowledged; one line per discrepancy."""
    problems: list[str] = []
    with httpx.Client(base_url=url, timeout=60, headers=headers or {}) as http:
        reply = http.post(
            "/query",
            json={
                "query": f"findall(S, (rdf(S, rdf:type, artprof:'Cup'), sub_atom(S, 0, _, _, '{LOAD_NS}')), L)"
            },
        )
        assert reply.status_code == 200, reply.text
        present = set(reply.json()["solutions"][0]["L"])
        missing = result.asserted - present
        if missing:
            problems.append(
                f"{len(missing)} acknowledged writes missing, e.g. {sorted(missing)[:3]}"
            )
        resurrected = result.retracted & present
        if resurrected:
            problems.append(f"{len(resurrected)} acknowledged removals present again")
        unknown = present - result.asserted
        if unknown:
            problems.append(f"{len(unknown)} cups present that no acknowledged write made")
        # the same count through SPARQL (its own evaluation of the same store)
        query = (
            "SELECT (COUNT(DISTINCT ?c) AS ?n) WHERE { ?c a <http://artprof.org/ontology#Cup> "
            f'FILTER(STRSTARTS(STR(?c), "{LOAD_NS}")) }}'
        )
        reply = http.get(
            "/sparql",
            params={"query": query},
            headers={"Accept": "application/sparql-results+json"},
        )
        assert reply.status_code == 200, reply.text
        counted = int(reply.json()["results"]["bindings"][0]["n"]["value"])
        if counted != len(result.asserted):
            problems.append(f"SPARQL counts {counted} cups, {len(result.asserted)} acknowledged")
        # one object per tracking id, at the last position acknowledged
        for track, objects in result.tracked.items():
            if len(objects) != 1:
                problems.append(f"tracking id {track} became {len(objects)} objects")
                continue
            [obj] = objects
            goal = (
                f"rdf_has('{obj}', artprof:latestDetection, D), "
                "rdf_has(D, artprof:positionX, literal(type(_, X)))"
            )
            reply = http.post("/query", json={"query": goal})
            solutions = reply.json().get("solutions", []) if reply.status_code == 200 else []
            if len(solutions) != 1 or abs(solutions[0]["X"] - result.last_position[track]) > 1e-9:
                problems.append(
                    f"{track}: latest position {solutions}, last acknowledged {result.last_position[track]}"
                )
        # plans: every kept one listed, every deleted one gone
        listed = {p["id"] for p in http.get("/plans").json()["plans"]}
        if not result.plans_kept <= listed:
            problems.append(f"{len(result.plans_kept - listed)} created plans not listed")
        if result.plans_deleted & listed:
            problems.append(f"{len(result.plans_deleted & listed)} deleted plans still listed")
        for plan_id in list(result.plans_deleted)[:20]:
            if http.get(f"/plans/{plan_id}").status_code != 404:
                problems.append(f"deleted plan {plan_id} still answers")
        # every incremental query was finished
        health = http.get("/health").json()
        if health["open_queries"] != 0:
            problems.append(f"{health['open_queries']} incremental queries left open")
    return problems
