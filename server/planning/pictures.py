"""Pictures of executed plan steps, as the robot took them (``PUT /plans/{id}/steps/{n}/picture``).

The bridge renders what its camera saw after each step; keeping the PNG beside the
plan's history lets anyone reading the trace (the web console) see the step, from any
machine, without access to the robot's disk. Pictures live in memory, bounded by total
bytes (``ARTPROF_STEP_PICTURES_BYTES``): the oldest go first, and a picture of a plan
the planner has forgotten is not served.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

from artprof_server.errors import InvalidInput, NotFound
from artprof_server.planning.planner import Planner

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MAX_PICTURE_BYTES = 8 * 1024 * 1024
"""One picture at most (a captioned 1280×600 step picture is ~0.3 MiB)."""


class StepPictures:
    """PNG per (plan, step), evicting the oldest beyond ``max_bytes`` in total."""

    def __init__(self, planner: Planner, max_bytes: int) -> None:
        self.planner = planner
        self.max_bytes = max_bytes
        self._pictures: OrderedDict[tuple[str, int], bytes] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def put(self, plan_id: str, step: int, data: bytes) -> int:
        """Keep ``data`` as the picture of an executed step; returns its size."""
        plan = self.planner.get(plan_id)  # NotFound for an unknown plan
        if not any(entry.step == step for entry in plan.history):
            raise NotFound(
                f"plan {plan_id} has no executed step {step} (report its result first)",
                plan=plan_id,
                step=step,
            )
        if not data.startswith(PNG_SIGNATURE):
            raise InvalidInput("the picture is not a PNG (no PNG signature)", field="body")
        limit = min(MAX_PICTURE_BYTES, self.max_bytes)
        if len(data) > limit:
            raise InvalidInput(
                f"the picture is larger than {limit} bytes", field="body", limit=limit
            )
        key = (plan_id, step)
        with self._lock:
            old = self._pictures.pop(key, None)
            if old is not None:
                self._bytes -= len(old)
            self._pictures[key] = data
            self._bytes += len(data)
            while self._bytes > self.max_bytes:
                _, dropped = self._pictures.popitem(last=False)
                self._bytes -= len(dropped)
        return len(data)

    def get(self, plan_id: str, step: int) -> bytes:
        self.planner.get_plan(plan_id)  # a forgotten plan's pictures are gone with it
        with self._lock:
            found = self._pictures.get((plan_id, step))
        if found is None:
            raise NotFound(
                f"plan {plan_id} has no picture for step {step}", plan=plan_id, step=step
            )
        return found

    @property
    def total_bytes(self) -> int:
        return self._bytes
