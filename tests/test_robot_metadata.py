"""Backends declare what they provide (RobotMetadata); check_metadata verifies it."""

from __future__ import annotations

from typing import Any

import pytest

from heyrobot import scenarios
from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError
from heyrobot.robots import RobotMetadata, robot_metadata
from heyrobot.testing import RobotContractError, check_metadata


def test_the_simulator_declares_a_simulated_clock_limits_a_camera_and_done() -> None:
    robot = scenarios.make("corridor", seed=0)
    meta = robot_metadata(robot)
    assert meta.clock == "simulated" and not meta.self_paced
    assert meta.camera and meta.check is not None and meta.task == robot.scene.task
    assert meta.limits == robot.model.limits
    check_metadata(robot)


class _Bare:
    dt = 0.1


class _BadCheck:
    def done(self, observation, task):
        return "not yet"

    def succeeded(self, observation, task):
        return False


class _Liar:
    dt = 0.1
    metadata = RobotMetadata(check=_BadCheck())

    def reset(self, *, seed=None):
        from heyrobot.robots import Observation, RobotState

        return Observation(time=0.0, robot=RobotState(x=0.0, y=0.0, theta=0.0, v=0.0))


class _Wrong:
    dt = 0.1
    metadata: Any = {"clock": "simulated"}


def test_a_backend_without_metadata_gets_the_conservative_defaults() -> None:
    assert robot_metadata(_Bare()) == RobotMetadata(
        clock="wall", self_paced=False, limits=None, camera=False, task=None, check=None
    )


def test_a_declaration_that_does_not_hold_is_a_contract_error() -> None:
    with pytest.raises(RobotContractError, match="done"):
        check_metadata(_Liar())  # type: ignore[arg-type]
    with pytest.raises(RobotContractError, match="RobotMetadata"):
        check_metadata(_Wrong())  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"clock": "sometimes"},
        {"self_paced": 1},
        {"camera": "yes"},
        {"limits": (1, 2)},
        {"extent": (0.0, 0.0, 1.0)},
        {"extent": (0.0, 0.0, float("nan"), 1.0)},
        {"extent": (1.0, 0.0, 0.0, 1.0)},
        {"extent": [0.0, 0.0, 1.0, 1.0]},
    ],
)
def test_malformed_metadata_is_refused(kwargs: dict[str, Any]) -> None:
    with pytest.raises(ConfigError):
        RobotMetadata(**kwargs)


def test_limits_are_kept_as_declared() -> None:
    limits = UnicycleLimits(v_max=0.7)
    assert RobotMetadata(limits=limits).limits is limits


def test_the_simulator_declares_its_whole_world_and_costs_are_validated_over_it() -> None:
    # paper_follow's side hallway lies beyond what the first observation shows (walls within
    # 8 m): the declared extent covers it, and the Navigator validates costs over it + 5 m.
    from heyrobot import Navigator

    robot = scenarios.make("paper_follow", seed=0)
    x_min, y_min, x_max, y_max = robot_metadata(robot).extent or (0.0, 0.0, 0.0, 0.0)
    points = robot.scene.all_segments.reshape(-1, 2)
    assert x_min <= points[:, 0].min() and points[:, 0].max() <= x_max
    assert y_min <= points[:, 1].min() and points[:, 1].max() <= y_max
    with Navigator(robot) as nav:
        wx_min, wx_max, wy_min, wy_max = nav.cost_limits.workspace
    assert (wx_min, wy_min) == pytest.approx((x_min - 5.0, y_min - 5.0))
    assert (wx_max, wy_max) == pytest.approx((x_max + 5.0, y_max + 5.0))
