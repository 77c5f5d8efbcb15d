"""Safe flight corridors: convex free-space polygons around seed points, in numpy.

In the spirit of Liu et al. (2017), each seed point (typically a stage of the previous plan)
gets a convex polygon that contains it and excludes every obstacle: wall segments, polygon
edges and occupied points. The polygon is grown greedily: the obstacle piece closest to the
seed defines a halfspace through that closest point (normal pointing at it), every obstacle
piece beyond it is clipped away, and the next closest remaining piece defines the next
halfspace. A square box around the seed closes the polygon; if obstacle pieces remain when
the halfspace budget is spent, the box shrinks until it excludes them (a square of half
width ``h`` lies within ``h * sqrt(2)`` of its centre, and every remaining piece is farther).

The result feeds :attr:`heyrobot.mpc.MPCContext.halfspaces` directly: rows
``[a_x, a_y, b]`` meaning ``a . p <= b`` with ``|a| = 1``; the MPC subtracts the robot
radius from ``b``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from heyrobot.errors import ConfigError

__all__ = ["BOX_ROWS", "obstacle_segments", "safe_flight_corridor"]

FloatArray = NDArray[np.float64]

BOX_ROWS = 4
"""Rows of each polygon used by the bounding box (the last four rows)."""

_EPS = 1e-9


def obstacle_segments(
    *,
    segments: ArrayLike | None = None,
    polygons: Sequence[ArrayLike] = (),
    points: ArrayLike | None = None,
) -> FloatArray:
    """All obstacle geometry as segments ``(M, 2, 2)`` (points become zero-length segments).

    Args:
        segments: Wall segments ``(M, 2, 2)`` (start, end).
        polygons: Polygons, each a vertex list ``(V, 2)``; their closed boundary is used.
        points: Occupied points ``(Q, 2)`` (e.g. occupancy-grid cell centres).

    Raises:
        ConfigError: For wrong shapes or non-finite coordinates.
    """
    parts: list[FloatArray] = []
    if segments is not None:
        seg = np.asarray(segments, dtype=float)
        if seg.size == 0:
            seg = seg.reshape(0, 2, 2)
        if seg.ndim != 3 or seg.shape[1:] != (2, 2):
            raise ConfigError(f"segments must have shape (M, 2, 2), got {seg.shape}")
        parts.append(seg)
    for i, polygon in enumerate(polygons):
        vertices = np.asarray(polygon, dtype=float)
        if vertices.ndim != 2 or vertices.shape[1] != 2 or vertices.shape[0] < 1:
            raise ConfigError(f"polygon {i} must have shape (V, 2), got {vertices.shape}")
        parts.append(np.stack([vertices, np.roll(vertices, -1, axis=0)], axis=1))
    if points is not None:
        pts = np.asarray(points, dtype=float)
        if pts.size == 0:
            pts = pts.reshape(0, 2)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ConfigError(f"points must have shape (Q, 2), got {pts.shape}")
        parts.append(np.stack([pts, pts], axis=1))
    out = np.concatenate(parts, axis=0) if parts else np.zeros((0, 2, 2))
    if not np.all(np.isfinite(out)):
        raise ConfigError("obstacle coordinates must be finite")
    return out


def safe_flight_corridor(
    seeds: ArrayLike,
    *,
    segments: ArrayLike | None = None,
    polygons: Sequence[ArrayLike] = (),
    points: ArrayLike | None = None,
    n_halfspaces: int = 8,
    box_half_width: float = 5.0,
) -> FloatArray:
    """One convex polygon per seed that contains the seed and excludes every obstacle.

    Args:
        seeds: Seed points ``(S, 2)``, e.g. the positions of the previous (shifted) plan.
        segments: Wall segments ``(M, 2, 2)``.
        polygons: Obstacle polygons, each ``(V, 2)``.
        points: Occupied points ``(Q, 2)``.
        n_halfspaces: Rows per polygon (at least 4): up to ``n_halfspaces - 4`` obstacle
            halfspaces, then the four rows of the bounding box. Unused obstacle rows are the
            trivially satisfied ``[0, 0, 1]``.
        box_half_width: Half width [m] of the square box around each seed (before shrinking).

    Returns:
        Halfspaces ``(S, n_halfspaces, 3)`` with rows ``[a_x, a_y, b]``: a point ``p`` is in
        the polygon when ``a . p <= b`` for every row. Obstacle points satisfy
        ``a . p >= b`` for at least one row (they lie on the boundary or outside).

    Raises:
        ConfigError: For wrong shapes or arguments.
    """
    c = np.asarray(seeds, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2 or not np.all(np.isfinite(c)):
        raise ConfigError(f"seeds must be finite points of shape (S, 2), got {c.shape}")
    if not isinstance(n_halfspaces, int) or n_halfspaces < BOX_ROWS:
        raise ConfigError(f"n_halfspaces must be an integer >= {BOX_ROWS}, got {n_halfspaces!r}")
    if not (math.isfinite(box_half_width) and box_half_width > 0.0):
        raise ConfigError(f"box_half_width must be positive, got {box_half_width!r}")
    obstacles = obstacle_segments(segments=segments, polygons=polygons, points=points)
    n_seeds = c.shape[0]
    n_planes = n_halfspaces - BOX_ROWS
    out = np.zeros((n_seeds, n_halfspaces, 3))
    out[:, :, 2] = 1.0

    start = obstacles[:, 0, :]  # (M, 2)
    direction = obstacles[:, 1, :] - start  # (M, 2)
    length2 = np.einsum("mj,mj->m", direction, direction)
    safe_length2 = np.where(length2 > _EPS * _EPS, length2, 1.0)
    # Unit normal of each segment (for a seed lying exactly on it); (1, 0) for points.
    seg_normal = np.stack([-direction[:, 1], direction[:, 0]], axis=1)
    seg_normal_len = np.hypot(seg_normal[:, 0], seg_normal[:, 1])
    seg_normal = np.where(
        seg_normal_len[:, None] > _EPS,
        seg_normal / np.maximum(seg_normal_len, _EPS)[:, None],
        np.array([1.0, 0.0]),
    )

    # Remaining piece of obstacle m for seed s: parameters [t0, t1] on the segment.
    t0 = np.zeros((n_seeds, obstacles.shape[0]))
    t1 = np.ones((n_seeds, obstacles.shape[0]))
    # Pieces outside the initial box are excluded by it already.
    lo = c - box_half_width
    hi = c + box_half_width
    seg_lo = np.minimum(obstacles[:, 0, :], obstacles[:, 1, :])
    seg_hi = np.maximum(obstacles[:, 0, :], obstacles[:, 1, :])
    alive = np.all(
        (seg_hi[None, :, :] >= lo[:, None, :]) & (seg_lo[None, :, :] <= hi[:, None, :]), axis=2
    )
    rel = c[:, None, :] - start[None, :, :]  # (S, M, 2)
    proj = np.einsum("smj,mj->sm", rel, direction) / safe_length2
    rows = np.arange(n_seeds)

    def closest() -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:
        t = np.clip(proj, t0, t1)
        q = start[None, :, :] + t[:, :, None] * direction[None, :, :]
        d2 = np.sum((q - c[:, None, :]) ** 2, axis=2)
        d2 = np.where(alive, d2, np.inf)
        best = np.argmin(d2, axis=1) if d2.shape[1] else np.zeros(n_seeds, dtype=np.intp)
        if d2.shape[1] == 0:
            return np.full(n_seeds, np.inf), np.zeros((n_seeds, 2)), best
        return d2[rows, best], q[rows, best], best

    for j in range(n_planes):
        if obstacles.shape[0] == 0 or not np.any(alive):
            break
        d2, q, best = closest()
        active = np.isfinite(d2)
        diff = q - c
        dist = np.sqrt(np.where(active, d2, 0.0))
        normal = np.where(
            (dist > _EPS)[:, None], diff / np.maximum(dist, _EPS)[:, None], seg_normal[best]
        )
        b = np.einsum("sj,sj->s", normal, q)
        out[active, j, 0:2] = normal[active]
        out[active, j, 2] = b[active]
        # Clip every remaining piece to the open side a . p < b of the new halfspace.
        fa = np.einsum("sj,mj->sm", normal, start) - b[:, None]  # value at t = 0
        fd = np.einsum("sj,mj->sm", normal, direction)  # slope in t
        f0 = fa + fd * t0
        f1 = fa + fd * t1
        inside0 = f0 < -_EPS
        inside1 = f1 < -_EPS
        with np.errstate(divide="ignore", invalid="ignore"):
            t_cut = np.where(np.abs(fd) > 0.0, -fa / fd, 0.0)
        new_t0 = np.where(inside0, t0, np.where(inside1, t_cut, t0))
        new_t1 = np.where(inside1, t1, np.where(inside0, t_cut, t1))
        keep = (inside0 | inside1) & active[:, None]
        keep[rows[active], best[active]] = False
        alive &= keep | ~active[:, None]
        t0 = np.where(alive, new_t0, t0)
        t1 = np.where(alive, new_t1, t1)

    half = np.full(n_seeds, float(box_half_width))
    if obstacles.shape[0] and np.any(alive):
        d2, _, _ = closest()
        remaining = np.isfinite(d2)
        shrunk = np.sqrt(np.where(remaining, d2, 0.0)) / math.sqrt(2.0) * (1.0 - 1e-6)
        half = np.where(remaining, np.minimum(half, shrunk), half)
    box = out[:, n_planes:, :]
    box[:, 0] = np.column_stack([np.ones(n_seeds), np.zeros(n_seeds), c[:, 0] + half])
    box[:, 1] = np.column_stack([-np.ones(n_seeds), np.zeros(n_seeds), -(c[:, 0] - half)])
    box[:, 2] = np.column_stack([np.zeros(n_seeds), np.ones(n_seeds), c[:, 1] + half])
    box[:, 3] = np.column_stack([np.zeros(n_seeds), -np.ones(n_seeds), -(c[:, 1] - half)])
    return out
