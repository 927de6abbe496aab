"""Negative evidence: which known objects a camera view should have seen.

A frame that declares its :class:`~.messages.CameraView` says "this is the part of the
world I looked at". A known object whose latest position lies inside it — inside the
frustum with a margin at the borders, nearer than the range the detector is trusted
to, and some cell of the depth grid inside its silhouette showing neither a nearer
surface nor the observer's own body (``ViewDepth.own``) — and that is not among the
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
    own_cells: frozenset[int]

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
            own_cells=frozenset(view.depth.own) if view.depth is not None else frozenset(),
        )

    def should_see(
        self,
        x: float,
        y: float,
        z: float,
        radius: float,
        extents: tuple[float, float, float] | None = None,
    ) -> bool:
        """Whether an object of about ``radius`` (m) centred at (x, y, z) would be in
        plain sight of this view. ``extents`` (its measured length, width, height along
        x, y, z) narrow the part of the image looked at to its silhouette."""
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
        if extents is None:
            du = FOOTPRINT_SHARE * radius / (depth * self.tan_h)
            dw = FOOTPRINT_SHARE * radius / (depth * self.tan_v)
        else:
            du, dw = self._silhouette(extents, depth)
        return self._in_plain_sight(u, w, du, dw, depth, radius)

    def _silhouette(self, extents: tuple[float, float, float], depth: float) -> tuple[float, float]:
        """Half-axes (image units) of the object's silhouette, taken as the ellipsoid
        inscribed in its measured box (exact for a plate or a ball, inside the outline of
        a box): a plate seen from above at a slant is a thin ellipse, far less than the
        square around its largest extent."""
        half = (extents[0] / 2, extents[1] / 2, extents[2] / 2)
        along_right = math.sqrt(sum((h * a) ** 2 for h, a in zip(half, self.right, strict=True)))
        along_up = math.sqrt(sum((h * a) ** 2 for h, a in zip(half, self.up, strict=True)))
        return along_right / (depth * self.tan_h), along_up / (depth * self.tan_v)

    def _in_plain_sight(
        self, u: float, w: float, du: float, dw: float, depth: float, radius: float
    ) -> bool:
        """Some cell of the depth grid whose centre lies inside the object's ellipse in
        the image (half-axes ``du``, ``dw``; the middle cell when the ellipse holds none)
        shows no surface nearer than the object and not the observer's own body: that
        part would have been in the picture (a cell holds enough pixels for a
        detection). The observer's own cells never count, however near the object they
        are: an arm a few centimetres above a plate hides it, and the rim of a square
        around the plate (the table beside it) says nothing about the plate."""
        grid = self.view.depth
        assert grid is not None
        c0, c1 = _cells(u - du, u + du, grid.cols)
        r0, r1 = _cells(-(w + dw), -(w - dw), grid.rows)  # rows run top to bottom
        enough = depth - radius - OCCLUSION_MARGIN
        ranges, cols, rows, own = grid.ranges, grid.cols, grid.rows, self.own_cells
        any_inside = False
        for row in range(r0, r1 + 1):
            # the row's centre, in units of the half-axis from the object's centre
            dy = _within(-((row + 0.5) / rows * 2 - 1) - w, dw)
            if dy * dy > 1.0:
                continue
            for col in range(c0, c1 + 1):
                dx = _within((col + 0.5) / cols * 2 - 1 - u, du)
                if dx * dx + dy * dy > 1.0:
                    continue
                any_inside = True
                cell = row * cols + col
                if ranges[cell] >= enough and cell not in own:
                    return True
        if any_inside:
            return False
        # smaller than a cell: the cell of its centre
        cell = _cells(-w, -w, rows)[0] * cols + _cells(u, u, cols)[0]
        return ranges[cell] >= enough and cell not in own


def _within(offset: float, half_axis: float) -> float:
    """``offset`` in units of ``half_axis`` (inside the ellipse when the sum of squares is
    at most 1)."""
    return offset / half_axis if half_axis > 0 else (0.0 if offset == 0 else math.inf)


def _cells(low: float, high: float, count: int) -> tuple[int, int]:
    """The first and last cell (of ``count`` over -1 .. 1) whose centre lies within
    [low, high]; the cell of the middle when none does (a footprint smaller than a
    cell)."""
    first = math.ceil((low + 1) / 2 * count - 0.5)
    last = math.floor((high + 1) / 2 * count - 0.5)
    if first > last:
        first = last = int((low + high + 2) / 4 * count)
    return max(first, 0), min(last, count - 1)
