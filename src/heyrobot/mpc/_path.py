"""Reference paths as polylines parameterised by arc length.

The MPC carries the progress ``s`` along the path as a fifth state (``s' = v``). Each stage
receives one segment of the polyline as parameters ``(q_x, q_y, t_x, t_y, heading)``: the
reference point at progress ``s`` is ``q + t s`` (``t`` the unit tangent of the segment) and
the reference heading is the segment's heading. The segment of a stage is the one that holds
the stage's progress in the warm start, so a new path (or a different window of an old one)
is only new parameter values and never a rebuild.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import SolverError

__all__ = ["SEGMENT_WIDTH", "Polyline", "reference_polyline"]


SEGMENT_WIDTH = 5
"""Parameters per stage describing its path segment: ``q_x, q_y, t_x, t_y, heading``."""


@dataclass(frozen=True, eq=False)
class Polyline:
    """A polyline with cumulative arc length, its segments' tangents and headings."""

    points: FloatArray
    """Way-points without repeated neighbours, shape ``(P, 2)``."""
    arc: FloatArray
    """Arc length at each way-point, shape ``(P,)``, starting at 0."""
    tangents: FloatArray
    """Unit tangent of each segment, shape ``(P - 1, 2)``."""
    headings: FloatArray
    """Heading of each segment [rad], shape ``(P - 1,)``."""
    table: FloatArray
    """Per segment ``(q_x, q_y, t_x, t_y, heading)`` with ``point(s) = q + t s``."""
    _rows: list[tuple[float, ...]] = field(init=False, repr=False)
    _arc_list: list[float] = field(init=False, repr=False)

    @classmethod
    def from_points(cls, points: FloatArray) -> Polyline:
        """Build from way-points ``(P, 2)``; repeated consecutive points are dropped.

        Raises:
            SolverError: If fewer than two distinct points remain.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if pts.shape[0] >= 2:
            step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            keep = np.concatenate(([True], step > 1e-9))
            pts = pts[keep]
        if pts.shape[0] < 2:
            raise SolverError("a reference path needs at least two distinct way-points")
        delta = np.diff(pts, axis=0)
        length = np.linalg.norm(delta, axis=1)
        tangents = delta / length[:, None]
        arc = np.concatenate(([0.0], np.cumsum(length)))
        headings = np.arctan2(tangents[:, 1], tangents[:, 0])
        table = np.column_stack([pts[:-1] - tangents * arc[:-1, None], tangents, headings])
        return cls(points=pts, arc=arc, tangents=tangents, headings=headings, table=table)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_rows", [tuple(map(float, row)) for row in self.table])
        object.__setattr__(self, "_arc_list", [float(a) for a in self.arc])

    @classmethod
    def ray(cls, origin: FloatArray, heading: float, length: float = 100.0) -> Polyline:
        """A straight two-point path from ``origin`` along ``heading``."""
        o = np.asarray(origin, dtype=float).reshape(2)
        end = o + length * np.array([np.cos(heading), np.sin(heading)])
        return cls.from_points(np.stack([o, end]))

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(self.arc[-1])

    def project(self, point: FloatArray, s_hint: float | None = None) -> float:
        """Arc length of the point of the path closest to ``point``.

        Args:
            point: A position ``(2,)``.
            s_hint: Progress expected now (from the previous tick). When given, only the
                stretch from 2 m behind to 10 m ahead of it is searched, so a path that
                passes near itself does not make the progress jump.
        """
        px, py = float(point[0]), float(point[1])
        arc = self.arc
        first, last = 0, arc.shape[0] - 1
        lo, hi = -math.inf, math.inf
        if s_hint is not None:
            # Only the stretch from 2 m behind to 10 m ahead of the hint is searched.
            lo, hi = s_hint - 2.0, s_hint + 10.0
            first = min(max(bisect.bisect_right(self._arc_list, lo) - 1, 0), last - 1)
            last = min(max(bisect.bisect_left(self._arc_list, hi), first + 1), last)
        if last - first <= 8:
            # Few segments: plain Python is faster than numpy's per-call overhead.
            best_d2, best_s = math.inf, 0.0
            for i in range(first, last):
                qx, qy, tx, ty, _ = self._rows[i]
                a0, a1 = self._arc_list[i], self._arc_list[i + 1]
                s_on = qx * tx + qy * ty  # arc length of q projected (q + t s form)
                s_i = (px * tx + py * ty) - s_on
                s_i = min(max(s_i, a0, lo), a1, hi) if lo <= a1 and hi >= a0 else a0
                ex, ey = qx + tx * s_i - px, qy + ty * s_i - py
                d2 = ex * ex + ey * ey
                if d2 < best_d2:
                    best_d2, best_s = d2, s_i
            return best_s
        start = self.points[first:last]
        tangent = self.tangents[first:last]
        base = arc[first:last]
        rel_x = px - start[:, 0]
        rel_y = py - start[:, 1]
        along = rel_x * tangent[:, 0] + rel_y * tangent[:, 1]
        along = np.minimum(
            np.maximum(along, np.maximum(lo - base, 0.0)),
            np.minimum(hi - base, arc[first + 1 : last + 1] - base),
        )
        dx = rel_x - along * tangent[:, 0]
        dy = rel_y - along * tangent[:, 1]
        i = int(np.argmin(dx * dx + dy * dy))
        return float(base[i] + along[i])

    def stage_segments(self, s: FloatArray, out: FloatArray | None = None) -> FloatArray:
        """Segment parameters ``(q_x, q_y, t_x, t_y, heading)`` for progress values ``s``.

        Progress before the start or beyond the end uses the first or last segment,
        extended as a straight line.

        Args:
            s: Progress per stage, shape ``(S,)``.
            out: Optional array ``(S, 5)`` to write into.
        """
        idx = np.searchsorted(self.arc[1:-1], s, side="right")
        result: FloatArray = self.table[idx]
        if out is None:
            return result
        out[:] = result
        return out

    def point_at(self, s: FloatArray) -> FloatArray:
        """Positions ``(S, 2)`` at progress values ``s`` (extended linearly at the ends)."""
        seg = self.stage_segments(np.asarray(s, dtype=float).reshape(-1))
        sv = np.asarray(s, dtype=float).reshape(-1, 1)
        out: FloatArray = seg[:, 0:2] + seg[:, 2:4] * sv
        return out


def reference_polyline(
    x0: FloatArray,
    path: FloatArray | None,
    goal: FloatArray | tuple[float, float] | None,
    last_points: FloatArray | None,
    last: Polyline | None,
) -> tuple[Polyline, FloatArray | None, bool]:
    """The reference of a tick: ``path`` as a polyline (``last`` again when the path is the
    one it was made from, ``last_points``), else a straight line from the robot to ``goal``,
    else a ray along the robot's heading.

    Returns:
        The polyline, the path points it was made from (``None`` without a path) and whether
        it is ``last``.
    """
    if path is not None:
        same = last_points is not None and (
            last_points is path
            or (last_points.shape == path.shape and np.array_equal(last_points, path))
        )
        if same and last is not None:
            return last, last_points, True
        return Polyline.from_points(path), path, False
    if goal is not None:
        target = np.asarray(goal)
        if float(np.hypot(*(target - x0[:2]))) > 1e-3:
            return Polyline.from_points(np.stack([x0[:2], target])), None, False
    return Polyline.ray(x0[:2], float(x0[2])), None, False
