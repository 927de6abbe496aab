"""The console's live perception: a WebSocket that pushes the latest detections.

``/detections/stream`` is an *ingest* socket (a robot sends messages, gets replies);
a viewer needs the opposite direction. :class:`DetectionFeed` listens to the knowledge
base (``KnowledgeBase.add_listener``: after every applied write, whoever wrote it — a
POST, the ingest socket, a plan report) and tells each connected viewer, at most every
:data:`MIN_INTERVAL` seconds, the latest sighting of every object when it changed.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from rdflib import Literal
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role

# The ingest socket's token check (header or ``?token=``, which browsers need) and code.
from artprof_server.api.routes.perception import WS_UNAUTHORIZED, websocket_refusal
from artprof_server.kb import ChangeSummary, KnowledgeBase
from artprof_server.kb.knowledge_base import RDF_TYPE
from artprof_server.perception import vocabulary as v

MIN_INTERVAL = 0.1
"""Seconds between two pushes: a robot streaming at 30 Hz does not flood a browser."""
MAX_OBJECTS = 500
"""Objects per push (newest first); a console shows a page, not a database."""


def _number(kb: KnowledgeBase, subject: Any, predicate: Any) -> float | None:
    value = kb.value(subject, predicate)
    if not isinstance(value, Literal):
        return None
    try:
        number = float(value.toPython())
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def latest_detections(kb: KnowledgeBase, limit: int = MAX_OBJECTS) -> list[dict[str, Any]]:
    """Every perceived object's latest sighting, newest first (a read-only snapshot)."""
    rows: list[dict[str, Any]] = []
    for obj, _, perception in kb.triples(None, v.LATEST_DETECTION, None):
        label = kb.value(obj, v.DETECTED_LABEL)
        rows.append(
            {
                "object": str(obj),
                "classes": [str(c) for c in kb.objects(obj, RDF_TYPE)],
                "label": None if label is None else str(label),
                "perception": str(perception),
                "timestamp": _number(kb, perception, v.TIMESTAMP),
                "score": _number(kb, perception, v.DETECTION_SCORE),
                "position": [
                    _number(kb, perception, p) for p in (v.POSITION_X, v.POSITION_Y, v.POSITION_Z)
                ],
                "size": [_number(kb, obj, p) for p in v.SIZE_PREDICATES],
            }
        )
    rows.sort(key=lambda row: (-(row["timestamp"] or 0.0), row["object"]))
    return rows[:limit]


@dataclass
class DetectionFeed:
    """Fans knowledge-base changes out to the connected viewers' queues."""

    kb: KnowledgeBase
    _viewers: set[asyncio.Event] = field(default_factory=set)
    _loop: asyncio.AbstractEventLoop | None = None

    def __post_init__(self) -> None:
        self.kb.add_listener(self._changed)

    def _changed(self, _summary: ChangeSummary) -> None:
        # Called under the write lock, on whatever thread wrote: only hand over a signal.
        loop = self._loop
        if loop is None or not self._viewers:
            return
        for event in list(self._viewers):
            with contextlib.suppress(RuntimeError):  # the loop closed at shutdown
                loop.call_soon_threadsafe(event.set)

    async def serve(self, websocket: WebSocket) -> None:
        await websocket.accept()
        self._loop = asyncio.get_running_loop()
        changed = asyncio.Event()
        self._viewers.add(changed)
        last_sent: str | None = None
        receiver = asyncio.create_task(websocket.receive_text())
        try:
            while True:
                changed.clear()
                rows = await run_in_threadpool(latest_detections, self.kb)
                text = json.dumps({"objects": rows})
                if text != last_sent:
                    await websocket.send_text(text)
                    last_sent = text
                waiter = asyncio.create_task(changed.wait())
                done, _ = await asyncio.wait(
                    {waiter, receiver}, return_when=asyncio.FIRST_COMPLETED
                )
                if receiver in done:  # the viewer went away (or sent something: ignored)
                    waiter.cancel()
                    receiver.result()
                    receiver = asyncio.create_task(websocket.receive_text())
                    continue
                await asyncio.sleep(MIN_INTERVAL)
        except (WebSocketDisconnect, RuntimeError):
            return
        finally:
            self._viewers.discard(changed)
            receiver.cancel()


def install_detection_feed(app: FastAPI, path: str) -> None:
    feed = DetectionFeed(app.state.services.kb)

    @app.websocket(path)
    async def detection_feed(websocket: WebSocket) -> None:
        refusal = websocket_refusal(websocket, Role.READ, "watching detections")
        if refusal is not None:
            # Accepted first: a browser sees the close code (and asks for a token) only
            # on an open socket; a refused handshake is an anonymous error to it.
            await websocket.accept()
            await websocket.close(code=WS_UNAUTHORIZED, reason=refusal)
            return
        await feed.serve(websocket)
