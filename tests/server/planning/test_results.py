"""Plan history as stored with each decision (planning/state.py): the records plans
already hold (written before the typed results) read back, and a record round-trips."""

from __future__ import annotations

from rdflib import URIRef

from artprof_server.namespaces import ARTPROF
from artprof_server.planning import state
from artprof_server.planning.results import ActionSnapshot, StepRecord

# A history entry exactly as the planner stored it before its results were typed.
STORED = {
    "step": 2,
    "action": {
        "iri": "http://artprof.org/kb/plan/abc/Picking_001",
        "name": "Picking_001",
        "type": str(ARTPROF.Picking),
        "objectActedOn": "http://artprof.org/kb/object/Apple_1",
        "toLocation": None,
        "depth": 0,
        "status": "succeeded",
        "reason": "step 2 of TakeAnAppleToPlate",
    },
    "operator": {
        "operator": str(ARTPROF.PickTopAlgorithm),
        "similarity": 0.93,
        "exact": False,
        "serviceName": "pick_top",
        "serviceReq": None,
        "serviceRes": None,
        "serviceSrv": None,
    },
    "reason": "task step",
    "depth": 0,
    "attempt": 1,
    "status": "succeeded",
    "outcome_reason": None,
    "issued_at": 10.5,
    "reported_at": 11.25,
    "facts": 3,
    "detections": 1,
}


def test_a_record_stored_before_the_typed_results_reads_back() -> None:
    record = state.record_from_json(STORED)
    assert isinstance(record, StepRecord)
    assert record.action == ActionSnapshot(
        iri=URIRef("http://artprof.org/kb/plan/abc/Picking_001"),
        name="Picking_001",
        cls=ARTPROF.Picking,
        object_acted_on=URIRef("http://artprof.org/kb/object/Apple_1"),
        to_location=None,
        depth=0,
        status="succeeded",
        reason="step 2 of TakeAnAppleToPlate",
    )
    assert record.operator is not None
    assert record.operator.operator == ARTPROF.PickTopAlgorithm
    assert record.operator.service_name == "pick_top"
    # not stored then: the object class is unknown, the action is the step's
    assert record.operator.object_class is None
    assert record.operator.action == ARTPROF.Picking
    assert (record.step, record.issued_at, record.reported_at) == (2, 10.5, 11.25)


def test_a_record_round_trips_and_keeps_the_stored_names() -> None:
    record = state.record_from_json(STORED)
    written = state.record_to_json(record)
    # the same keys as before, plus the operator's own object class and action
    assert {k: v for k, v in written.items() if k != "operator"} == {
        k: v for k, v in STORED.items() if k != "operator"
    }
    assert written["operator"] == {
        **STORED["operator"],
        "objectActedOn": None,
        "action": str(ARTPROF.Picking),
    }
    assert state.record_from_json(written) == record
    assert state.record_from_json({**STORED, "operator": None}).operator is None
