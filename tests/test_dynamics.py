"""The one unicycle model: RK4 known answers, limits, and the scalar fast path."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heyrobot.dynamics import UnicycleLimits, UnicycleModel
from heyrobot.errors import ConfigError

finite = st.floats(-10, 10, allow_nan=False)


def test_straight_line_at_constant_speed() -> None:
    model = UnicycleModel()
    out = model.step(np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0]), 0.5)
    np.testing.assert_allclose(out, [0.5, 0.0, 0.0, 1.0])


def test_constant_turn_follows_the_circle() -> None:
    model = UnicycleModel()
    x = np.array([0.0, 0.0, 0.0, 1.0])
    for _ in range(100):
        x = model.step(x, np.array([0.0, 0.5]), 0.01)
    # radius 2 m, angle 0.5 rad: (2 sin 0.5, 2 (1 - cos 0.5))
    np.testing.assert_allclose(x[:2], [2 * np.sin(0.5), 2 * (1 - np.cos(0.5))], atol=1e-9)


def test_inputs_and_speed_saturate() -> None:
    # v_min = 0: a base that cannot reverse stops at 0 (the default reverses down to -0.5).
    limits = UnicycleLimits(v_min=0.0, v_max=1.0, a_max=1.0, omega_max=0.5)
    model = UnicycleModel(limits=limits)
    out = model.step(np.array([0.0, 0.0, 0.0, 0.95]), np.array([10.0, 9.0]), 0.1)
    assert out[3] == pytest.approx(1.0)
    assert out[2] == pytest.approx(0.05)
    stopped = model.step(np.array([0.0, 0.0, 0.0, 0.1]), np.array([-3.0, 0.0]), 0.1)
    assert stopped[3] == 0.0


@settings(max_examples=200, deadline=None)
@given(
    finite,
    finite,
    finite,
    st.floats(0, 3),
    st.floats(-6, 6),
    st.floats(-3, 3),
    st.floats(0.01, 0.5),
)
def test_scalar_path_equals_the_vectorised_one(
    x: float, y: float, th: float, v: float, a: float, w: float, dt: float
) -> None:
    model = UnicycleModel()
    state, command = np.array([x, y, th, v]), np.array([a, w])
    one = model.step(state, command, dt)
    batch = model.step(state[None, :], command[None, :], dt)[0]
    np.testing.assert_allclose(one, batch, rtol=1e-12, atol=1e-12)


def test_casadi_and_numpy_agree() -> None:
    model = UnicycleModel()
    f = model.discrete(0.1)
    state, command = np.array([1.0, 2.0, 0.3, 1.5]), np.array([0.5, -0.4])
    expected = model.step(state, command, 0.1)
    np.testing.assert_allclose(np.asarray(f(state, command)).ravel(), expected)


@pytest.mark.parametrize(
    "kwargs", [{"v_max": 0.0}, {"a_min": 1.0}, {"omega_max": -1.0}, {"v_max": float("nan")}]
)
def test_bad_limits_are_rejected(kwargs: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        UnicycleLimits(**kwargs)
