"""Schemas of perception: ingest results and perception service registrations.

The request body of ``POST /detections`` is the ROS 2 message model itself,
:class:`artprof_server.perception.messages.Detection3DArray`.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from artprof_server.api.schemas.common import StrictModel


class DetectedObject(BaseModel):
    """What one detection of the message became."""

    index: int = Field(description="The detection's index in the message.")
    object: str = Field(description="IRI of the object individual.")
    cls: str = Field(alias="class", description="IRI of the object's class.")
    status: Literal["new", "updated"] = Field(
        description="new: a new object; updated: a sighting of a known object."
    )
    label: str = Field(description="The class_id the detector gave.")
    unknown_label: bool = Field(
        description="True when no ontology class has the label: the object is an "
        "artprof:Object with artprof:detectedLabel."
    )

    model_config = ConfigDict(populate_by_name=True, serialize_by_alias=True)


_INGESTED: dict[str, Any] = {
    "objects": [
        {
            "index": 0,
            "object": "http://artprof.org/kb/object/Apple_1",
            "class": "http://artprof.org/ontology#Apple",
            "status": "new",
            "label": "apple",
            "unknown_label": False,
        }
    ],
    "perceptions": 1,
}


class IngestResponse(BaseModel):
    objects: list[DetectedObject]
    perceptions: int = Field(description="How many Perception individuals were written.")

    model_config = ConfigDict(json_schema_extra={"examples": [_INGESTED]})


class ServiceIn(StrictModel):
    name: str = Field(
        min_length=1,
        max_length=100,
        pattern=r"^[A-Za-z0-9_.:-]+$",
        description="Your name for the service; registering a name again replaces it.",
    )
    url: str = Field(
        min_length=8,
        max_length=2000,
        description="http(s) URL answering with a vision_msgs/Detection3DArray JSON.",
    )
    method: Literal["GET", "POST"] = Field(
        default="GET", description="GET url, or POST url with the body {}."
    )

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        json_schema_extra={
            "examples": [{"name": "camera", "url": "http://127.0.0.1:9000/detect", "method": "GET"}]
        },
    )


class ServiceOut(BaseModel):
    name: str
    url: str
    method: Literal["GET", "POST"]


class ServiceList(BaseModel):
    services: list[ServiceOut]


class ServiceRemoved(BaseModel):
    removed: str = Field(description="The name of the removed service.")


# The ``/detections/stream`` replies. The route builds them as plain dicts (see
# ``stream_reply``: a model's validation and dump per frame cost a tenth of the server's
# time); these models document the two shapes for the AsyncAPI document, and the
# contract tests check real frames against them.


class StreamAccepted(IngestResponse):
    """``/detections/stream``, server to client: the frame was ingested; what ``POST
    /detections`` answers, with the frame's number."""

    seq: int = Field(ge=1, description="The frame's number on this connection, from 1.")
    ok: Literal[True]

    # its own example: IngestResponse's lacks seq and ok
    model_config = ConfigDict(json_schema_extra={"examples": [{"seq": 1, "ok": True} | _INGESTED]})


class StreamRefused(BaseModel):
    """``/detections/stream``, server to client: the frame was not ingested (nothing of
    it was applied); the error body of ``POST /detections``, with the frame's number.
    The connection stays open."""

    seq: int = Field(ge=1, description="The frame's number on this connection, from 1.")
    ok: Literal[False]
    error: str = Field(description="The error code, e.g. validation_error.")
    message: str
    details: dict[str, Any] = Field(
        description="What went wrong where, e.g. the detection index and the field."
    )

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "seq": 2,
                    "ok": False,
                    "error": "validation_error",
                    "message": "invalid Detection3DArray: detections.0.bbox.size.x: "
                    "Input should be a valid number",
                    "details": {
                        "errors": [
                            {
                                "loc": ["detections", 0, "bbox", "size", "x"],
                                "msg": "Input should be a valid number",
                                "type": "float_type",
                            }
                        ]
                    },
                }
            ]
        }
    )
