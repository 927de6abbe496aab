"""Planar path planning for the kinematic base: footprint vs. furniture, vectorised.

The base is a rectangle; obstacles are the axis-aligned footprints of the bodies it could
bump into. Routes are turn-in-place / drive-straight legs; the last leg drives straight
in along the final heading (so the robot never swings its corners next to furniture it
has parked at). When the direct route is blocked, one intermediate waypoint from a grid
is tried, shortest first. This is deliberately simple — scenes are a few pieces of
furniture — but it checks every sampled pose, so the kinematic base never drives through
a table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Pose = tuple[float, float, float]

SAMPLE_STEP = 0.04  # m between checked poses along a drive
TURN_STEP = math.radians(10.0)  # between checked headings during a turn
APPROACH = 0.35  # m of straight final approach along the goal heading
GRID = 0.2  # m spacing of candidate waypoints
MAX_WAYPOINT_CANDIDATES = 150  # shortest detours tried per final approach


class Footprint:
    """Collision checks of a ``length`` x ``width`` base rectangle against obstacle boxes."""

    def __init__(
        self, length: float, width: float, obstacles: Sequence[Sequence[float]] | np.ndarray
    ) -> None:
        self.hl, self.hw = length / 2, width / 2
        # (M, 4) as xmin, ymin, xmax, ymax
        self.boxes = np.asarray(obstacles, dtype=float).reshape(-1, 4)

    def free(self, poses: np.ndarray) -> np.ndarray:
        """Boolean (N,) — True where the base at pose (x, y, yaw) touches no obstacle."""
        poses = np.atleast_2d(np.asarray(poses, dtype=float))
        if len(self.boxes) == 0:
            return np.ones(len(poses), dtype=bool)
        x, y, yaw = poses[:, 0], poses[:, 1], poses[:, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        # Extents of the rotated rectangle along world x and y (its own AABB).
        ex = np.abs(c) * self.hl + np.abs(s) * self.hw
        ey = np.abs(s) * self.hl + np.abs(c) * self.hw
        b = self.boxes[None, :, :]
        sep_x = (x[:, None] + ex[:, None] < b[..., 0]) | (x[:, None] - ex[:, None] > b[..., 2])
        sep_y = (y[:, None] + ey[:, None] < b[..., 1]) | (y[:, None] - ey[:, None] > b[..., 3])
        # The rectangle's own axes (separating axis theorem, the remaining two axes).
        corners = np.stack(
            [
                self.boxes[:, [0, 1]],
                self.boxes[:, [2, 1]],
                self.boxes[:, [2, 3]],
                self.boxes[:, [0, 3]],
            ],
            axis=1,
        )  # (M, 4, 2)
        rel_x = corners[None, :, :, 0] - x[:, None, None]
        rel_y = corners[None, :, :, 1] - y[:, None, None]
        pu = rel_x * c[:, None, None] + rel_y * s[:, None, None]
        pv = -rel_x * s[:, None, None] + rel_y * c[:, None, None]
        sep_u = (pu.min(axis=2) > self.hl) | (pu.max(axis=2) < -self.hl)
        sep_v = (pv.min(axis=2) > self.hw) | (pv.max(axis=2) < -self.hw)
        collide = ~(sep_x | sep_y | sep_u | sep_v)
        free: np.ndarray = ~collide.any(axis=1)
        return free

    def drop_overlapping(self, pose: Pose) -> Footprint:
        """A copy without the obstacles the base already overlaps at ``pose``.

        A scene may start the robot close to a table; that must not block every route.
        """
        keep = [
            Footprint(2 * self.hl, 2 * self.hw, b.reshape(1, 4)).free(np.array([pose]))[0]
            for b in self.boxes
        ]
        return Footprint(2 * self.hl, 2 * self.hw, self.boxes[np.array(keep, dtype=bool)])


def _turn(x: float, y: float, yaw0: float, yaw1: float) -> np.ndarray:
    d = math.atan2(math.sin(yaw1 - yaw0), math.cos(yaw1 - yaw0))
    n = max(1, math.ceil(abs(d) / TURN_STEP))
    out = np.empty((n + 1, 3))
    out[:, 0], out[:, 1] = x, y
    out[:, 2] = yaw0 + d * (np.arange(n + 1) / n)
    return out


def _drive(a: Sequence[float], b: Sequence[float], yaw: float) -> np.ndarray:
    n = max(1, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / SAMPLE_STEP))
    f = np.arange(n + 1) / n
    out = np.empty((n + 1, 3))
    out[:, 0] = a[0] + (b[0] - a[0]) * f
    out[:, 1] = a[1] + (b[1] - a[1]) * f
    out[:, 2] = yaw
    return out


def route(
    start: Pose, points: Sequence[Sequence[float]], final_yaw: float
) -> tuple[list[Pose], np.ndarray]:
    """Waypoints (for driving) and dense samples (for checking) through ``points``.

    Each leg turns in place towards the next point, then drives straight; after the last
    point the base turns to ``final_yaw``.
    """
    poses: list[Pose] = []
    samples = []
    x, y, yaw = start
    for px, py in points:
        if math.hypot(px - x, py - y) < 1e-6:
            continue
        heading = math.atan2(py - y, px - x)
        samples += [_turn(x, y, yaw, heading), _drive((x, y), (px, py), heading)]
        poses += [(x, y, heading), (float(px), float(py), heading)]
        x, y, yaw = float(px), float(py), heading
    samples.append(_turn(x, y, yaw, final_yaw))
    poses.append((x, y, final_yaw))
    return poses, np.vstack(samples)


def plan(footprint: Footprint, start: Pose, goal: Pose, detour: bool = True) -> list[Pose] | None:
    """Collision-free waypoints from ``start`` to ``goal`` (x, y, yaw), or None.

    ``detour=False`` only tries the direct routes (cheap), so callers can test several
    goals directly before paying for a waypoint search.
    """
    gx, gy, gyaw = goal
    pre = (gx - math.cos(gyaw) * APPROACH, gy - math.sin(gyaw) * APPROACH)
    # Final straight approach along the goal heading, else arrive and turn on the spot.
    tails: list[list[tuple[float, float]]] = [[pre, (gx, gy)], [(gx, gy)]]

    def check(points: list[tuple[float, float]]) -> list[Pose] | None:
        poses, samples = route(start, points, gyaw)
        return poses if footprint.free(samples).all() else None

    for tail in tails:
        found = check(tail)
        if found:
            return found
    if not detour:
        return None
    # One intermediate waypoint, shortest route first; all candidate routes of a tail are
    # checked in one vectorised call.
    sx, sy = start[0], start[1]
    xs = np.arange(min(sx, gx) - 1.6, max(sx, gx) + 1.6 + 1e-9, GRID)
    ys = np.arange(min(sy, gy) - 1.6, max(sy, gy) + 1.6 + 1e-9, GRID)
    wx, wy = (a.ravel() for a in np.meshgrid(xs, ys))
    ok = footprint.free(np.column_stack([wx, wy, np.zeros_like(wx)]))
    ok &= footprint.free(np.column_stack([wx, wy, np.full_like(wx, math.pi / 2)]))
    wx, wy = wx[ok], wy[ok]
    for tail in tails:
        first = tail[0]
        length = np.hypot(wx - sx, wy - sy) + np.hypot(first[0] - wx, first[1] - wy)
        order = np.argsort(length, kind="stable")[:MAX_WAYPOINT_CANDIDATES]
        routes, samples, owner = [], [], []
        for k, i in enumerate(order):
            poses, dense = route(start, [(float(wx[i]), float(wy[i])), *tail], gyaw)
            routes.append(poses)
            samples.append(dense)
            owner.append(np.full(len(dense), k))
        if not routes:
            continue
        free = footprint.free(np.vstack(samples))
        blocked = np.bincount(np.concatenate(owner)[~free], minlength=len(routes))
        good = np.flatnonzero(blocked == 0)
        if len(good):
            return routes[int(good[0])]
    return None
