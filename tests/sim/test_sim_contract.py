"""The contract checker catches broken backends and names the failing check."""

from __future__ import annotations

import dataclasses
import sys
from types import TracebackType

import numpy as np
import pytest
from numpy.typing import NDArray

from heyrobot.errors import HeyRobotError, MissingExtraError
from heyrobot.robots import Command, Observation
from heyrobot.robots.sim import SimRobot, plot_top_view
from heyrobot.scenarios import make
from heyrobot.testing import (
    RobotContractError,
    check_close,
    check_determinism,
    check_image,
    check_interface,
    check_observation,
    check_robot,
    check_step,
)


class Wrapped:
    """A backend delegating to a SimRobot, with hooks to break one thing at a time."""

    def __init__(self, inner: SimRobot) -> None:
        self.inner = inner
        self.calls = 0

    @property
    def dt(self) -> float:
        return self.inner.dt

    def reset(self, *, seed: int | None = None) -> Observation:
        return self.inner.reset(seed=seed)

    def step(self, command: Command) -> Observation:
        self.calls += 1
        return self.inner.step(command)

    def capture_image(self) -> NDArray[np.uint8]:
        return self.inner.capture_image()

    def close(self) -> None:
        self.inner.close()

    def __enter__(self) -> Wrapped:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def test_a_correct_wrapper_passes() -> None:
    check_robot(Wrapped(make("corridor", seed=0)))


def test_missing_members_are_named() -> None:
    class Half:
        dt = 0.1

        def reset(self, *, seed: int | None = None) -> None: ...

    with pytest.raises(RobotContractError, match="check_interface: Half lacks step, capture_image"):
        check_interface(Half())


def test_time_that_does_not_advance_is_caught() -> None:
    class Frozen(Wrapped):
        def step(self, command: Command) -> Observation:
            return dataclasses.replace(self.inner.step(command), time=0.0)

    with pytest.raises(RobotContractError, match="check_step: time must increase"):
        check_step(Frozen(make("corridor", seed=0)))


def test_non_finite_values_are_caught() -> None:
    obs = make("corridor", seed=0).reset()
    broken = dataclasses.replace(obs, robot=dataclasses.replace(obs.robot, v=float("nan")))
    with pytest.raises(RobotContractError, match=r"check_observation: robot.v must be a finite"):
        check_observation(broken)
    twins = dataclasses.replace(obs, humans=(obs.humans[0], obs.humans[0]))
    with pytest.raises(RobotContractError, match="ids must be unique"):
        check_observation(twins)


def test_non_determinism_is_caught() -> None:
    class Random(Wrapped):
        def reset(self, *, seed: int | None = None) -> Observation:
            self.calls += 1
            return self.inner.reset(seed=self.calls)

    with pytest.raises(
        RobotContractError, match="check_determinism: runs reset with seed=7 differ"
    ):
        check_determinism(Random(make("open_crowd", seed=0)))


def test_bad_images_are_caught() -> None:
    class Grey(Wrapped):
        def capture_image(self) -> NDArray[np.uint8]:
            return self.inner.capture_image()[:, :, 0]

    robot = Grey(make("corridor", seed=0))
    robot.reset()
    with pytest.raises(RobotContractError, match=r"check_image: expected shape \(H, W, 3\)"):
        check_image(robot)


def test_enter_must_return_the_robot() -> None:
    class Other(Wrapped):
        def __enter__(self) -> Wrapped:
            return Wrapped(self.inner)

    with pytest.raises(RobotContractError, match="__enter__ must return the robot"):
        check_close(Other(make("corridor", seed=0)))


def test_contract_error_is_a_heyrobot_error() -> None:
    assert issubclass(RobotContractError, HeyRobotError)


def test_top_view_without_matplotlib_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    robot = make("corridor", seed=0)
    robot.reset()
    with pytest.raises(MissingExtraError, match=r"pip install heyrobot\[plot\]"):
        plot_top_view(robot)
