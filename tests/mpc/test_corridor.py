"""Safe flight corridor geometry: the polygon contains its seed and excludes every obstacle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from heyrobot.errors import ConfigError
from heyrobot.mpc import safe_flight_corridor
from heyrobot.mpc.corridor import BOX_ROWS, obstacle_segments

FloatArray = NDArray[np.float64]


def _sample_segments(segments: FloatArray, per_segment: int = 25) -> FloatArray:
    t = np.linspace(0.0, 1.0, per_segment)[None, :, None]
    points = segments[:, :1, :] + t * (segments[:, 1:, :] - segments[:, :1, :])
    return points.reshape(-1, 2)


def _segment_distances(points: FloatArray, segments: FloatArray) -> FloatArray:
    """Exact distances (P, M) from points to segments."""
    a = segments[None, :, 0, :]
    d = segments[None, :, 1, :] - a
    rel = points[:, None, :] - a
    length2 = np.maximum(np.sum(d * d, axis=2), 1e-18)
    t = np.clip(np.sum(rel * d, axis=2) / length2, 0.0, 1.0)
    out: FloatArray = np.linalg.norm(rel - t[:, :, None] * d, axis=2)
    return out


def _outside_or_on_boundary(polygon: FloatArray, points: FloatArray) -> NDArray[np.bool_]:
    values = points @ polygon[:, :2].T - polygon[:, 2]
    return np.max(values, axis=1) >= -1e-7


def _inside(polygon: FloatArray, point: FloatArray) -> bool:
    return bool(np.all(polygon[:, :2] @ point <= polygon[:, 2] + 1e-9))


def test_corridor_between_two_walls_is_bounded_by_them() -> None:
    walls = np.array([[[-5.0, -2.0], [30.0, -2.0]], [[-5.0, 3.0], [30.0, 3.0]]])
    seeds = np.array([[0.0, 0.0], [4.0, 1.0]])
    hs = safe_flight_corridor(seeds, segments=walls, n_halfspaces=6, box_half_width=5.0)
    assert hs.shape == (2, 6, 3)
    np.testing.assert_allclose(hs[0, 0], [0.0, -1.0, 2.0], atol=1e-12)  # y >= -2
    np.testing.assert_allclose(hs[0, 1], [0.0, 1.0, 3.0], atol=1e-12)  # y <= 3
    np.testing.assert_allclose(hs[1, 0], [0.0, 1.0, 3.0], atol=1e-12)  # closer wall first
    # The box rows close the polygon around each seed.
    np.testing.assert_allclose(hs[0, 2:, 2], [5.0, 5.0, 5.0, 5.0])
    np.testing.assert_allclose(np.linalg.norm(hs[:, :, :2], axis=2), 1.0)


def test_unused_rows_are_trivially_satisfied() -> None:
    hs = safe_flight_corridor(np.array([[1.0, 1.0]]), points=np.array([[3.0, 1.0]]))
    assert hs.shape == (1, 8, 3)
    np.testing.assert_allclose(hs[0, 0], [1.0, 0.0, 3.0])
    for row in hs[0, 1 : 8 - BOX_ROWS]:
        np.testing.assert_array_equal(row, [0.0, 0.0, 1.0])


def test_box_shrinks_when_the_halfspace_budget_is_spent() -> None:
    angles = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)
    ring = 2.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    hs = safe_flight_corridor(np.zeros((1, 2)), points=ring, n_halfspaces=5)
    assert np.all(_outside_or_on_boundary(hs[0], ring))
    assert _inside(hs[0], np.zeros(2))
    assert hs[0, -1, 2] < 2.0 / np.sqrt(2.0)


def test_polygon_obstacle_is_excluded() -> None:
    square = np.array([[2.0, -1.0], [4.0, -1.0], [4.0, 1.0], [2.0, 1.0]])
    hs = safe_flight_corridor(np.array([[0.0, 0.0]]), polygons=[square])
    edges = obstacle_segments(polygons=[square])
    assert edges.shape == (4, 2, 2)
    assert np.all(_outside_or_on_boundary(hs[0], _sample_segments(edges)))
    assert _inside(hs[0], np.array([1.9, 0.0]))


def test_no_obstacles_gives_the_box() -> None:
    hs = safe_flight_corridor(np.array([[1.0, 2.0]]), n_halfspaces=4, box_half_width=3.0)
    np.testing.assert_allclose(
        hs[0], [[1, 0, 4.0], [-1, 0, 2.0], [0, 1, 5.0], [0, -1, 1.0]], atol=1e-12
    )


def test_invalid_arguments_raise() -> None:
    with pytest.raises(ConfigError, match="seeds"):
        safe_flight_corridor(np.zeros(2))
    with pytest.raises(ConfigError, match="n_halfspaces"):
        safe_flight_corridor(np.zeros((1, 2)), n_halfspaces=3)
    with pytest.raises(ConfigError, match="segments"):
        safe_flight_corridor(np.zeros((1, 2)), segments=np.zeros((2, 2)))


coordinate = st.floats(-6.0, 6.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    seeds=st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=4),
    segments=st.lists(
        st.tuples(coordinate, coordinate, coordinate, coordinate), min_size=0, max_size=8
    ),
    points=st.lists(st.tuples(coordinate, coordinate), min_size=0, max_size=10),
    n_halfspaces=st.integers(4, 10),
)
def test_polygon_contains_seed_and_excludes_every_obstacle_point(
    seeds: list[tuple[float, float]],
    segments: list[tuple[float, float, float, float]],
    points: list[tuple[float, float]],
    n_halfspaces: int,
) -> None:
    seg = np.array(segments, dtype=float).reshape(-1, 2, 2)
    pts = np.array(points, dtype=float).reshape(-1, 2)
    c = np.array(seeds, dtype=float)
    obstacles = np.vstack([_sample_segments(seg), pts]) if seg.size else pts
    # Seeds must be in free space for a polygon around them to exist.
    if obstacles.size:
        clear = np.min(np.linalg.norm(c[:, None, :] - obstacles[None], axis=2), axis=1) > 1e-3
        c = c[clear]
    if c.shape[0] == 0:
        c = np.array([[100.0, 100.0]])
    hs = safe_flight_corridor(c, segments=seg, points=pts, n_halfspaces=n_halfspaces)
    assert hs.shape == (c.shape[0], n_halfspaces, 3)
    for polygon, seed in zip(hs, c, strict=True):
        assert _inside(polygon, seed)
        if obstacles.size:
            assert np.all(_outside_or_on_boundary(polygon, obstacles))


@settings(max_examples=30, deadline=None)
@given(
    segments=st.lists(
        st.tuples(coordinate, coordinate, coordinate, coordinate), min_size=1, max_size=8
    ),
    n_halfspaces=st.integers(4, 8),
    clearance=st.floats(0.05, 0.6),
)
def test_with_clearance_every_centre_of_the_shrunk_polygon_keeps_it(
    segments: list[tuple[float, float, float, float]], n_halfspaces: int, clearance: float
) -> None:
    seg = np.array(segments, dtype=float).reshape(-1, 2, 2)
    rng = np.random.default_rng(0)
    candidates = rng.uniform(-7.0, 7.0, size=(200, 2))
    gap = np.min(_segment_distances(candidates, seg), axis=1)
    seeds = candidates[gap > clearance + 0.05][:3]
    if seeds.shape[0] == 0:
        return
    hs = safe_flight_corridor(
        seeds, segments=seg, n_halfspaces=n_halfspaces, box_half_width=3.0, clearance=clearance
    )
    for polygon, seed in zip(hs, seeds, strict=True):
        shrunk = polygon.copy()
        shrunk[:, 2] -= clearance  # what the MPC keeps the robot's centre in
        assert _inside(shrunk, seed)
        samples = seed + rng.uniform(-3.0, 3.0, size=(400, 2))
        inside = np.all(samples @ shrunk[:, :2].T <= shrunk[:, 2], axis=1)
        if inside.any():
            assert np.min(_segment_distances(samples[inside], seg)) >= clearance - 1e-6
