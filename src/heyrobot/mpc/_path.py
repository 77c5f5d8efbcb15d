"""Reference paths as polylines parameterised by arc length.

The MPC carries the progress ``s`` along the path as a fifth state (``s' = v``). Each stage
receives one segment of the polyline as parameters ``(q_x, q_y, t_x, t_y, heading)``: the
reference point at progress ``s`` is ``q + t s`` (``t`` the unit tangent of the segment) and
the reference heading is the segment's heading. The segment of a stage is the one that holds
the stage's progress in the warm start, so a new path (or a different window of an old one)
is only new parameter values and never a rebuild.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heyrobot.errors import SolverError

__all__ = ["Polyline", "SEGMENT_WIDTH"]

FloatArray = NDArray[np.float64]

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
        return cls(points=pts, arc=arc, tangents=tangents, headings=headings)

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
        p = np.asarray(point, dtype=float).reshape(2)
        start = self.points[:-1]
        seg_len = np.diff(self.arc)
        low = np.zeros_like(seg_len)
        high = seg_len
        if s_hint is not None:
            # Only the stretch from 2 m behind to 10 m ahead of the hint is searched.
            low = np.maximum(low, s_hint - 2.0 - self.arc[:-1])
            high = np.minimum(high, s_hint + 10.0 - self.arc[:-1])
            if not np.any(low <= high):
                low, high = np.zeros_like(seg_len), seg_len
        valid = low <= high
        rel = p - start
        along = np.clip(np.einsum("ij,ij->i", rel, self.tangents), low, np.maximum(low, high))
        closest = start + along[:, None] * self.tangents
        dist = np.where(valid, np.sum((closest - p) ** 2, axis=1), np.inf)
        i = int(np.argmin(dist))
        return float(self.arc[i] + along[i])

    def stage_segments(self, s: FloatArray, out: FloatArray | None = None) -> FloatArray:
        """Segment parameters ``(q_x, q_y, t_x, t_y, heading)`` for progress values ``s``.

        Progress before the start or beyond the end uses the first or last segment,
        extended as a straight line.

        Args:
            s: Progress per stage, shape ``(S,)``.
            out: Optional array ``(S, 5)`` to write into.
        """
        sv = np.asarray(s, dtype=float).reshape(-1)
        idx = np.clip(np.searchsorted(self.arc, sv, side="right") - 1, 0, len(self.tangents) - 1)
        t = self.tangents[idx]
        q = self.points[idx] - t * self.arc[idx][:, None]
        result = np.empty((sv.shape[0], SEGMENT_WIDTH)) if out is None else out
        result[:, 0:2] = q
        result[:, 2:4] = t
        result[:, 4] = self.headings[idx]
        return result

    def point_at(self, s: FloatArray) -> FloatArray:
        """Positions ``(S, 2)`` at progress values ``s`` (extended linearly at the ends)."""
        seg = self.stage_segments(np.asarray(s, dtype=float).reshape(-1))
        sv = np.asarray(s, dtype=float).reshape(-1, 1)
        out: FloatArray = seg[:, 0:2] + seg[:, 2:4] * sv
        return out
