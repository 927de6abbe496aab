"""Simulated RGB-D perception on the robot: segmentation + depth → Detection3DArray.

The camera rides on the base (a mast at the front, looking forward and down). Each frame
renders a segmentation mask and a depth buffer with pybullet's TinyRenderer, unprojects the
pixels of every visible *labelled* body into world points, and measures a box from them.
Nothing is looked up from ground truth except which scene id a segmentation value belongs
to (the stand-in for a detector's class + tracker): an object inside a closed box has no
pixels, so it is simply not in the message.

Size estimation from a single view (the paper computes volume = L x W x H from these):

* the top of an object seen from above is visible, so the centre of the points in a thin
  band below the highest point gives the object's vertical axis;
* the hidden back half is filled in by point-reflecting the visible points through that
  axis (objects here are centrally symmetric in plan: boxes, cylinders, spheres);
* the hidden bottom is where the object rests: the support height is read from the
  neighbouring pixels of other bodies (table top, drawer floor) around its footprint.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pybullet as p

if TYPE_CHECKING:
    from .world import World

DETECTION_RANGE = 3.0  # metres: farther, a small object may show fewer than MIN_PIXELS
DEPTH_GRID = (24, 32)  # rows, cols of the view's depth grid (10 x 10 pixels at 320 x 240)
MIN_PIXELS = 12  # fewer pixels than this are not a detection (too little to measure)
FULL_CONFIDENCE_PIXELS = 60  # blobs at least this large are not penalised for size
POSITION_SIGMA_MIN = 0.005  # m; floor of the reported position standard deviation
ORIENTATION_VARIANCE = math.pi**2  # the box is axis-aligned: orientation is not measured
SUPPORT_SHARE = 0.3  # a support level needs this share of the fullest 1 cm level
TOP_BAND_SHARE = 0.08  # the top band must hold this share of an object's pixels
OCCLUDER_GAP = 0.05  # m; a neighbour nearer than this by more counts as hiding the object


@dataclass
class FrameTiming:
    render_s: float
    convert_s: float

    @property
    def total_s(self) -> float:
        return self.render_s + self.convert_s


class RobotCamera:
    """An RGB-D camera fixed to the robot base; ``detect()`` returns a Detection3DArray dict."""

    def __init__(self, world: World, spec: dict[str, Any]) -> None:
        self.world = world
        self.position = [float(v) for v in spec["position"]]  # in the base frame
        self.pitch = math.radians(float(spec["pitch_deg"]))
        self.fov = float(spec["fov_deg"])
        self.width, self.height = int(spec["width"]), int(spec["height"])
        self.near, self.far = float(spec["near"]), float(spec["far"])
        self.last_timing: FrameTiming | None = None

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Camera eye position and unit viewing direction in the world."""
        robot = self.world.robot
        c, s = math.cos(robot.yaw), math.sin(robot.yaw)
        bx, by, bz = self.position
        eye = np.array([robot.x + c * bx - s * by, robot.y + s * bx + c * by, bz])
        fwd = np.array([c * math.cos(self.pitch), s * math.cos(self.pitch), math.sin(self.pitch)])
        return eye, fwd

    def matrices(self) -> tuple[list[float], list[float]]:
        eye, fwd = self.pose()
        view = p.computeViewMatrix(
            eye.tolist(), (eye + fwd).tolist(), [0, 0, 1], physicsClientId=self.world.client
        )
        proj = p.computeProjectionMatrixFOV(
            self.fov,
            self.width / self.height,
            self.near,
            self.far,
            physicsClientId=self.world.client,
        )
        return view, proj

    def render(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb h×w×3 uint8, depth buffer h×w in [0,1], segmentation h×w int)."""
        view, proj = self.matrices()
        w, h = self.width, self.height
        img = p.getCameraImage(
            w,
            h,
            view,
            proj,
            renderer=p.ER_TINY_RENDERER,
            shadow=0,
            flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
            physicsClientId=self.world.client,
        )
        rgb = np.asarray(img[2], dtype=np.uint8).reshape(h, w, 4)[:, :, :3]
        depth = np.asarray(img[3], dtype=np.float64).reshape(h, w)
        seg = np.asarray(img[4], dtype=np.int64).reshape(h, w)
        return rgb, depth, seg

    def unproject(self, depth: np.ndarray) -> np.ndarray:
        """World coordinates (h×w×3) of every pixel from the (non-linear) depth buffer."""
        view, proj = self.matrices()
        vm = np.asarray(view).reshape(4, 4).T  # pybullet matrices are column-major
        pm = np.asarray(proj).reshape(4, 4).T
        inv = np.linalg.inv(pm @ vm)
        h, w = depth.shape
        xs = (2.0 * (np.arange(w) + 0.5) / w) - 1.0
        ys = 1.0 - (2.0 * (np.arange(h) + 0.5) / h)
        gx, gy = np.meshgrid(xs, ys)
        ndc = np.stack([gx, gy, 2.0 * depth - 1.0, np.ones_like(depth)], axis=-1)
        world = ndc.reshape(-1, 4) @ inv.T
        points: np.ndarray = (world[:, :3] / world[:, 3:4]).reshape(h, w, 3)
        return points

    def linear_depth(self, depth: np.ndarray) -> np.ndarray:
        """Distance along the optical axis (m) from the non-linear depth buffer."""
        n, f = self.near, self.far
        return f * n / (f - (f - n) * depth)

    # ------------------------------------------------------------------ detect
    def detect(self) -> dict[str, Any]:
        """One frame: render, segment, measure, and build the Detection3DArray dict."""
        t0 = time.perf_counter()
        _, depth, seg = self.render()
        t1 = time.perf_counter()
        # Only the pixels of labelled bodies (and a window around each) are unprojected.
        entity_map, ids = self._entity_map(seg)
        linear = self.linear_depth(depth)
        eye, _ = self.pose()
        inv = self._inverse_view_projection()
        header = {"stamp": self._stamp(), "frame_id": "map"}
        detections = []
        for index, eid in enumerate(ids):
            mask = entity_map == index
            if int(mask.sum()) < MIN_PIXELS:
                continue
            rows = np.flatnonzero(mask.any(axis=1))
            cols = np.flatnonzero(mask.any(axis=0))
            # The window reaches a little beyond the blob so the supporting surface around
            # the object's foot is included.
            pad = 4 + (rows[-1] - rows[0]) // 3
            r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, self.height)
            c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, self.width)
            window = (slice(r0, r1), slice(c0, c1))
            points = self._unproject_window(depth, inv, r0, r1, c0, c1)
            det = self._measure(eid, mask[window], points, linear[window], eye)
            det["header"] = dict(header)
            detections.append(det)
        detections.sort(key=lambda d: d["id"])
        view = self._view(linear, self._own_pixels(seg))
        t2 = time.perf_counter()
        self.last_timing = FrameTiming(render_s=t1 - t0, convert_s=t2 - t1)
        return {"header": header, "detections": detections, "view": view}

    def _own_pixels(self, seg: np.ndarray) -> np.ndarray:
        """Where the robot itself shows: its base, its arm and what it holds."""
        robot = self.world.robot
        uids = [robot.base_uid, robot.arm_uid]
        if robot.held is not None:
            uids.append(self.world.entity(robot.held).uid)
        body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
        own: np.ndarray = np.isin(body, uids)
        return own

    def _view(self, linear: np.ndarray, own: np.ndarray) -> dict[str, Any]:
        """The frame's view (negative evidence for the server): the frustum, trusted to
        :data:`DETECTION_RANGE`, the nearest surface in each cell of a coarse grid, and
        the cells where the robot's own body shows (what it hides was not seen)."""
        eye, fwd = self.pose()
        rows, cols = DEPTH_GRID
        h, w = linear.shape
        cells = linear[: h - h % rows, : w - w % cols].reshape(rows, h // rows, cols, w // cols)
        nearest = cells.min(axis=(1, 3))
        own_cells = (
            own[: h - h % rows, : w - w % cols].reshape(rows, h // rows, cols, w // cols)
        ).any(axis=(1, 3))
        return {
            "frame_id": "map",
            "origin": {"x": float(eye[0]), "y": float(eye[1]), "z": float(eye[2])},
            "forward": {"x": float(fwd[0]), "y": float(fwd[1]), "z": float(fwd[2])},
            "up": {"x": 0.0, "y": 0.0, "z": 1.0},
            "fov_deg": self.fov,
            "aspect": self.width / self.height,
            "near": self.near,
            "far": min(self.far, DETECTION_RANGE),
            "depth": {
                "rows": rows,
                "cols": cols,
                "ranges": [round(float(r), 3) for r in nearest.ravel()],
                "own": [int(i) for i in np.flatnonzero(own_cells.ravel())],
            },
        }

    def _entity_map(self, seg: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """Per-pixel index into the returned list of *labelled* entity ids (-1: none).

        Segmentation values are ``uid + ((link + 1) << 24)``; a body's unnamed links (a
        lid) count as the body, named links (a drawer) as their own entity.
        """
        entity_map = np.full(seg.shape, -1, dtype=np.int64)
        ids: list[str] = []
        for value in np.unique(seg[seg >= 0]):
            key = (int(value & ((1 << 24) - 1)), int((value >> 24) - 1))
            eid = self.world.owner.get(key)
            if eid is None or self.world.entities[eid].label is None:
                continue  # floor, robot and unlabelled bodies are not reported
            if eid not in ids:
                ids.append(eid)
            entity_map[seg == value] = ids.index(eid)
        return entity_map, ids

    def _inverse_view_projection(self) -> np.ndarray:
        view, proj = self.matrices()
        vm = np.asarray(view).reshape(4, 4).T  # pybullet matrices are column-major
        pm = np.asarray(proj).reshape(4, 4).T
        return np.linalg.inv(pm @ vm)

    def _unproject_window(
        self, depth: np.ndarray, inv: np.ndarray, r0: int, r1: int, c0: int, c1: int
    ) -> np.ndarray:
        xs = (2.0 * (np.arange(c0, c1) + 0.5) / self.width) - 1.0
        ys = 1.0 - (2.0 * (np.arange(r0, r1) + 0.5) / self.height)
        gx, gy = np.meshgrid(xs, ys)
        d = depth[r0:r1, c0:c1]
        ndc = np.stack([gx, gy, 2.0 * d - 1.0, np.ones_like(d)], axis=-1)
        world = ndc.reshape(-1, 4) @ inv.T
        points: np.ndarray = (world[:, :3] / world[:, 3:4]).reshape(r1 - r0, c1 - c0, 3)
        return points

    def _stamp(self) -> dict[str, int]:
        t = self.world.epoch + self.world.sim_time
        sec = math.floor(t)
        return {"sec": sec, "nanosec": round((t - sec) * 1e9) % 1_000_000_000}

    def _measure(
        self, eid: str, mask: np.ndarray, points: np.ndarray, linear: np.ndarray, eye: np.ndarray
    ) -> dict[str, Any]:
        pts = points[mask]
        z_max = float(pts[:, 2].max())
        z_min_visible = float(pts[:, 2].min())
        # Vertical axis: middle of the extent of the points near the top. (The extent, not
        # the mean: pixels sample surfaces facing the camera more densely.)
        extent = z_max - z_min_visible
        band = min(0.01, 0.25 * extent + 1e-4)
        top = pts[pts[:, 2] >= z_max - band]
        # A small knob on top (a lid's handle) is not the top face: widen the band until
        # it holds a fair share of the blob.
        while len(top) < TOP_BAND_SHARE * len(pts) and band < 0.5 * extent:
            band *= 2
            top = pts[pts[:, 2] >= z_max - band]
        axis_xy = (top[:, :2].min(axis=0) + top[:, :2].max(axis=0)) / 2
        # Across the line of sight the silhouette's two limbs bound the object, so their
        # midpoint is the better estimate of that component of the axis.
        v = axis_xy - eye[:2]
        v = np.array([-v[1], v[0]]) / max(float(np.linalg.norm(v)), 1e-9)
        all_v = pts[:, :2] @ v
        axis_xy = axis_xy + ((all_v.min() + all_v.max()) / 2 - axis_xy @ v) * v
        # Fill in the hidden side by point reflection through the vertical axis.
        mirrored = 2.0 * axis_xy - pts[:, :2]
        xy = np.vstack([pts[:, :2], mirrored])
        lo_xy, hi_xy = xy.min(axis=0), xy.max(axis=0)
        centre_xy = (lo_xy + hi_xy) / 2
        dist = float(np.linalg.norm(np.array([*centre_xy, z_max]) - eye))
        # Pixel centres fall inside the outline: the sampled extent is about one pixel
        # footprint short of the true one.
        pixel = 2 * dist * math.tan(math.radians(self.fov) / 2) / self.height
        lo_xy, hi_xy = lo_xy - pixel / 2, hi_xy + pixel / 2
        bottom = self._support_height(mask, points, lo_xy, hi_xy, z_min_visible)
        size = np.array([hi_xy[0] - lo_xy[0], hi_xy[1] - lo_xy[1], z_max - bottom])
        centre = np.array([centre_xy[0], centre_xy[1], (z_max + bottom) / 2])
        score = self._score(mask, linear)
        var = max(pixel, POSITION_SIGMA_MIN) ** 2
        cov = [0.0] * 36
        for i in range(3):
            cov[i * 7] = var
            cov[(i + 3) * 7] = ORIENTATION_VARIANCE
        position = {"x": float(centre[0]), "y": float(centre[1]), "z": float(centre[2])}
        orientation = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
        entity = self.world.entities[eid]
        return {
            "id": eid,
            "results": [
                {
                    "hypothesis": {"class_id": entity.label, "score": round(score, 4)},
                    "pose": {
                        "pose": {"position": dict(position), "orientation": dict(orientation)},
                        "covariance": cov,
                    },
                }
            ],
            "bbox": {
                "center": {"position": position, "orientation": orientation},
                "size": {"x": float(size[0]), "y": float(size[1]), "z": float(size[2])},
            },
        }

    @staticmethod
    def _support_height(
        mask: np.ndarray,
        points: np.ndarray,
        lo_xy: np.ndarray,
        hi_xy: np.ndarray,
        z_min_visible: float,
    ) -> float:
        """Height of the surface the object stands on, from pixels around its footprint."""
        margin = 0.03
        pts = points[~mask]
        near = (
            (pts[:, 0] >= lo_xy[0] - margin)
            & (pts[:, 0] <= hi_xy[0] + margin)
            & (pts[:, 1] >= lo_xy[1] - margin)
            & (pts[:, 1] <= hi_xy[1] + margin)
            & (pts[:, 2] <= z_min_visible + 0.005)
        )
        if near.sum() < 5:
            return z_min_visible  # floating or nothing visible below: trust what is seen
        # The support is the highest *well-populated* level below the object: a few
        # pixels of a neighbour's foot must not count as the surface (histogram, 1 cm bins).
        z = pts[near, 2]
        bins = np.floor((z - z.min()) / 0.01).astype(int)
        counts = np.bincount(bins)
        level = int(np.flatnonzero(counts >= SUPPORT_SHARE * counts.max())[-1])
        support = float(np.median(z[bins == level]))
        return min(support, z_min_visible)

    def _score(self, mask: np.ndarray, depth: np.ndarray) -> float:
        """Confidence from visibility: the share of the blob's outline that is a free edge.

        An outline pixel whose neighbour is *farther* away (background) is the object's own
        silhouette; a neighbour that is clearly *nearer* (an occluder) or the image border
        means part of the object is hidden there. Small blobs are penalised as well.
        ``depth`` is linear depth (m) of the same window as ``mask``.
        """
        h, w = mask.shape
        free = 0
        total = 0
        for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            shifted_mask = np.zeros_like(mask)
            shifted_depth = np.full_like(depth, self.far)
            ys = slice(max(dy, 0), h + min(dy, 0))
            yd = slice(max(-dy, 0), h + min(-dy, 0))
            xs = slice(max(dx, 0), w + min(dx, 0))
            xd = slice(max(-dx, 0), w + min(-dx, 0))
            shifted_mask[yd, xd] = mask[ys, xs]
            shifted_depth[yd, xd] = depth[ys, xs]
            in_image = np.zeros_like(mask)
            in_image[yd, xd] = True
            edge = mask & ~shifted_mask  # the neighbour in this direction is not the object
            total += int(edge.sum())
            # "Nearer by more than a few cm" separates a real occluder from the surface the
            # object stands on, which is only slightly nearer just below its outline.
            free += int((edge & in_image & (shifted_depth > depth - OCCLUDER_GAP)).sum())
        if total == 0:
            return 0.0
        size_factor = min(1.0, float(mask.sum()) / FULL_CONFIDENCE_PIXELS)
        return max(0.0, min(1.0, free / total * size_factor))


def render_view(
    world: World,
    target: Any,
    distance: float,
    yaw_deg: float,
    pitch_deg: float,
    width: int,
    height: int,
    fov_deg: float = 50.0,
) -> np.ndarray:
    """An (h, w, 3) RGB picture from an orbiting viewer camera (the scene file's overview,
    or a close-up around a point), rendered with pybullet's TinyRenderer."""
    view = p.computeViewMatrixFromYawPitchRoll(
        [float(v) for v in target],
        distance,
        yaw_deg,
        pitch_deg,
        0,
        2,
        physicsClientId=world.client,
    )
    proj = p.computeProjectionMatrixFOV(
        fov_deg, width / height, 0.02, 20, physicsClientId=world.client
    )
    img = p.getCameraImage(
        width,
        height,
        view,
        proj,
        renderer=p.ER_TINY_RENDERER,
        flags=p.ER_NO_SEGMENTATION_MASK,
        physicsClientId=world.client,
    )
    return np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()
