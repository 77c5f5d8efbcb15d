"""Constant-velocity prediction of humans over the MPC horizon."""

from __future__ import annotations

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.perception import ConstantVelocityPredictor, HumanPredictor
from heyrobot.robots import HumanState


def test_constant_velocity_known_answer() -> None:
    humans = [
        HumanState(id=0, x=1.0, y=2.0, vx=1.0, vy=0.0),
        HumanState(id=7, x=0.0, y=0.0, vx=-0.5, vy=0.25),
    ]
    out = ConstantVelocityPredictor().predict(humans, horizon=3, dt=0.2)
    assert out.shape == (4, 2, 2)
    np.testing.assert_allclose(out[0], [[1.0, 2.0], [0.0, 0.0]])
    np.testing.assert_allclose(out[3], [[1.6, 2.0], [-0.3, 0.15]])
    np.testing.assert_allclose(np.diff(out[:, 1], axis=0), np.tile([[-0.1, 0.05]], (3, 1)))


def test_horizon_zero_and_no_humans() -> None:
    predictor = ConstantVelocityPredictor()
    one = [HumanState(id=0, x=1.0, y=1.0, vx=3.0, vy=3.0)]
    np.testing.assert_array_equal(predictor.predict(one, 0, 0.1), [[[1.0, 1.0]]])
    assert predictor.predict([], 5, 0.1).shape == (6, 0, 2)


def test_speed_cap_scales_the_velocity() -> None:
    fast = [HumanState(id=0, x=0.0, y=0.0, vx=3.0, vy=4.0)]
    out = ConstantVelocityPredictor(max_speed=1.0).predict(fast, 1, 1.0)
    np.testing.assert_allclose(out[1, 0], [0.6, 0.8])


def test_predictor_protocol_and_validation() -> None:
    assert isinstance(ConstantVelocityPredictor(), HumanPredictor)
    with pytest.raises(ConfigError, match="horizon"):
        ConstantVelocityPredictor().predict([], -1, 0.1)
    with pytest.raises(ConfigError, match="dt"):
        ConstantVelocityPredictor().predict([], 3, 0.0)
    with pytest.raises(ConfigError, match="max_speed"):
        ConstantVelocityPredictor(max_speed=-2.0)
