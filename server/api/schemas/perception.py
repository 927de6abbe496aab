"""Schemas of perception: ingest results and perception service registrations.

The request body of ``POST /detections`` is the ROS 2 message model itself,
:class:`artprof_server.perception.messages.Detection3DArray`.
"""

from __future__ import annotations

from typing import Literal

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


class IngestResponse(BaseModel):
    objects: list[DetectedObject]
    perceptions: int = Field(description="How many Perception individuals were written.")

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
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
            ]
        }
    )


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
