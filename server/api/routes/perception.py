"""Perception over HTTP: detections in (one request or a WebSocket stream), and the
registry of synchronous perception services behind ``comp_object_detect/2``.

Ingest runs in the thread pool: it takes the knowledge base's write lock, and the event
loop must keep serving other requests meanwhile.
"""

from __future__ import annotations

import json
from typing import Any

import orjson
from fastapi import APIRouter, WebSocket, WebSocketDisconnect, status
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role, require
from artprof_server.api.deps import ServicesDep, role
from artprof_server.api.schemas.common import (
    add_component_schemas,
    body_example,
    error_responses,
    model_example,
)
from artprof_server.api.schemas.perception import (
    DetectedObject,
    IngestResponse,
    ServiceIn,
    ServiceList,
    ServiceOut,
    ServiceRemoved,
    StreamAccepted,
    StreamRefused,
)
from artprof_server.errors import ArtprofError
from artprof_server.perception import Detection3DArray, IngestResult, Perception, parse_message
from artprof_server.services import Services

router = APIRouter(tags=["perception"], responses=error_responses(401, 403))
"""The HTTP routes; include with the app's bearer-token dependency like the others."""

stream_router = APIRouter(tags=["perception"])
"""The WebSocket route. It checks the bearer token itself (``Authorization`` header or
``?token=``): FastAPI cannot give a WebSocket route the HTTP ``Request`` that
``check_access`` needs, so include this router without that dependency."""

# WebSocket close code for a refused bearer token (the 4000-4999 range is ours).
WS_UNAUTHORIZED = 4401
# The role the detection stream needs, as POST /detections.
STREAM_ROLE = Role.WRITE


def _response(result: IngestResult) -> IngestResponse:
    return IngestResponse(
        objects=[DetectedObject.model_validate(o.as_dict()) for o in result.objects],
        perceptions=result.perceptions,
    )


def stream_reply(seq: int, result: IngestResult) -> str:
    """The stream's answer to a message that was ingested: ``{"seq", "ok": true}`` and
    what ``POST /detections`` answers (:class:`IngestResponse`, by alias). Built from plain
    dicts and encoded by orjson: the response model's validation, dump and ``json.dumps``
    of 100 objects took ~10 µs per detection, a tenth of the server's time beside the
    ingest (the tests compare both shapes)."""
    body = {
        "seq": seq,
        "ok": True,
        "objects": [o.as_dict() for o in result.objects],
        "perceptions": result.perceptions,
    }
    return orjson.dumps(body).decode()


def document_stream(document: dict[str, Any]) -> None:
    """Put the models of the stream's two replies (``StreamAccepted``, ``StreamRefused``)
    into the OpenAPI document's components, as ``document_events`` does for ``/events``:
    OpenAPI has no WebSocket operations, and the AsyncAPI document takes its schemas
    from these components."""
    add_component_schemas(
        document, [(StreamAccepted, "serialization"), (StreamRefused, "serialization")]
    )


def _perception(services: Services) -> Perception:
    return services.perception


@router.post(
    "/detections",
    operation_id="postDetections",
    response_model=IngestResponse,
    responses=error_responses(400, 422),
    openapi_extra=role(Role.WRITE) | body_example(model_example(Detection3DArray)),
)
async def post_detections(message: Detection3DArray, services: ServicesDep) -> IngestResponse:
    """Ingest one ``vision_msgs/Detection3DArray`` (ROS 2, as JSON): each detection becomes
    a sighting (``artprof:Perception``) of a new or a known object. The message is applied
    whole or not at all; a 422 names the detection index and the field
    (``body.detections.2.bbox.size.x``)."""
    result = await run_in_threadpool(_perception(services).ingest, message)
    return _response(result)


def websocket_refusal(websocket: WebSocket, needed: Role, what: str) -> str | None:
    """The HTTP routes' token check, for a WebSocket (``Authorization: Bearer <token>``
    or, for clients that cannot set headers, ``?token=<token>``): why the caller may not
    do ``what`` (no known token, or a role below ``needed``), or None."""
    header = websocket.headers.get("authorization", "")
    given = header[7:] if header.lower().startswith("bearer ") else ""
    given = given or websocket.query_params.get("token", "")
    try:
        caller = websocket.app.state.services.tokens.authenticate(given or None)
        require(caller, needed, what)
    except ArtprofError as exc:
        return exc.message
    return None


@stream_router.websocket("/detections/stream")
async def detections_stream(websocket: WebSocket) -> None:
    """Each text (or binary) frame is one Detection3DArray JSON, answered by one frame:
    ``{"seq": n, "ok": true, "objects": [...], "perceptions": k}``, or for a bad message
    ``{"seq": n, "ok": false, "error": code, "message": text, "details": {...}}`` — the
    connection stays open. ``seq`` counts the frames received on the connection from 1."""
    refusal = websocket_refusal(websocket, STREAM_ROLE, "streaming detections")
    if refusal is not None:
        await websocket.close(code=WS_UNAUTHORIZED, reason=refusal)
        return
    await websocket.accept()
    perception = _perception(websocket.app.state.services)
    seq = 0
    try:
        while True:
            frame = await websocket.receive()
            if frame["type"] == "websocket.disconnect":
                return
            data = frame.get("text")
            if data is None:
                data = frame.get("bytes") or b""
            seq += 1
            try:
                message = parse_message(data)
                result = await run_in_threadpool(perception.ingest, message)
            except ArtprofError as exc:  # InvalidDetectionMessage included
                failure = {
                    "seq": seq,
                    "ok": False,
                    "error": exc.code,
                    "message": exc.message,
                    "details": exc.details,
                }
                await websocket.send_text(json.dumps(failure))
            else:
                await websocket.send_text(stream_reply(seq, result))
    except WebSocketDisconnect:
        return


@router.post(
    "/perception/services",
    operation_id="registerPerceptionService",
    status_code=status.HTTP_201_CREATED,
    response_model=ServiceOut,
    responses=error_responses(400, 422),
    openapi_extra=role(Role.ADMIN) | body_example(model_example(ServiceIn)),
)
def register_perception_service(body: ServiceIn, services: ServicesDep) -> ServiceOut:
    """Register a synchronous perception service for ``comp_object_detect/2``: a URL
    answering ``GET`` (or ``POST`` with ``{}``) with a Detection3DArray JSON."""
    service = _perception(services).services.register(body.name, body.url, body.method)
    return ServiceOut(name=service.name, url=service.url, method=service.method)


@router.get(
    "/perception/services",
    operation_id="listPerceptionServices",
    response_model=ServiceList,
    openapi_extra=role(Role.READ),
)
def list_perception_services(services: ServicesDep) -> ServiceList:
    """The registered perception services, by name."""
    return ServiceList(
        services=[
            ServiceOut(name=s.name, url=s.url, method=s.method)
            for s in _perception(services).services.registered()
        ]
    )


@router.delete(
    "/perception/services/{name}",
    operation_id="removePerceptionService",
    response_model=ServiceRemoved,
    responses=error_responses(404, 422),
    openapi_extra=role(Role.ADMIN),
)
def remove_perception_service(name: str, services: ServicesDep) -> ServiceRemoved:
    """Remove a perception service (404 when none has that name)."""
    _perception(services).services.remove(name)
    return ServiceRemoved(removed=name)
