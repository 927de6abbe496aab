"""The perception built-ins through real queries, and Fig. 6 against a real HTTP
perception service on 127.0.0.1."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from perception_support import detection, message

from artprof_ontology import DIRECTORY
from artprof_server.errors import PerceptionUnavailable
from artprof_server.kb import KnowledgeBase
from artprof_server.perception import Perception
from artprof_server.perception import builtins as perception_builtins
from artprof_server.query import Engine

OBJ = "http://artprof.org/kb/object/"


class Detector:
    """A perception service: answers GET (or POST) with whatever ``payload`` is now."""

    def __init__(self) -> None:
        self.payload: bytes = json.dumps(message([])).encode()
        self.delay = 0.0
        self.calls = 0
        owner = self

        class Handler(BaseHTTPRequestHandler):
            def _answer(self) -> None:
                owner.calls += 1
                time.sleep(owner.delay)
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(owner.payload)))
                self.end_headers()
                self.wfile.write(owner.payload)

            do_GET = _answer

            def do_POST(self) -> None:
                self.rfile.read(int(self.headers.get("Content-Length", 0)))
                self._answer()

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/detect"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def detector() -> Iterator[Detector]:
    service = Detector()
    yield service
    service.close()


@pytest.fixture
def make_engine(kb: KnowledgeBase) -> Callable[[Perception], Engine]:
    """An engine with the perception built-ins registered with ``perception``."""

    def make(perception: Perception) -> Engine:
        engine = Engine(kb)
        perception_builtins.register(engine.builtins, perception)
        rules = DIRECTORY / "rules" / "perception.pl"
        engine.consult(rules.read_text(encoding="utf-8"), source=rules.name)
        return engine

    return make


@pytest.fixture
def engine(make_engine: Callable[[Perception], Engine], perception: Perception) -> Engine:
    return make_engine(perception)


def solutions(engine: Engine, goal: str) -> list[dict]:
    from artprof_server.query import encode_solution

    query = engine.query(goal)
    try:
        return [encode_solution(s) for s in query]
    finally:
        close = getattr(query, "close", None)
        if close is not None:
            close()


def test_fig6_comp_object_detect_yields_the_fruit(engine, perception, detector) -> None:
    detector.payload = json.dumps(
        message([detection("apple", 0.3), detection("banana", 0.6), detection("plate", 0.9)])
    ).encode()
    perception.services.register("camera", detector.url)
    found = solutions(engine, "comp_object_detect(artprof:'Fruit', X)")
    assert sorted(s["X"] for s in found) == [OBJ + "Apple_1", OBJ + "Banana_1"]
    # the plate was perceived too, just not asked for; POST works as well
    perception.services.register("camera", detector.url, method="POST")
    found = solutions(engine, "comp_object_detect(artprof:'Tableware', X)")
    assert [s["X"] for s in found] == [OBJ + "Plate_1"]
    found = solutions(engine, "comp_object_detect(C, X)")
    assert {s["C"] for s in found} == {
        "http://artprof.org/ontology#" + c for c in ("Apple", "Banana", "Plate")
    }


def test_no_service_unreachable_timeout_or_bad_payload_is_a_clear_error(
    make_perception, make_engine, detector
) -> None:
    perception = make_perception(perception_timeout=0.5)
    engine = make_engine(perception)
    with pytest.raises(PerceptionUnavailable, match="no perception service"):
        solutions(engine, "comp_object_detect(artprof:'Fruit', X)")
    perception.services.register("gone", "http://127.0.0.1:9/detect")
    with pytest.raises(PerceptionUnavailable, match=r"gone .*unreachable"):
        solutions(engine, "comp_object_detect(artprof:'Fruit', X)")
    perception.services.remove("gone")
    perception.services.register("slow", detector.url)
    detector.delay = 3.0
    start = time.monotonic()
    with pytest.raises(PerceptionUnavailable, match=r"slow .*no answer within 0\.5 s"):
        solutions(engine, "comp_object_detect(artprof:'Fruit', X)")
    # given up at the timeout, not after the detector's answer 3 s later
    assert time.monotonic() - start < 2.5
    detector.delay = 0.0
    detector.payload = b'{"header": {"stamp": {"sec": 1}}, "detections": [{"bbox": 1}]}'
    invalid = r"not a valid Detection3DArray.*detections\.0\.results"
    with pytest.raises(PerceptionUnavailable, match=invalid):
        solutions(engine, "comp_object_detect(artprof:'Fruit', X)")


def test_each_engine_detects_through_the_perception_it_was_given(
    make_perception, make_engine, detector
) -> None:
    """Built-ins are registered with their Perception: two over one knowledge base do not
    find each other (there was a global registry that gave every engine the latest one)."""
    detector.payload = json.dumps(message([detection("apple", 0.3)])).encode()
    with_camera = make_perception()
    with_camera.services.register("camera", detector.url)
    without_camera = make_perception()  # built later: the registry's "latest"
    engine_with, engine_without = make_engine(with_camera), make_engine(without_camera)
    found = solutions(engine_with, "comp_object_detect(artprof:'Fruit', X)")
    assert [s["X"] for s in found] == [OBJ + "Apple_1"]
    with pytest.raises(PerceptionUnavailable, match="no perception service"):
        solutions(engine_without, "comp_object_detect(artprof:'Fruit', X)")
    assert detector.calls == 1


def test_pose_size_class_and_history_queries(engine, perception: Perception) -> None:
    perception.ingest(message([detection("apple", 1.0, 2.0, 3.0, size=(0.1, 0.2, 0.3))], 100))
    perception.ingest(message([detection("apple", 1.01, 2.0, 3.0, size=(0.1, 0.2, 0.3))], 110))
    apple = f"'{OBJ}Apple_1'"
    [pose] = solutions(engine, f"object_pose({apple}, P)")
    assert pose["P"] == {"term": ["pose", 1.01, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]}
    [at] = solutions(engine, f"object_pose_at({apple}, 105, P)")
    assert at["P"]["term"][1] == 1.0
    assert solutions(engine, f"object_pose_at({apple}, 99.5, P)") == []
    assert solutions(engine, f"object_size({apple}, L, W, H)") == [{"L": 0.1, "W": 0.2, "H": 0.3}]
    assert solutions(engine, f"object_class({apple}, C)") == [
        {"C": "http://artprof.org/ontology#Apple"}
    ]
    [latest] = solutions(engine, f"latest_detection({apple}, D)")
    assert solutions(engine, f"rdf('{latest['D']}', artprof:detectionOf, O)") == [
        {"O": OBJ + "Apple_1"}
    ]
