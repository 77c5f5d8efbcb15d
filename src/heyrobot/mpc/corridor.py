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

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

__all__ = ["BOX_ROWS", "corridor_polygon", "obstacle_segments", "safe_flight_corridor"]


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
    clearance: float = 0.0,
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
        clearance: The clearance the consumer subtracts from every row's ``b`` (the MPC
            subtracts ``MPCConfig.wall_clearance``). The box is not an obstacle, so its rows
            are pushed out by it; a shrinking box then keeps the centre within
            ``d - clearance`` of the seed (``d`` the distance to the closest remaining piece),
            so a disc of radius ``clearance`` around any point of the shrunk polygon is clear
            of every obstacle. With 0 (the default), the polygon itself excludes every
            obstacle point.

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
    if not (math.isfinite(clearance) and clearance >= 0.0):
        raise ConfigError(f"clearance must be >= 0, got {clearance!r}")
    obstacles = obstacle_segments(segments=segments, polygons=polygons, points=points)
    n_seeds = c.shape[0]
    n_planes = n_halfspaces - BOX_ROWS
    if n_seeds == 1:  # one polygon: the same arithmetic on floats, without numpy's overhead
        row = _one_polygon(
            float(c[0, 0]), float(c[0, 1]), obstacles, n_planes, float(box_half_width), clearance
        )
        return np.array([row], dtype=float)
    out = np.zeros((n_seeds, n_halfspaces, 3))
    out[:, :n_planes, 2] = 1.0
    cx = c[:, 0:1]  # (S, 1)
    cy = c[:, 1:2]
    half = np.full(n_seeds, float(box_half_width))

    if obstacles.shape[0]:
        ax = obstacles[:, 0, 0]
        ay = obstacles[:, 0, 1]
        dx = obstacles[:, 1, 0] - ax
        dy = obstacles[:, 1, 1] - ay
        length2 = dx * dx + dy * dy
        point_like = length2 <= _EPS * _EPS
        # Normal of each segment, for a seed lying exactly on it; (1, 0) for points.
        seg_len = np.sqrt(length2)
        nlen = np.where(point_like, 1.0, seg_len)
        seg_nx = np.where(point_like, 1.0, -dy / nlen)
        seg_ny = np.where(point_like, 0.0, dx / nlen)
        # Pieces wholly outside the initial box (grown by the clearance) are excluded by it.
        w = float(box_half_width) + clearance  # centres stay within box_half_width
        alive = (
            (np.maximum(ax, ax + dx) >= cx - w)
            & (np.minimum(ax, ax + dx) <= cx + w)
            & (np.maximum(ay, ay + dy) >= cy - w)
            & (np.minimum(ay, ay + dy) <= cy + w)
        )  # (S, M)
        # The remaining piece of obstacle m for seed s is [t0, t1] on the segment.
        t0 = np.zeros(alive.shape)
        t1 = np.ones(alive.shape)
        proj = ((cx - ax) * dx + (cy - ay) * dy) / np.where(point_like, 1.0, length2)
        rows = np.arange(n_seeds)

        def closest() -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.intp]]:
            t = np.minimum(np.maximum(proj, t0), t1)
            ex = ax + t * dx - cx
            ey = ay + t * dy - cy
            d2 = np.where(alive, ex * ex + ey * ey, np.inf)
            best = np.argmin(d2, axis=1)
            return d2[rows, best], ex[rows, best], ey[rows, best], best

        for j in range(n_planes):
            if not alive.any():
                break
            d2, ex, ey, best = closest()
            active = d2 < np.inf
            dist = np.sqrt(np.where(active, d2, 1.0))
            on_it = dist <= _EPS
            dist = np.where(on_it, 1.0, dist)
            nx = np.where(on_it, seg_nx[best], ex / dist)
            ny = np.where(on_it, seg_ny[best], ey / dist)
            b = nx * (ex + c[:, 0]) + ny * (ey + c[:, 1])
            out[active, j, 0] = nx[active]
            out[active, j, 1] = ny[active]
            out[active, j, 2] = b[active]
            # Keep of every piece only its part on the open side a . p < b.
            fa = nx[:, None] * ax + ny[:, None] * ay - b[:, None]  # value at t = 0
            fd = nx[:, None] * dx + ny[:, None] * dy  # slope in t
            f0 = fa + fd * t0
            f1 = fa + fd * t1
            in0 = f0 < -_EPS
            in1 = f1 < -_EPS
            # Cut where exactly one end is inside (then the slope is not zero).
            cut0 = in1 & ~in0
            cut1 = in0 & ~in1
            with np.errstate(divide="ignore", invalid="ignore"):
                t_cut = -fa / np.where(cut0 | cut1, fd, 1.0)
            t0 = np.where(cut0, t_cut, t0)
            t1 = np.where(cut1, t_cut, t1)
            keep = in0 | in1
            keep[rows, best] = False  # the piece that defined the plane is excluded
            alive &= keep | ~active[:, None]

        if alive.any():
            d2, _, _, _ = closest()
            remaining = d2 < np.inf
            reach = np.maximum(np.sqrt(np.where(remaining, d2, 0.0)) - clearance, 0.0)
            shrunk = reach / math.sqrt(2.0) * (1.0 - 1e-6)
            half = np.where(remaining, np.minimum(half, shrunk), half)
    half = half + clearance

    box = out[:, n_planes:, :]
    box[:, 0, 0] = 1.0
    box[:, 1, 0] = -1.0
    box[:, 2, 1] = 1.0
    box[:, 3, 1] = -1.0
    box[:, 0, 2] = c[:, 0] + half
    box[:, 1, 2] = half - c[:, 0]
    box[:, 2, 2] = c[:, 1] + half
    box[:, 3, 2] = half - c[:, 1]
    return out


