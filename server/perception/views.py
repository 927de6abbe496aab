"""Negative evidence: which known objects a camera view should have seen.

A frame that declares its :class:`~.messages.CameraView` says "this is the part of the
world I looked at". A known object whose latest position lies inside it — inside the
frustum with a margin at the borders, nearer than the range the detector is trusted
to, and not behind a nearer surface of the depth grid — and that is not among the
frame's detections was not seen where it was believed to be. Ingest records that as
``artprof:unseenAt <stamp>``; what it means (the object is no longer located there)
is said by the rules (``absent/1`` in ``ontology/rules/perception.pl``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from artprof_server.perception.messages import CameraView

BORDER_SHARE = 0.9
"""Only the inner share of the image counts: an object at the very border may show too
few pixels to be detected."""

OCCLUSION_MARGIN = 0.05
"""Metres: a surface nearer than the object's front by more than this hides it."""

FOOTPRINT_SHARE = 1.0
"""The share of an object's apparent size (from its largest extent) whose cells are
looked at. A cell is 10 x 10 pixels at the robot camera's grid: even one it covers only
in part holds more of it than a detection needs (12 pixels)."""

Vec = tuple[float, float, float]


def _normalise(v: Vec) -> Vec:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v[0] / n, v[1] / n, v[2] / n)


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@dataclass(frozen=True, slots=True)
class ViewGeometry:
    """A view's camera frame, computed once per message."""

    view: CameraView
    origin: Vec
    forward: Vec
    right: Vec
    up: Vec
    tan_v: float
    tan_h: float

    @classmethod
    def of(cls, view: CameraView) -> ViewGeometry:
        forward = _normalise((view.forward.x, view.forward.y, view.forward.z))
        right = _normalise(_cross(forward, (view.up.x, view.up.y, view.up.z)))
        up = _cross(right, forward)
        tan_v = math.tan(math.radians(view.fov_deg) / 2)
        return cls(
            view=view,
            origin=(view.origin.x, view.origin.y, view.origin.z),
            forward=forward,
            right=right,
            up=up,
            tan_v=tan_v,
            tan_h=tan_v * view.aspect,
        )

    def should_see(self, x: float, y: float, z: float, radius: float) -> bool:
        """Whether an object of about ``radius`` (m) centred at (x, y, z) would be in
        plain sight of this view."""
        rel = (x - self.origin[0], y - self.origin[1], z - self.origin[2])
        depth = _dot(rel, self.forward)
        view = self.view
        if depth <= max(view.near, 1e-6) or depth > view.far:
            return False
        u = _dot(rel, self.right) / (depth * self.tan_h)  # -1 .. 1 across the image
        w = _dot(rel, self.up) / (depth * self.tan_v)  # -1 .. 1 bottom to top
        if abs(u) > BORDER_SHARE or abs(w) > BORDER_SHARE:
            return False
        grid = view.depth
        if grid is None:
            return True
        return self._in_plain_sight(u, w, depth, radius)

    def _in_plain_sight(self, u: float, w: float, depth: float, radius: float) -> bool:
        """Some cell of the depth grid within the inner part of the object's footprint
        in the image shows no surface nearer than the object: that part would have been
        in the picture (a cell holds enough pixels for a detection)."""
        grid = self.view.depth
        assert grid is not None
        du = FOOTPRINT_SHARE * radius / (depth * self.tan_h)
        dw = FOOTPRINT_SHARE * radius / (depth * self.tan_v)
        c0, c1 = _cells(u - du, u + du, grid.cols)
        r0, r1 = _cells(-(w + dw), -(w - dw), grid.rows)  # rows run top to bottom
        enough = depth - radius - OCCLUSION_MARGIN
        ranges, cols = grid.ranges, grid.cols
        return any(
            ranges[row * cols + col] >= enough
            for row in range(r0, r1 + 1)
            for col in range(c0, c1 + 1)
        )


def _cells(low: float, high: float, count: int) -> tuple[int, int]:
    """The first and last cell (of ``count`` over -1 .. 1) whose centre lies within
    [low, high]; the cell of the middle when none does (a footprint smaller than a
    cell)."""
    first = math.ceil((low + 1) / 2 * count - 0.5)
    last = math.floor((high + 1) / 2 * count - 0.5)
    if first > last:
        first = last = int((low + high + 2) / 4 * count)
    return max(first, 0), min(last, count - 1)
