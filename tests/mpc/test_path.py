"""Polyline paths: arc length, projection and per-stage segment parameters."""

from __future__ import annotations

import numpy as np
import pytest

from heyrobot.errors import SolverError
from heyrobot.mpc import Polyline


def test_arc_length_projection_and_segments() -> None:
    line = Polyline.from_points(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 0.0], [3.0, 4.0]]))
    np.testing.assert_allclose(line.arc, [0.0, 3.0, 7.0])
    assert line.length == pytest.approx(7.0)
    assert line.project(np.array([1.0, 0.5])) == pytest.approx(1.0)
    assert line.project(np.array([3.5, 2.0])) == pytest.approx(5.0)
    seg = line.stage_segments(np.array([1.0, 5.0, 9.0]))
    # point(s) = q + t s lies on the polyline; the heading is the segment's.
    np.testing.assert_allclose(
        seg[:, 0:2] + seg[:, 2:4] * np.array([[1.0], [5.0], [9.0]]),
        [[1.0, 0.0], [3.0, 2.0], [3.0, 6.0]],
    )
    np.testing.assert_allclose(seg[:, 4], [0.0, np.pi / 2, np.pi / 2])
    np.testing.assert_allclose(line.point_at(np.array([-1.0])), [[-1.0, 0.0]])


def test_projection_hint_keeps_progress_local() -> None:
    # A hairpin: the far leg passes close to the start.
    hairpin = Polyline.from_points(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 0.4], [0.0, 0.4]]))
    point = np.array([1.0, 0.25])
    assert hairpin.project(point) == pytest.approx(19.4)
    assert hairpin.project(point, s_hint=1.0) == pytest.approx(1.0)


def test_degenerate_paths_are_rejected() -> None:
    with pytest.raises(SolverError, match="two distinct"):
        Polyline.from_points(np.array([[1.0, 1.0], [1.0, 1.0]]))
