"""Perception (paper §3): detections into the knowledge base, and detectors on demand.

* :mod:`.messages` — ROS 2 ``vision_msgs/Detection3DArray`` as validated JSON models.
* :mod:`.ingest` — :class:`Perception`: label → class, association, bounded history,
  one atomic knowledge-base write per message.
* :mod:`.services` — the registry of synchronous perception services
  (``comp_object_detect``).
* :mod:`.builtins` — the query built-ins (``register(builtins)``, docs/contracts.md).
"""

from artprof_server.perception.ingest import DetectionOutcome, IngestResult, Perception
from artprof_server.perception.messages import (
    Detection3DArray,
    InvalidDetectionMessage,
    parse_message,
)
from artprof_server.perception.services import PerceptionService, PerceptionServices

__all__ = [
    "Detection3DArray",
    "DetectionOutcome",
    "IngestResult",
    "InvalidDetectionMessage",
    "Perception",
    "PerceptionService",
    "PerceptionServices",
    "parse_message",
]
