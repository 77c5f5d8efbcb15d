"""An occupancy grid (``nav_msgs/OccupancyGrid``) as the wall segments the MPC's free-space
corridor uses.

:func:`grid_segments` traces the boundary between obstacle cells and the rest (free,
unknown unless ``unknown_is_obstacle``, and the outside of the map) along the grid lines,
merging each straight run into one segment, so a room's wall is a handful of segments
whatever the resolution. The work is numpy over the whole grid (done once per map, off the
control thread). :class:`SegmentIndex` buckets the segments into square tiles, so the
per-tick query, :meth:`SegmentIndex.near`, costs the same on a 10 m room and a 500 m
warehouse map: only the tiles around the robot are looked at.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError
from heyrobot.robots.ros2._msgs import OccupancyGrid

__all__ = ["SegmentIndex", "grid_segments", "map_yaw"]

MAX_RESOLUTION_M = 10.0
"""Coarsest map resolution accepted [m per cell]."""
MAX_COORDINATE_M = 1e5
"""Farthest map origin accepted [m]."""


def map_yaw(grid: OccupancyGrid) -> float:
    """The yaw of the map's origin pose [rad]."""
    q = grid.info.origin.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _runs(edges: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Runs of ``True`` along each row: ``(row, first column, one past the last)``."""
    padded = np.zeros((edges.shape[0], edges.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = edges
    change = np.diff(padded, axis=1)
    rows, starts = np.nonzero(change == 1)
    _, ends = np.nonzero(change == -1)
    return rows, starts, ends


def grid_segments(
    grid: OccupancyGrid,
    *,
    occupied_threshold: int = 65,
    unknown_is_obstacle: bool = False,
    max_cells: int = 16_000_000,
) -> FloatArray:
    """The boundary of the obstacle cells of ``grid`` as segments ``(M, 2, 2)`` in the
    grid's frame [m].

    Raises:
        ConfigError: If the grid is larger than ``max_cells``, its size does not match its
            data, or its resolution or origin is not a finite, sane value.
    """
    info = grid.info
    width, height = int(info.width), int(info.height)
    cells = width * height
    if cells > max_cells:
        raise ConfigError(f"map of {width} x {height} cells is larger than {max_cells} cells")
    if len(grid.data) != cells:
        raise ConfigError(f"map data has {len(grid.data)} cells, {width} x {height} announced")
    resolution = float(info.resolution)
    if not (math.isfinite(resolution) and 0.0 < resolution <= MAX_RESOLUTION_M):
        raise ConfigError(f"map resolution must be in (0, {MAX_RESOLUTION_M}] m, got {resolution}")
    o = info.origin
    values = (
        o.position.x,
        o.position.y,
        o.orientation.x,
        o.orientation.y,
        o.orientation.z,
        o.orientation.w,
    )
    if (
        not all(math.isfinite(v) for v in values)
        or max(abs(o.position.x), abs(o.position.y)) > MAX_COORDINATE_M
    ):
        raise ConfigError("map origin must be finite and within 100 km")
    if cells == 0:
        return np.zeros((0, 2, 2))
    data = np.asarray(grid.data, dtype=np.int8).reshape(height, width)
    occupied = data >= occupied_threshold
    if unknown_is_obstacle:
        occupied |= data < 0
    padded = np.zeros((height + 2, width + 2), dtype=bool)
    padded[1:-1, 1:-1] = occupied
    horizontal = padded[1:, 1:-1] != padded[:-1, 1:-1]  # (height + 1, width): y = row
    vertical = padded[1:-1, 1:] != padded[1:-1, :-1]  # (height, width + 1): x = column
    hr, hs, he = _runs(horizontal)
    vc, vs, ve = _runs(vertical.T)
    local = (
        np.concatenate(
            [
                np.stack([np.stack([hs, hr], 1), np.stack([he, hr], 1)], 1),
                np.stack([np.stack([vc, vs], 1), np.stack([vc, ve], 1)], 1),
            ]
        ).astype(float)
        * resolution
    )
    yaw = map_yaw(grid)
    c, s = math.cos(yaw), math.sin(yaw)
    world: FloatArray = np.empty_like(local)
    world[..., 0] = o.position.x + c * local[..., 0] - s * local[..., 1]
    world[..., 1] = o.position.y + s * local[..., 0] + c * local[..., 1]
    return world


class SegmentIndex:
    """Wall segments bucketed into square tiles for quick "what is near the robot" queries.

    Args:
        segments: Segments ``(M, 2, 2)``.
        tile_m: The tile size [m].
    """

    def __init__(self, segments: FloatArray, *, tile_m: float = 2.0) -> None:
        self.segments = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
        self._tile = float(tile_m)
        lo = np.floor(self.segments.min(axis=1) / self._tile).astype(np.int64)
        hi = np.floor(self.segments.max(axis=1) / self._tile).astype(np.int64)
        buckets: dict[tuple[int, int], list[int]] = {}
        for k, (x0, y0, x1, y1) in enumerate(np.hstack([lo, hi]).tolist()):
            for ix in range(x0, x1 + 1):
                for iy in range(y0, y1 + 1):
                    buckets.setdefault((ix, iy), []).append(k)
        self._buckets = {key: np.array(v, dtype=np.intp) for key, v in buckets.items()}

    def __len__(self) -> int:
        return len(self.segments)

    def near(self, x: float, y: float, radius: float, max_count: int) -> FloatArray:
        """The segments within ``radius`` of ``(x, y)``, the nearest ``max_count`` of them,
        nearest first."""
        if not len(self.segments) or max_count <= 0:
            return np.zeros((0, 2, 2))
        t = self._tile
        ix0, ix1 = math.floor((x - radius) / t), math.floor((x + radius) / t)
        iy0, iy1 = math.floor((y - radius) / t), math.floor((y + radius) / t)
        found = [
            self._buckets[(ix, iy)]
            for ix in range(ix0, ix1 + 1)
            for iy in range(iy0, iy1 + 1)
            if (ix, iy) in self._buckets
        ]
        if not found:
            return np.zeros((0, 2, 2))
        candidates = np.unique(np.concatenate(found))
        seg = self.segments[candidates]
        a, b = seg[:, 0], seg[:, 1]
        ab = b - a
        length2 = np.einsum("ij,ij->i", ab, ab)
        p = np.array([x, y])
        t_on = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(length2 > 0, length2, 1.0), 0, 1)
        closest = a + ab * t_on[:, None]
        distance = np.hypot(closest[:, 0] - x, closest[:, 1] - y)
        keep = np.nonzero(distance <= radius)[0]
        order = keep[np.argsort(distance[keep], kind="stable")][:max_count]
        near: FloatArray = seg[order]
        return near