def _one_polygon(
    cx: float,
    cy: float,
    obstacles: FloatArray,
    n_planes: int,
    box_half_width: float,
    clearance: float,
) -> list[list[float]]:
    """The rows of one seed's polygon: :func:`safe_flight_corridor`'s arithmetic, operation
    for operation (so the same floats), on Python floats: for one seed numpy's per-call
    overhead outweighs its loops."""
    rows = [[0.0, 0.0, 1.0] for _ in range(n_planes)]
    half = box_half_width
    w = box_half_width + clearance
    x_lo, x_hi, y_lo, y_hi = cx - w, cx + w, cy - w, cy + w
    pieces = []  # [ax, ay, dx, dy, normal x, normal y, projection, t0, t1]
    eps2 = _EPS * _EPS
    # max(p, q) and min(p, q) below are written out as conditionals, with their ties.
    for (ax, ay), (bx, by) in obstacles.tolist():
        dx = bx - ax
        dy = by - ay
        ex = ax + dx
        ey = ay + dy
        if (
            (ex if ex > ax else ax) < x_lo
            or (ex if ex < ax else ax) > x_hi
            or (ey if ey > ay else ay) < y_lo
            or (ey if ey < ay else ay) > y_hi
        ):
            continue  # wholly outside the initial box
        length2 = dx * dx + dy * dy
        if length2 <= eps2:
            pieces.append(
                [ax, ay, dx, dy, 1.0, 0.0, ((cx - ax) * dx + (cy - ay) * dy) / 1.0, 0.0, 1.0]
            )
        else:
            seg_len = math.sqrt(length2)
            proj = ((cx - ax) * dx + (cy - ay) * dy) / length2
            pieces.append([ax, ay, dx, dy, -dy / seg_len, dx / seg_len, proj, 0.0, 1.0])

    def closest() -> tuple[float, float, float, list[float]]:
        best: list[float] = pieces[0]
        bd2 = math.inf
        bex = bey = 0.0
        for piece in pieces:  # in index order: the first of equals, as argmin
            ax, ay, dx, dy, _, _, proj, t0, t1 = piece
            t = t0 if t0 > proj else proj
            t = t1 if t1 < t else t
            ex = ax + t * dx - cx
            ey = ay + t * dy - cy
            d2 = ex * ex + ey * ey
            if d2 < bd2:
                best, bd2, bex, bey = piece, d2, ex, ey
        return bd2, bex, bey, best

    for j in range(n_planes):
        if not pieces:
            break
        d2, ex, ey, best = closest()
        dist = math.sqrt(d2)
        if dist <= _EPS:
            nx, ny = best[4], best[5]
        else:
            nx, ny = ex / dist, ey / dist
        b = nx * (ex + cx) + ny * (ey + cy)
        rows[j] = [nx, ny, b]
        kept = []
        for piece in pieces:
            if piece is best:
                continue  # the piece that defined the plane is excluded
            ax, ay, dx, dy, _, _, _, t0, t1 = piece
            fa = nx * ax + ny * ay - b
            fd = nx * dx + ny * dy
            in0 = fa + fd * t0 < -_EPS
            in1 = fa + fd * t1 < -_EPS
            if in1 and not in0:
                piece[7] = -fa / fd
            elif in0 and not in1:
                piece[8] = -fa / fd
            if in0 or in1:
                kept.append(piece)
        pieces = kept
    if pieces:
        d2, _, _, _ = closest()
        reach = math.sqrt(d2) - clearance
        reach = 0.0 if 0.0 > reach else reach
        shrunk = reach / math.sqrt(2.0) * (1.0 - 1e-6)
        half = shrunk if shrunk < half else half
    half = half + clearance
    rows += [[1.0, 0.0, cx + half], [-1.0, 0.0, half - cx], [0.0, 1.0, cy + half]]
    rows.append([0.0, -1.0, half - cy])
    return rows


def corridor_polygon(halfspaces: FloatArray, center: FloatArray, span: float = 12.0) -> FloatArray:
    """The free-space polygon ``a . p <= b`` of one stage, clipped to a square around ``center``.

    Returns the closed polygon's vertices ``(k, 2)`` (empty when the region is empty).
    """
    cx, cy = float(center[0]), float(center[1])
    poly = [
        (cx - span, cy - span),
        (cx + span, cy - span),
        (cx + span, cy + span),
        (cx - span, cy + span),
    ]
    for ax, ay, b in np.asarray(halfspaces, dtype=float):
        if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(b)):
            continue
        if abs(ax) + abs(ay) < 1e-12:
            continue
        out: list[tuple[float, float]] = []
        for i, p in enumerate(poly):
            q = poly[(i + 1) % len(poly)]
            fp = ax * p[0] + ay * p[1] - b
            fq = ax * q[0] + ay * q[1] - b
            if fp <= 0:
                out.append(p)
            if (fp <= 0) != (fq <= 0):
                s = fp / (fp - fq)
                out.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
        poly = out
        if not poly:
            return np.zeros((0, 2))
    return np.array(poly + poly[:1], dtype=float)
