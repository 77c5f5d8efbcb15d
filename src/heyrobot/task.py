"""What the robot is asked to do, and how a controller tells that it is done.

A :class:`Task` (a reference path, a goal, a person to follow) is given to the controller,
not carried by the robot: ``Navigator(robot, task=Task(goal=(5.0, 0.0)))``, changed while
driving with ``Navigator.set_task`` (a goal clicked in RViz, a path from a global planner).
A simulated scenario's world comes with its task, which its backend declares
(:attr:`heyrobot.robots.RobotMetadata.task`).

Whether the task is over is a separate, replaceable :class:`TaskCheck`, the way Nav2 keeps
"goal reached" apart from the controller: a scenario declares its own success rule
(:attr:`heyrobot.robots.RobotMetadata.check`), :class:`ReachedTarget` is a generic one for any
robot, and a check of your own is any object with ``done`` and ``succeeded``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot._validate import is_int, is_number
from heyrobot.errors import ConfigError

if TYPE_CHECKING:
    from heyrobot.robots import Observation

__all__ = ["MAX_PATH_POINTS", "ReachedTarget", "Task", "TaskCheck", "TaskKind"]

MAX_PATH_POINTS = 100_000
"""Most way-points a task's path may have."""

_MAX_COORDINATE = 1e6  # heyrobot.mpc's MAX_COORDINATE: the positions the MPC plans with

TaskKind = Literal["follow", "path", "goal", "none"]
"""What a task asks for first: follow a person, follow the path, reach the goal, or nothing
(the robot holds its position)."""


def _path(values: object) -> FloatArray:
    try:
        array = np.array(values, dtype=float, copy=True)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"Task.path must be an (n, 2) array of numbers: {exc}") from None
    if array.size == 0:
        array = array.reshape((0, 2))
    if array.ndim != 2 or array.shape[1] != 2:
        raise ConfigError(f"Task.path must have shape (n, 2), got {array.shape}")
    if array.shape[0] > MAX_PATH_POINTS:
        raise ConfigError(f"Task.path has {array.shape[0]} way-points, more than {MAX_PATH_POINTS}")
    if not np.all(np.isfinite(array)):
        raise ConfigError("Task.path must be finite")
    if not np.all(np.abs(array) <= _MAX_COORDINATE):
        raise ConfigError(f"Task.path must be within {_MAX_COORDINATE:g} m of the origin")
    if len(array) >= 2 and not np.any(np.diff(array, axis=0) != 0.0):
        raise ConfigError("Task.path needs two distinct way-points (or none, or one)")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, kw_only=True)
class Task:
    """What the robot is asked to do: a reference path and/or a goal, or a person to follow.

    Raises:
        ConfigError: For a path that is not an ``(n, 2)`` array of finite numbers within
            1e6 m of the origin (what the MPC plans with) with two distinct way-points, a
            goal that is not two such numbers, or a ``follow_id`` that is not an integer.
    """

    path: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    """Reference path as a polyline of way-points, shape ``(P, 2)``; empty when there is none."""
    goal: tuple[float, float] | None = None
    """Goal position [m], or ``None``."""
    follow_id: int | None = None
    """Track id of a person to follow, when the task names one."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", _path(self.path))
        goal = self.goal
        if goal is not None:
            if (
                not isinstance(goal, (tuple, list, np.ndarray))
                or len(goal) != 2
                or not all(
                    is_number(v) and math.isfinite(v) and abs(v) <= _MAX_COORDINATE for v in goal
                )
            ):
                raise ConfigError(
                    f"Task.goal must be two finite numbers (x, y) within {_MAX_COORDINATE:g} m "
                    f"of the origin, got {goal!r:.80}"
                )
            object.__setattr__(self, "goal", (float(goal[0]), float(goal[1])))
        if self.follow_id is not None and not is_int(self.follow_id):
            raise ConfigError(f"Task.follow_id must be an integer or None, got {self.follow_id!r}")

    @property
    def kind(self) -> TaskKind:
        """What the task asks for first (and which starting behaviour it gets): following a
        person, then the path (two way-points at least), then the goal."""
        if self.follow_id is not None:
            return "follow"
        if len(self.path) >= 2:
            return "path"
        if self.goal is not None:
            return "goal"
        return "none"

    @property
    def target(self) -> tuple[float, float] | None:
        """Where the task ends: the goal, else the path's last way-point, else ``None``."""
        if self.goal is not None:
            return self.goal
        if len(self.path) >= 2:
            end = self.path[-1]
            return (float(end[0]), float(end[1]))
        return None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Task):
            return NotImplemented
        return (
            self.goal == other.goal
            and self.follow_id == other.follow_id
            and self.path.shape == other.path.shape
            and bool(np.array_equal(self.path, other.path))
        )

    def __hash__(self) -> int:
        return hash((self.goal, self.follow_id, self.path.shape, self.path.tobytes()))


@runtime_checkable
class TaskCheck(Protocol):
    """Tells a controller whether the task is over, and whether it succeeded.

    Called once per tick with the latest observation and the task in effect; it may keep
    state between calls (a check is used by one controller at a time).
    """

    def done(self, observation: Observation, task: Task) -> bool:
        """Whether the episode is over (reached, failed or out of time)."""
        ...

    def succeeded(self, observation: Observation, task: Task) -> bool:
        """Whether the task was reached."""
        ...


@dataclass(frozen=True, kw_only=True)
class ReachedTarget:
    """Done when the robot's centre is within ``tolerance`` of the task's target (its goal,
    else its path's end), or when ``max_time`` has passed; succeeded in the first case.

    A task with no target (following a person, holding position) is never reached by this
    check: it ends only at ``max_time`` (if given).
    """

    tolerance: float = 0.3
    """Distance to the target that counts as reached [m]."""
    max_time: float | None = None
    """Robot time [s] after which the episode is over anyway; ``None``: no limit."""

    def __post_init__(self) -> None:
        if not (is_number(self.tolerance) and math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ConfigError(f"tolerance must be a positive length, got {self.tolerance!r}")
        if self.max_time is not None and not (
            is_number(self.max_time) and math.isfinite(self.max_time) and self.max_time >= 0
        ):
            raise ConfigError(
                f"max_time must be a non-negative time or None, got {self.max_time!r}"
            )

    def succeeded(self, observation: Observation, task: Task) -> bool:
        """Whether the robot is within :attr:`tolerance` of the task's target."""
        target = task.target
        if target is None:
            return False
        robot = observation.robot
        distance = math.hypot(target[0] - robot.x, target[1] - robot.y)
        return math.isfinite(distance) and distance < self.tolerance

    def done(self, observation: Observation, task: Task) -> bool:
        """Reached, or past :attr:`max_time`."""
        if self.succeeded(observation, task):
            return True
        return self.max_time is not None and observation.time >= self.max_time - 1e-9
