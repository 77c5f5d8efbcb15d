"""A self-paced robot whose step is two calls (``send``, then ``next_observation``, as
Ros2Robot's): the navigator sends the command first and does the tick's bookkeeping in
between, and drives exactly as through ``step`` (same commands, same plans)."""

from __future__ import annotations

import math

import numpy as np

from heyrobot.episodes import TickRecord
from heyrobot.navigator import Navigator, NavigatorConfig
from heyrobot.robots import Command, HumanState, Observation, Robot, RobotMetadata, RobotState
from heyrobot.task import Task

WALLS = np.array([[[-5.0, -1.5], [30.0, -1.5]], [[-5.0, 1.5], [30.0, 1.5]]])
COLLISION_AT = 6


class _Corridor(Robot):
    """A unicycle in a walled corridor with two walkers, on its own clock (deterministic):
    every ``step`` advances one period; a collision is reported once."""

    metadata = RobotMetadata(clock="wall", self_paced=True)

    def __init__(self) -> None:
        self.calls: list[str] = []
        self._x = self._y = self._theta = self._v = 0.0
        self._k = 0

    @property
    def dt(self) -> float:
        return 0.1

    def reset(self, *, seed: int | None = None) -> Observation:
        self._x = self._y = self._theta = self._v = 0.0
        self._k = 0
        return self._observation()

    def step(self, command: Command) -> Observation:
        self.calls.append("step")
        return self._advance(command)

    def _advance(self, command: Command) -> Observation:
        dt = self.dt
        self._v = min(max(self._v + command.a * dt, 0.0), 1.0)
        self._theta += command.omega * dt
        self._x += self._v * math.cos(self._theta) * dt
        self._y += self._v * math.sin(self._theta) * dt
        self._k += 1
        return self._observation()

    def _observation(self) -> Observation:
        t = self._k * self.dt
        humans = (
            HumanState(id=1, x=6.0 - 0.5 * t, y=0.6, vx=-0.5, vy=0.0),
            HumanState(id=2, x=3.0 + 0.3 * t, y=-0.7, vx=0.3, vy=0.0),
        )
        return Observation(
            time=t,
            robot=RobotState(x=self._x, y=self._y, theta=self._theta, v=self._v),
            humans=humans,
            obstacles=WALLS,
            collision=self._k == COLLISION_AT,
        )


class _SplitCorridor(_Corridor):
    """The same robot, its step also offered as ``send`` and ``next_observation``."""

    def __init__(self) -> None:
        super().__init__()
        self._command: Command | None = None

    def send(self, command: Command) -> None:
        self.calls.append("send")
        self._command = command

    def next_observation(self) -> Observation:
        self.calls.append("next_observation")
        command, self._command = self._command, None
        assert command is not None  # the navigator sends before it waits
        return self._advance(command)


def _drive(robot: _Corridor, ticks: int = 12) -> list[TickRecord]:
    task = Task(path=np.array([[0.0, 0.0], [25.0, 0.0]]), goal=(25.0, 0.0))
    with Navigator(robot, task=task, config=NavigatorConfig(clock="wall")) as nav:
        records = [nav.step() for _ in range(ticks)]
        assert list(nav.episode().ticks) == records  # the episode holds what step returned
        return records


def test_a_split_robot_is_driven_exactly_as_through_step() -> None:
    split, whole = _SplitCorridor(), _Corridor()
    a, b = _drive(split), _drive(whole)
    assert whole.calls == ["step"] * 12
    assert split.calls == ["send", "next_observation"] * 12
    assert any(r.status == "optimal" for r in a)
    for x, y in zip(a, b, strict=True):
        assert x.command == y.command
        assert x.status == y.status
        np.testing.assert_array_equal(x.plan_states, y.plan_states)
        assert x.collision == y.collision
    # The collision the next observation reports is set in the tick's record.
    assert [r.index for r in a if r.collision] == [COLLISION_AT - 1]
