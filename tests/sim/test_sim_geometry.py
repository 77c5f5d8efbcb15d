"""Wall geometry: distances and crossings against brute force, and the builders."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from heyrobot.errors import ConfigError
from heyrobot.robots.sim import WallSet, as_segments, box, polygon

coordinate = st.floats(-10.0, 10.0, allow_nan=False)
point = st.tuples(coordinate, coordinate)


@settings(max_examples=60, deadline=None)
@given(a=point, b=point, p=point)
def test_distance_matches_dense_sampling(
    a: tuple[float, float], b: tuple[float, float], p: tuple[float, float]
) -> None:
    if np.hypot(b[0] - a[0], b[1] - a[1]) < 1e-3:
        return
    walls = WallSet([[a, b]])
    s = np.linspace(0.0, 1.0, 20001)[:, None]
    samples = np.asarray(a) + s * (np.asarray(b) - np.asarray(a))
    brute = float(np.min(np.hypot(*(samples - p).T)))
    assert walls.distances(np.array([p]))[0, 0] == pytest.approx(brute, abs=2e-3)
    assert walls.point_distances(*p)[0] == pytest.approx(brute, abs=2e-3)


@settings(max_examples=60, deadline=None)
@given(a=point, b=point, p=point, q=point)
def test_crossing_matches_a_sign_test(
    a: tuple[float, float], b: tuple[float, float], p: tuple[float, float], q: tuple[float, float]
) -> None:
    if np.hypot(b[0] - a[0], b[1] - a[1]) < 1e-3:
        return

    def side(o: tuple[float, float], u: tuple[float, float], w: tuple[float, float]) -> float:
        return (u[0] - o[0]) * (w[1] - o[1]) - (u[1] - o[1]) * (w[0] - o[0])

    sides = (side(a, b, p), side(a, b, q), side(p, q, a), side(p, q, b))
    # An end point within rounding of the other segment's line is a touch, not a crossing
    # or a miss that floating point can decide (b = (0.5, -5e-243) against p, q on y = 0).
    assume(all(abs(value) > 1e-9 for value in sides))
    expected = sides[0] * sides[1] < 0 and sides[2] * sides[3] < 0
    got = WallSet([[a, b]]).crossed(np.array([p]), np.array([q]))[0]
    assert bool(got) == expected


def test_known_crossings() -> None:
    walls = WallSet(box((0.0, 0.0), (2.0, 2.0)))
    p0 = np.array([[0.0, 0.0], [0.0, 0.0], [0.5, 0.5]])
    p1 = np.array([[3.0, 0.0], [0.9, 0.0], [-0.5, -0.5]])
    assert walls.crossed(p0, p1).tolist() == [True, False, False]


def test_builders() -> None:
    assert polygon([(0, 0), (1, 0), (1, 1)]).shape == (3, 2, 2)
    assert polygon([(0, 0), (1, 0), (1, 1)], closed=False).shape == (2, 2, 2)
    sides = box((1.0, 2.0), (2.0, 4.0))
    assert sides.shape == (4, 2, 2)
    assert sides[:, :, 0].min() == 0.0 and sides[:, :, 1].max() == 4.0
    assert as_segments([]).shape == (0, 2, 2)
    with pytest.raises(ConfigError, match="shape"):
        as_segments([[0.0, 1.0]])
    with pytest.raises(ConfigError, match="length"):
        as_segments([[[1.0, 1.0], [1.0, 1.0]]])
    with pytest.raises(ConfigError, match="positive"):
        box((0.0, 0.0), (0.0, 1.0))
