"""ROS 2 ``vision_msgs/Detection3DArray`` as JSON (what rosbridge or a detector sends).

The models accept the whole message as ROS 2 (Humble and later) publishes it — the
per-detection ``header``, the hypotheses' ``pose`` with its 36-element covariance, an
empty ``id`` meaning "not tracked", and the ``source_cloud`` of older vision_msgs
releases (ignored) — and validate everything the server uses:

* every number finite (no NaN, no infinity; JSON ``NaN`` literals are rejected too),
* box size components > 0 (metres),
* the box orientation a unit quaternion (norm within 1e-3 of 1),
* hypothesis scores in [0, 1], at least one hypothesis per detection,
* ``nanosec`` in [0, 1e9).

Unknown fields are rejected (a misspelt ``detection`` must not pass as an empty
message). Validation errors carry pydantic's ``loc``, which names the detection index and
the field: ``detections.2.bbox.size.x``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from artprof_server.errors import InvalidInput

QUATERNION_TOLERANCE = 1e-3


# Detections one message may carry. A camera frame has tens; the association's work grows
# with the square of a message's length when its sightings crowd one spot (see
# Perception._associate): 256 sightings on one point take ~0.3 s on a quiet machine, 1000
# took 10-20 s (holding the interpreter), 10,000 ran out of memory.
MAX_DETECTIONS_PER_MESSAGE = 256


class _RosModel(BaseModel):
    """Strict (no coercion from strings), no unknown fields, no NaN or infinity."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False, frozen=True)


class Time(_RosModel):
    """``builtin_interfaces/Time``."""

    sec: int = Field(description="Seconds since the Unix epoch.")
    nanosec: Annotated[int, Field(ge=0, lt=1_000_000_000)] = 0

    @property
    def seconds(self) -> float:
        return self.sec + self.nanosec * 1e-9


class Header(_RosModel):
    """``std_msgs/Header``."""

    stamp: Time
    frame_id: str = ""


class Point(_RosModel):
    """``geometry_msgs/Point`` (metres)."""

    x: float
    y: float
    z: float


class Quaternion(_RosModel):
    """``geometry_msgs/Quaternion``; ROS's default is the identity (0, 0, 0, 1)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


class UnitQuaternion(Quaternion):
    """A quaternion that must be a rotation: its norm is 1 within 1e-3."""

    @model_validator(mode="after")
    def _unit_norm(self) -> UnitQuaternion:
        norm = math.sqrt(self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w)
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise ValueError(
                f"orientation must be a unit quaternion (norm {norm:.6g}, "
                f"tolerance {QUATERNION_TOLERANCE})"
            )
        return self


class Pose(_RosModel):
    """``geometry_msgs/Pose`` of a hypothesis (not used for the object's pose)."""

    position: Point
    orientation: Quaternion = Quaternion()


class BoxPose(_RosModel):
    """The box centre: where the object is."""

    position: Point
    orientation: UnitQuaternion = UnitQuaternion()


class PoseWithCovariance(_RosModel):
    """``geometry_msgs/PoseWithCovariance``; the covariance is row-major 6x6."""

    pose: Pose
    covariance: Annotated[list[float], Field(min_length=36, max_length=36)] = Field(
        default_factory=lambda: [0.0] * 36
    )


class Vector3(_RosModel):
    """``geometry_msgs/Vector3`` used as a box size: every component > 0 (metres)."""

    x: Annotated[float, Field(gt=0)]
    y: Annotated[float, Field(gt=0)]
    z: Annotated[float, Field(gt=0)]


class BoundingBox3D(_RosModel):
    """``vision_msgs/BoundingBox3D``: x is taken as the length, y the width, z the height."""

    center: BoxPose
    size: Vector3


class ObjectHypothesis(_RosModel):
    """``vision_msgs/ObjectHypothesis``: the class label and the detector's confidence."""

    class_id: Annotated[str, Field(min_length=1, max_length=256)]
    score: Annotated[float, Field(ge=0.0, le=1.0)]


class ObjectHypothesisWithPose(_RosModel):
    hypothesis: ObjectHypothesis
    pose: PoseWithCovariance | None = None


class Detection3D(_RosModel):
    """``vision_msgs/Detection3D``. ``id`` is the tracker's id; empty means untracked."""

    header: Header | None = None
    results: Annotated[list[ObjectHypothesisWithPose], Field(min_length=1)]
    bbox: BoundingBox3D
    id: Annotated[str, Field(max_length=256)] = ""
    source_cloud: dict[str, Any] | None = Field(
        default=None, description="Accepted for older vision_msgs releases; ignored."
    )

    @field_validator("id")
    @classmethod
    def _strip_id(cls, value: str) -> str:
        return value.strip()

    @property
    def best(self) -> ObjectHypothesis:
        """The best-scoring hypothesis (the first one among equals)."""
        best = self.results[0].hypothesis
        for result in self.results[1:]:
            if result.hypothesis.score > best.score:
                best = result.hypothesis
        return best


_EXAMPLE: dict[str, Any] = {
    "header": {"stamp": {"sec": 1700000000, "nanosec": 500000000}, "frame_id": "map"},
    "detections": [
        {
            "id": "",
            "results": [{"hypothesis": {"class_id": "apple", "score": 0.93}}],
            "bbox": {
                "center": {
                    "position": {"x": 0.42, "y": -0.10, "z": 0.78},
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                },
                "size": {"x": 0.08, "y": 0.08, "z": 0.075},
            },
        },
        {
            "id": "track-7",
            "results": [
                {"hypothesis": {"class_id": "water bottle", "score": 0.81}},
                {"hypothesis": {"class_id": "milk bottle", "score": 0.12}},
            ],
            "bbox": {
                "center": {
                    "position": {"x": 0.55, "y": 0.20, "z": 0.80},
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.7071068, "w": 0.7071068},
                },
                "size": {"x": 0.07, "y": 0.07, "z": 0.24},
            },
        },
    ],
}


