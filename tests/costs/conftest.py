"""Fixtures of the cost tests: a hand-computed reference point."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest


@dataclass(frozen=True)
class Point:
    """A state, input and context whose term values were computed by hand."""

    x: np.ndarray
    u: np.ndarray
    path_point: tuple[float, float, float]
    goal: tuple[float, float]
    humans: np.ndarray


@pytest.fixture
def point() -> Point:
    # Robot at (1, 2), heading 0.3 rad, speed 1.5 m/s; a = 0.4, omega = -0.2.
    # Path point (2, 1) with heading pi/4; goal (4, 6); humans at (2, 2) (1 m away) and (1, 5).
    return Point(
        x=np.array([1.0, 2.0, 0.3, 1.5]),
        u=np.array([0.4, -0.2]),
        path_point=(2.0, 1.0, math.pi / 4),
        goal=(4.0, 6.0),
        humans=np.array([[2.0, 2.0], [1.0, 5.0]]),
    )
