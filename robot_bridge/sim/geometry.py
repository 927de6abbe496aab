"""Small rigid-body helpers (numpy) shared by the robot, primitives and camera."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Vector = Sequence[float] | np.ndarray
"""A point or direction: a plain sequence, or the numpy array the arithmetic gave."""


def quat_from_matrix(m: np.ndarray) -> Quat:
    """Rotation matrix (3x3) → quaternion (x, y, z, w), numerically stable branch choice."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    return (x, y, z, w)


def matrix_from_quat(q: Sequence[float]) -> np.ndarray:
    """Quaternion (x, y, z, w) → 3x3 rotation matrix."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def tool_orientation(z_axis: Vector, x_hint: Vector) -> Quat:
    """Orientation whose z axis (the tool's approach axis) is ``z_axis``.

    ``x_hint`` fixes the roll about it (projected to be orthogonal); the grasp is a rigid
    constraint, so roll only matters for a tidy arm posture.
    """
    z = np.asarray(z_axis, dtype=float)
    z /= np.linalg.norm(z)
    x = np.asarray(x_hint, dtype=float)
    x = x - np.dot(x, z) * z
    if np.linalg.norm(x) < 1e-6:  # hint parallel to z: any orthogonal vector will do
        x = np.cross(z, [0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return quat_from_matrix(np.column_stack([x, y, z]))


def yaw_quat(yaw: float) -> Quat:
    """Quaternion for a rotation by ``yaw`` about world z."""
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def wrap_angle(a: float) -> float:
    """Angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def rect_corners(cx: float, cy: float, yaw: float, half_l: float, half_w: float) -> np.ndarray:
    """Corners (4x2) of an oriented rectangle, counter-clockwise."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[half_l, half_w], [-half_l, half_w], [-half_l, -half_w], [half_l, -half_w]])
    rot = np.array([[c, -s], [s, c]])
    corners: np.ndarray = local @ rot.T + np.array([cx, cy])
    return corners


def polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons given as (n, 2) vertex arrays."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for ex, ey in edges:
            axis = np.array([-ey, ex])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def slerp(q0: Sequence[float], q1: Sequence[float], t: float) -> Quat:
    """Spherical linear interpolation between quaternions (x, y, z, w)."""
    a = np.asarray(q0, dtype=float)
    b = np.asarray(q1, dtype=float)
    dot = float(np.dot(a, b))
    if dot < 0:  # take the short way round
        b, dot = -b, -dot
    if dot > 0.9995:
        out = a + t * (b - a)
    else:
        theta = math.acos(dot)
        out = (math.sin((1 - t) * theta) * a + math.sin(t * theta) * b) / math.sin(theta)
    out /= np.linalg.norm(out)
    return (float(out[0]), float(out[1]), float(out[2]), float(out[3]))
