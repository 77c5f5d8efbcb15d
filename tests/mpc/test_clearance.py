"""The prediction-aware clearance: full behind a walker and around someone standing, a share
of it in front of and beside a walker."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
import pytest

from heyrobot.costs import Behavior
from heyrobot.errors import ConfigError
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver
from heyrobot.mpc._safety import deviation_shares, human_row

R = 0.65
Q = 1.0 / R**2


def test_with_full_shares_the_row_is_the_disc() -> None:
    rng = np.random.default_rng(0)
    d = rng.normal(size=(50, 2))
    axis = rng.normal(size=(50, 2))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    grow = rng.uniform(0.0, 1.5, size=50)
    row = human_row(d[:, 0], d[:, 1], (axis[:, 0], axis[:, 1]), (1.0, 1.0), Q, grow)
    disc = (1.0 + grow / R) ** 2 - np.sum(d * d, axis=1) * Q
    assert np.allclose(row, disc)


def test_the_clearance_reaches_where_a_walker_can_get() -> None:
    # A walker heading +x, the robot's clearance m = 1 m: r + m behind them, r + 0.3 m in
    # front of them and to their sides (the row is 0 exactly on that boundary).
    m, shares = 1.0, (0.3, 0.3)
    for d, semi in (((-1.0, 0.0), R + m), ((1.0, 0.0), R + 0.3 * m), ((0.0, 1.0), R + 0.3 * m)):
        dx, dy = semi * d[0], semi * d[1]
        assert abs(human_row(dx, dy, (1.0, 0.0), shares, Q, m)) < 1e-12
    # Continuous, with a continuous slope along the axis, where the halves meet.
    left = human_row(-1e-7, 0.9, (1.0, 0.0), shares, Q, m)
    right = human_row(1e-7, 0.9, (1.0, 0.0), shares, Q, m)
    assert abs(left - right) < 1e-9


def test_casadi_and_numpy_rows_agree() -> None:
    dx, dy, ex, ey, lat, ahead, grow = (ca.SX.sym(n) for n in "xyabcdg")
    f = ca.Function(
        "row",
        [dx, dy, ex, ey, lat, ahead, grow],
        [human_row(dx, dy, (ex, ey), (lat, ahead), Q, grow)],
    )
    for args in ((0.3, -0.8, 0.6, 0.8, 0.3, 0.2, 0.7), (-1.1, 0.2, 1.0, 0.0, 0.5, 0.4, 1.2)):
        assert math.isclose(
            float(f(*args)), float(human_row(*args[:2], args[2:4], args[4:6], Q, args[6]))
        )


def test_shares_are_full_for_someone_standing() -> None:
    across, front = deviation_shares(np.array([0.0, 0.25, 0.5, 1.3]), 0.3, 0.2)
    assert np.allclose(across, [1.0, 0.65, 0.3, 0.3]) and np.allclose(front, [1.0, 0.6, 0.2, 0.2])


@pytest.mark.parametrize("name", ["human_deviation_lateral", "human_deviation_ahead"])
@pytest.mark.parametrize("value", [-0.1, 1.5, math.nan])
def test_shares_are_validated(name: str, value: float) -> None:
    options: dict[str, Any] = {name: value}
    with pytest.raises(ConfigError, match=name):
        MPCConfig(**options)


@pytest.mark.parametrize("value", [-1.0, 11.0, math.inf])
def test_yield_time_is_validated(value: float) -> None:
    with pytest.raises(ConfigError, match="yield_time"):
        MPCConfig(yield_time=value)


def _passing(walking: bool) -> tuple[float, float]:
    """How J_path at 2.2 m/s passes a person 1.0 m beside the path, who walks towards the
    robot at 1.3 m/s or stands where the walker would meet it: the smallest planned centre
    distance and the speed there."""
    config = MPCConfig(n_humans=1, n_halfspaces=0)
    behavior = Behavior.default("path")
    solver = MPCSolver(config, behavior.spec)
    n, dt = config.horizon, config.dt
    t = dt * np.arange(n + 1)
    if walking:
        person = np.stack([6.0 - 1.3 * t, np.full(n + 1, 1.0)], axis=1)
    else:
        person = np.tile([3.5, 1.0], (n + 1, 1))
    context = MPCContext(humans=person[:, None, :], path=np.array([[0.0, 0.0], [40.0, 0.0]]))
    x = np.array([0.0, 0.0, 0.0, 2.2])
    for _ in range(4):  # a few warm ticks from the same state: converged enough
        plan = solver.solve(x, context, behavior)
    assert plan.status == "optimal"
    distance = np.hypot(*(plan.states[:, :2] - person).T)
    k = int(np.argmin(distance))
    return float(distance[k]), float(plan.states[k, 3])


def test_a_walker_is_passed_closer_and_faster_than_someone_standing() -> None:
    # Beside a walker the clearance is a share of the speed-dependent one; round someone
    # standing, who can step off in any direction, it is all of it.
    walker_gap, walker_speed = _passing(walking=True)
    standing_gap, standing_speed = _passing(walking=False)
    assert walker_gap < 1.2 and walker_speed > 2.3
    assert standing_gap > walker_gap + 0.3 and standing_speed < walker_speed


DEFAULT = MPCConfig()
"""The default problem, whose clearance the exact stops below are checked against."""


def _brake_is_clear(gap: np.ndarray, lateral: float, speed: float, walker: float) -> np.ndarray:
    """Whether a straight stop from ``speed`` (heading +x) keeps clear, until the robot
    stands, of a person at the origin walking at ``walker`` m/s along x who departs from
    that by up to ``w s + a_h s^2 / 2`` (with the shares of the prediction-aware clearance)
    ``s`` after the stop begins; the robot starts at ``(gap, lateral)`` from them."""
    brake = -DEFAULT.limits.a_min
    w, a_h = DEFAULT.human_deviation_speed, DEFAULT.human_deviation_acceleration
    s = np.linspace(0.0, speed / brake, 41)
    across, front = deviation_shares(
        np.array([abs(walker)]), DEFAULT.human_deviation_lateral, DEFAULT.human_deviation_ahead
    )
    dx = gap[:, None] + speed * s - 0.5 * brake * s * s - walker * s
    dy = np.full_like(dx, lateral)
    axis = (1.0, 0.0) if walker >= 0.0 else (-1.0, 0.0)
    reach = w * s + 0.5 * a_h * s * s
    q = 1.0 / DEFAULT.min_distance**2
    row = human_row(dx, dy, axis, (float(across[0]), float(front[0])), q, reach)
    clear: np.ndarray = np.max(row, axis=1) <= 0.0
    return clear


def _smallest(clear: Any) -> float:
    """The smallest distance from 0.65 to 4 m (to 5 mm) for which ``clear(d)`` holds."""
    low, high = DEFAULT.min_distance, 4.0
    while high - low > 0.005:
        mid = 0.5 * (low + high)
        low, high = (low, mid) if clear(mid) else (mid, high)
    return high


@pytest.mark.parametrize("speed", [1.2, 2.2])
@pytest.mark.parametrize("walker", [1.3, -1.3])
def test_beside_a_walker_the_clearance_is_what_an_exact_stop_needs(
    speed: float, walker: float
) -> None:
    # The node row inflates the contact distance where the person can get while the robot
    # stops; checking the stop itself, point by point along a pass (every place the robot
    # could begin to brake), needs the same room beside a walker going either way: the
    # formulation costs nothing beside them that the guarantee does not (docs/safety.md).
    along = np.linspace(-8.0, 8.0, 641)
    exact = _smallest(lambda d: bool(np.all(_brake_is_clear(along, d, speed, walker))))
    node = DEFAULT.min_distance + DEFAULT.human_deviation_lateral * DEFAULT.stop_clearance(speed)
    assert abs(exact - node) < 0.01


@pytest.mark.parametrize("speed", [1.2, 2.2])
def test_behind_a_walker_the_clearance_keeps_a_little_more_than_an_exact_stop_needs(
    speed: float,
) -> None:
    # On their line: 1.17 against 0.89 m at 1.2 m/s, 1.79 against 1.64 m at 2.2 m/s.
    behind = _smallest(lambda g: bool(_brake_is_clear(np.array([-g]), 0.0, speed, 1.3)[0]))
    assert 0.1 < DEFAULT.min_distance + DEFAULT.stop_clearance(speed) - behind < 0.3
