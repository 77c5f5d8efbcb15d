"""Plane geometry for the simulator: wall segments, boxes, distances and crossings.

Walls are line segments stored as arrays of shape ``(M, 2, 2)``: ``walls[m, 0]`` is the start
and ``walls[m, 1]`` the end of segment ``m``. Every function here is vectorised over points and
segments.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

__all__ = ["WallSet", "as_segments", "box", "polygon"]

ComplexArray = NDArray[np.complex128]


def as_complex(points: NDArray[Any]) -> ComplexArray:
    """Points ``(n, 2)`` as complex numbers ``x + iy`` of shape ``(n,)`` (a view when possible)."""
    array = np.asarray(points)
    if np.iscomplexobj(array):
        same: ComplexArray = array.astype(np.complex128, copy=False).reshape(-1)
        return same
    flat = np.ascontiguousarray(array, dtype=np.float64)
    view: ComplexArray = flat.view(np.complex128).reshape(-1)
    return view


def as_points(z: ComplexArray) -> FloatArray:
    """Complex numbers ``(n,)`` back to points ``(n, 2)`` (a view when possible)."""
    flat = np.ascontiguousarray(z, dtype=np.complex128)
    points: FloatArray = flat.view(np.float64).reshape(-1, 2)
    return points


def as_segments(walls: ArrayLike) -> FloatArray:
    """Validate and copy wall segments into a float array of shape ``(M, 2, 2)``.

    Args:
        walls: Segments as nested sequences ``[[[x0, y0], [x1, y1]], ...]`` or an array.

    Returns:
        A new read-only float array of shape ``(M, 2, 2)``.

    Raises:
        ConfigError: If the shape is wrong, a value is not finite or a segment has no length.
    """
    array = np.array(walls, dtype=float, copy=True)
    if array.size == 0:
        array = array.reshape((0, 2, 2))
    if array.ndim != 3 or array.shape[1:] != (2, 2):
        raise ConfigError(
            f"walls must have shape (M, 2, 2) (M segments of start and end point), "
            f"got {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise ConfigError("wall coordinates must be finite numbers")
    lengths = np.hypot(*(array[:, 1] - array[:, 0]).T)
    if np.any(lengths <= 1e-9):
        raise ConfigError(
            f"wall segments must have a length; segments "
            f"{np.flatnonzero(lengths <= 1e-9).tolist()} are points"
        )
    array.setflags(write=False)
    return array


def polygon(points: Sequence[tuple[float, float]], *, closed: bool = True) -> FloatArray:
    """Segments joining consecutive ``points`` (and the last to the first if ``closed``).

    Args:
        points: At least two corner points ``(x, y)``.
        closed: Whether to add the segment from the last point back to the first.

    Returns:
        Segments of shape ``(M, 2, 2)``.

    Raises:
        ConfigError: If fewer than two points are given.
    """
    corners = np.asarray(points, dtype=float)
    if corners.ndim != 2 or corners.shape[1] != 2 or len(corners) < 2:
        raise ConfigError(f"a polygon needs at least two (x, y) points, got shape {corners.shape}")
    ends = np.roll(corners, -1, axis=0)
    segments = np.stack([corners, ends], axis=1)
    if not closed:
        segments = segments[:-1]
    return as_segments(segments)


def box(center: tuple[float, float], size: tuple[float, float]) -> FloatArray:
    """The four sides of an axis-aligned rectangle as segments ``(4, 2, 2)``.

    Args:
        center: Centre ``(x, y)`` [m].
        size: Width along x and depth along y [m], both positive.

    Raises:
        ConfigError: If a side length is not positive.
    """
    cx, cy = center
    w, h = size
    if not (w > 0.0 and h > 0.0):
        raise ConfigError(f"box sides must be positive, got size={size}")
    hw, hh = w / 2.0, h / 2.0
    return polygon([(cx - hw, cy - hh), (cx + hw, cy - hh), (cx + hw, cy + hh), (cx - hw, cy + hh)])


class WallSet:
    """Precomputed wall segments with vectorised distance and crossing queries."""

    def __init__(self, walls: ArrayLike) -> None:
        """Store the segments and their direction vectors.

        Args:
            walls: Segments of shape ``(M, 2, 2)``.
        """
        self.segments = as_segments(walls)
        start = self.segments[:, 0]
        direction = self.segments[:, 1] - self.segments[:, 0]
        self.ax: FloatArray = np.ascontiguousarray(start[:, 0])
        self.ay: FloatArray = np.ascontiguousarray(start[:, 1])
        self.dx: FloatArray = np.ascontiguousarray(direction[:, 0])
        self.dy: FloatArray = np.ascontiguousarray(direction[:, 1])
        self.inv_length2: FloatArray = 1.0 / (self.dx * self.dx + self.dy * self.dy)
        self.az: ComplexArray = self.ax + 1j * self.ay
        self.dz: ComplexArray = self.dx + 1j * self.dy

    def __len__(self) -> int:
        return int(self.segments.shape[0])

    def closest(self, points: NDArray[Any]) -> tuple[ComplexArray, FloatArray]:
        """Vectors from the closest wall points to ``points`` and their lengths.

        Args:
            points: Query points ``(n, 2)``, or ``(n,)`` complex numbers ``x + iy``.

        Returns:
            ``(c, dist)``, each ``(n, M)``: ``c[i, m]`` (complex ``x + iy``) points from the
            closest point of segment ``m`` to point ``i``; ``dist`` is its length.
        """
        z = as_complex(points)
        rel = z[:, None] - self.az
        t = (rel.real * self.dx + rel.imag * self.dy) * self.inv_length2
        np.maximum(t, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        rel -= t * self.dz
        return rel, np.abs(rel)

    def distances(self, points: FloatArray) -> FloatArray:
        """Distance from each point ``(n, 2)`` to each segment, shape ``(n, M)``."""
        return self.closest(points)[1]

    def point_distances(self, x: float, y: float) -> FloatArray:
        """Distance from one point to each segment, shape ``(M,)``."""
        rx = x - self.ax
        ry = y - self.ay
        t = (rx * self.dx + ry * self.dy) * self.inv_length2
        np.maximum(t, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        rx -= t * self.dx
        ry -= t * self.dy
        result: FloatArray = np.sqrt(rx * rx + ry * ry)
        return result

    def crossed(self, p0: FloatArray, p1: FloatArray) -> NDArray[np.bool_]:
        """Whether the straight move from ``p0[i]`` to ``p1[i]`` crosses any wall, shape ``(n,)``.

        Touching a wall's line without crossing it does not count.
        """
        if len(self) == 0:
            return np.zeros(p0.shape[0], dtype=bool)
        r0x = p0[:, 0, None] - self.ax
        r0y = p0[:, 1, None] - self.ay
        r1x = p1[:, 0, None] - self.ax
        r1y = p1[:, 1, None] - self.ay
        # Sides of the move's end points relative to the wall ...
        s0 = self.dx * r0y - self.dy * r0x
        s1 = self.dx * r1y - self.dy * r1x
        # ... and of the wall's end points relative to the move.
        mx = (p1[:, 0] - p0[:, 0])[:, None]
        my = (p1[:, 1] - p0[:, 1])[:, None]
        t0 = mx * -r0y + my * r0x
        t1 = mx * (self.dy - r0y) - my * (self.dx - r0x)
        hit = np.logical_and(s0 * s1 < 0.0, t0 * t1 < 0.0)
        result: NDArray[np.bool_] = np.any(hit, axis=1)
        return result