class ViewDepth(_RosModel):
    """A coarse depth image of a view: the nearest surface (metres along the optical axis)
    in each cell of a ``rows`` x ``cols`` grid over the image, row-major from the top
    left. It tells an object that is hidden behind something nearer from one that is
    gone: only the second is absent."""

    rows: Annotated[int, Field(ge=1, le=256)]
    cols: Annotated[int, Field(ge=1, le=256)]
    ranges: Annotated[list[Annotated[float, Field(gt=0)]], Field(min_length=1, max_length=65536)]
    own: Annotated[list[Annotated[int, Field(ge=0)]], Field(max_length=65536)] = Field(
        default_factory=list,
        description="Indices (into ranges) of the cells where the observer's own body (its "
        "arm, what it holds) shows: what lies behind it there was not seen, however near "
        "the object it hides, so those cells are never negative evidence.",
    )

    @model_validator(mode="after")
    def _grid_size(self) -> ViewDepth:
        if len(self.ranges) != self.rows * self.cols:
            raise ValueError(
                f"ranges must hold rows x cols = {self.rows * self.cols} values, "
                f"not {len(self.ranges)}"
            )
        outside = [i for i in self.own if i >= len(self.ranges)]
        if outside:
            raise ValueError(f"own cells {outside[:5]} are outside the {len(self.ranges)} cells")
        return self


class CameraView(_RosModel):
    """Not in ROS: the part of the world this frame covers — a pinhole camera's frustum
    (eye, optical axis, up, vertical field of view, aspect, the range within which the
    detector is reliable) and optionally a coarse depth grid. An object known to be
    inside it, not hidden by something nearer and not among the detections is recorded
    as not seen (``artprof:unseenAt``); the rules decide what that means."""

    frame_id: str = Field(default="", description="Defaults to the message header's.")
    origin: Point
    forward: Point = Field(description="The optical axis (any length > 0).")
    up: Point = Field(description="Image up (any length > 0, not along forward).")
    fov_deg: Annotated[float, Field(gt=0, lt=180)] = Field(description="Vertical field of view.")
    aspect: Annotated[float, Field(gt=0)] = Field(description="Image width / height.")
    near: Annotated[float, Field(ge=0)] = 0.0
    far: Annotated[float, Field(gt=0)] = Field(
        description="Beyond this distance along the axis the detector is not trusted to "
        "see an object: nothing there is taken as not seen."
    )
    depth: ViewDepth | None = None

    @model_validator(mode="after")
    def _axes(self) -> CameraView:
        f, u = self.forward, self.up
        if math.hypot(f.x, f.y, f.z) < 1e-9:
            raise ValueError("forward must not be the zero vector")
        cross = math.hypot(f.y * u.z - f.z * u.y, f.z * u.x - f.x * u.z, f.x * u.y - f.y * u.x)
        if cross < 1e-9:
            raise ValueError("up must not be zero or along forward")
        if self.far <= self.near:
            raise ValueError("far must be greater than near")
        return self


class Detection3DArray(_RosModel):
    """``vision_msgs/Detection3DArray``: one camera frame's detections."""

    header: Header
    detections: list[Detection3D] = Field(max_length=MAX_DETECTIONS_PER_MESSAGE)
    ttl: float | None = Field(
        default=None,
        gt=0,
        description="Not in ROS: seconds until what this message says expires (the "
        "sightings, and the objects' types and sizes unless seen again meanwhile); "
        "without it the ontology's artprof:lifespan defaults apply.",
    )
    view: CameraView | None = Field(
        default=None,
        description="Not in ROS: the region this frame covers, so that an object known "
        "to be there and not detected is recorded as not seen (negative evidence).",
    )

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        allow_inf_nan=False,
        frozen=True,
        json_schema_extra={"examples": [_EXAMPLE]},
    )


EXAMPLE_MESSAGE = _EXAMPLE


class InvalidDetectionMessage(InvalidInput):
    """A Detection3DArray that does not validate; ``details["errors"]`` lists each problem
    as ``{"loc": [...], "msg", "type"}`` with ``loc`` like ``["detections", 2, "bbox",
    "size", "x"]``. Nothing of such a message is applied."""

    code = "validation_error"


def validation_errors(exc: ValidationError) -> list[dict[str, Any]]:
    """pydantic's errors reduced to JSON-safe ``{loc, msg, type}`` entries."""
    return [
        {"loc": list(e.get("loc", ())), "msg": e.get("msg", ""), "type": e.get("type", "")}
        for e in exc.errors(include_url=False)
    ]


def describe_errors(errors: list[dict[str, Any]], limit: int = 5) -> str:
    """``detections.2.bbox.size.x: Input should be greater than 0; ...``"""
    text = "; ".join(
        f"{'.'.join(str(p) for p in e['loc']) or '(message)'}: {e['msg']}" for e in errors[:limit]
    )
    more = len(errors) - limit
    return text + (f"; and {more} more" if more > 0 else "")


def parse_message(data: str | bytes | dict[str, Any]) -> Detection3DArray:
    """A validated message from JSON text or an already decoded object.

    Raises :class:`InvalidDetectionMessage` naming every invalid field.
    """
    try:
        if isinstance(data, str | bytes | bytearray):
            return Detection3DArray.model_validate_json(data)
        return Detection3DArray.model_validate(data)
    except ValidationError as exc:
        errors = validation_errors(exc)
        raise InvalidDetectionMessage(
            f"invalid Detection3DArray: {describe_errors(errors)}", errors=errors
        ) from None
