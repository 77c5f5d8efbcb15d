"""A public contract checker for robot backends.

:func:`check_robot` runs a series of small, named checks on any
:class:`~heyrobot.robots.RobotInterface` implementation (simulated or real) and raises
:class:`RobotContractError` naming the first check that failed and why. Each check is also
available on its own::

    from heyrobot.scenarios import make
    from heyrobot.testing import check_robot

    check_robot(make("corridor", seed=0))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np

from heyrobot._validate import is_number
from heyrobot.errors import HeyRobotError
from heyrobot.robots import (
    Command,
    HumanState,
    Observation,
    RobotInterface,
    RobotMetadata,
    RobotState,
    robot_metadata,
)

__all__ = [
    "RobotContractError",
    "check_close",
    "check_determinism",
    "check_image",
    "check_interface",
    "check_metadata",
    "check_observation",
    "check_reset",
    "check_robot",
    "check_step",
]


class RobotContractError(HeyRobotError):
    """A robot backend does not honour the :class:`~heyrobot.robots.RobotInterface` contract."""


def _fail(check: str, message: str) -> RobotContractError:
    return RobotContractError(f"{check}: {message}")


def _finite(value: object) -> bool:
    return is_number(value) and math.isfinite(value)


_TEST_COMMANDS = (
    Command(a=0.5, omega=0.0),
    Command(a=0.5, omega=0.2),
    Command(a=0.0, omega=-0.2),
    Command(a=-0.5, omega=0.0),
    Command.zero(),
)


def check_interface(robot: object) -> None:
    """The object implements :class:`RobotInterface` and has a positive, finite ``dt``.

    Raises:
        RobotContractError: If a method is missing or ``dt`` is invalid.
    """
    if not isinstance(robot, RobotInterface):
        missing = [
            name
            for name in ("dt", "reset", "step", "capture_image", "close", "__enter__", "__exit__")
            if not hasattr(robot, name)
        ]
        raise _fail(
            "check_interface",
            f"{type(robot).__name__} lacks {', '.join(missing) or 'protocol members'}",
        )
    dt = robot.dt
    if not _finite(dt) or dt <= 0.0:
        raise _fail(
            "check_interface", f"dt must be a positive finite number of seconds, got {dt!r}"
        )


def check_observation(observation: object) -> None:
    """An observation has the documented types, shapes and finite values.

    Raises:
        RobotContractError: Naming the first field that is wrong.
    """
    name = "check_observation"
    if not isinstance(observation, Observation):
        raise _fail(name, f"expected an Observation, got {type(observation).__name__}")
    if not _finite(observation.time) or observation.time < 0.0:
        raise _fail(name, f"time must be finite and >= 0, got {observation.time!r}")
    state = observation.robot
    if not isinstance(state, RobotState):
        raise _fail(name, f"robot must be a RobotState, got {type(state).__name__}")
    for field_name in ("x", "y", "theta", "v", "omega"):
        if not _finite(getattr(state, field_name)):
            raise _fail(
                name,
                f"robot.{field_name} must be a finite number, got {getattr(state, field_name)!r}",
            )
    if not isinstance(observation.humans, tuple):
        raise _fail(name, f"humans must be a tuple, got {type(observation.humans).__name__}")
    ids: list[int] = []
    for human in observation.humans:
        if not isinstance(human, HumanState):
            raise _fail(name, f"humans must hold HumanState, got {type(human).__name__}")
        for field_name in ("x", "y", "vx", "vy", "radius"):
            if not _finite(getattr(human, field_name)):
                raise _fail(name, f"human {human.id}: {field_name} must be finite")
        if human.radius <= 0.0:
            raise _fail(name, f"human {human.id}: radius must be positive, got {human.radius}")
        ids.append(human.id)
    if len(set(ids)) != len(ids):
        raise _fail(name, f"human ids must be unique within an observation, got {ids}")
    obstacles = observation.obstacles
    if (
        not isinstance(obstacles, np.ndarray)
        or obstacles.ndim != 3
        or obstacles.shape[1:] != (2, 2)
    ):
        raise _fail(
            name,
            f"obstacles must be an array (M, 2, 2), got {getattr(obstacles, 'shape', obstacles)!r}",
        )
    if not isinstance(observation.collision, bool):
        raise _fail(name, f"collision must be a bool, got {observation.collision!r}")
    if observation.stopped is not None and not isinstance(observation.stopped, str):
        raise _fail(name, f"stopped must be None or a string, got {observation.stopped!r}")


def check_reset(robot: RobotInterface, *, seed: int = 0) -> Observation:
    """``reset(seed=...)`` returns a valid first observation.

    Returns:
        The observation.

    Raises:
        RobotContractError: If reset fails or returns something invalid.
    """
    observation = robot.reset(seed=seed)
    check_observation(observation)
    return observation


def check_step(robot: RobotInterface, *, steps: int = 5) -> list[Observation]:
    """After a reset, every ``step`` returns a valid observation and time moves forward.

    Returns:
        The observations, the reset's first.

    Raises:
        RobotContractError: If an observation is invalid or time does not advance.
    """
    observations = [check_reset(robot)]
    for k in range(steps):
        observation = robot.step(_TEST_COMMANDS[k % len(_TEST_COMMANDS)])
        try:
            check_observation(observation)
        except RobotContractError as exc:
            raise _fail("check_step", f"step {k}: {exc}") from exc
        previous = observations[-1].time
        if not observation.time > previous:
            raise _fail(
                "check_step",
                f"time must increase at every step, got {previous} then {observation.time}",
            )
        observations.append(observation)
    return observations


def _signature(observations: Sequence[Observation]) -> list[tuple[object, ...]]:
    rows: list[tuple[object, ...]] = []
    for obs in observations:
        humans = tuple((h.id, h.x, h.y, h.vx, h.vy, h.radius) for h in obs.humans)
        rows.append((obs.time, obs.robot, humans, obs.obstacles.tobytes(), obs.collision))
    return rows


def check_determinism(robot: RobotInterface, *, seed: int = 7, steps: int = 5) -> None:
    """Two episodes reset with the same seed and driven alike give identical observations.

    Skip this check (``check_robot(..., determinism=False)``) for real robots.

    Raises:
        RobotContractError: At the first step where the runs differ.
    """
    runs = []
    for _ in range(2):
        observations = [robot.reset(seed=seed)]
        for k in range(steps):
            observations.append(robot.step(_TEST_COMMANDS[k % len(_TEST_COMMANDS)]))
        runs.append(_signature(observations))
    for k, (first, second) in enumerate(zip(*runs, strict=True)):
        if first != second:
            raise _fail("check_determinism", f"runs reset with seed={seed} differ at step {k}")


def check_image(robot: RobotInterface) -> None:
    """``capture_image`` returns an RGB ``uint8`` array ``(H, W, 3)`` of at least 8 x 8.

    Raises:
        RobotContractError: If the image has the wrong type or shape.
    """
    image = robot.capture_image()
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        raise _fail(
            "check_image",
            f"expected a uint8 array, got {type(image).__name__} {getattr(image, 'dtype', '')}",
        )
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 8 or image.shape[1] < 8:
        raise _fail("check_image", f"expected shape (H, W, 3) with H, W >= 8, got {image.shape}")


def check_close(robot: RobotInterface) -> None:
    """The robot is a context manager returning itself, and ``close`` may be called twice.

    This closes the robot.

    Raises:
        RobotContractError: If ``__enter__`` returns another object or ``close`` fails.
    """
    with robot as entered:
        if entered is not robot:
            raise _fail("check_close", "__enter__ must return the robot itself")
    try:
        robot.close()
    except Exception as exc:
        raise _fail("check_close", f"a second close() raised {type(exc).__name__}: {exc}") from exc


def check_metadata(robot: RobotInterface) -> None:
    """What the backend declares (:class:`~heyrobot.robots.RobotMetadata`) holds.

    A declared task check answers ``done`` and ``succeeded`` with booleans for the first
    observation and the declared task; a ``limits`` declaration is consistent
    (``a_min < 0 < a_max``, ``v_min < v_max``, ``omega_max > 0``).

    Raises:
        RobotContractError: If the metadata is malformed or a declaration does not hold.
    """
    try:
        metadata = robot_metadata(robot)
    except HeyRobotError as exc:
        raise _fail("check_metadata", str(exc)) from exc
    if not isinstance(metadata, RobotMetadata):  # pragma: no cover - robot_metadata's contract
        raise _fail("check_metadata", "robot_metadata did not return RobotMetadata")
    if metadata.check is not None:
        from heyrobot.task import Task

        task = metadata.task if metadata.task is not None else Task()
        observation = robot.reset(seed=0)
        for name in ("done", "succeeded"):
            try:
                value = getattr(metadata.check, name)(observation, task)
            except Exception as exc:
                raise _fail(
                    "check_metadata", f"the declared check's {name}() raised {exc!r}"
                ) from exc
            if not isinstance(value, bool):
                raise _fail(
                    "check_metadata",
                    f"the declared check's {name}() returned {value!r}, not a bool",
                )
    lim = metadata.limits
    if lim is not None and not (
        lim.a_min < 0.0 < lim.a_max and lim.v_min < lim.v_max and lim.omega_max > 0.0
    ):
        raise _fail("check_metadata", f"the declared limits are inconsistent: {lim}")


def check_robot(
    robot: object, *, steps: int = 5, determinism: bool = True, close: bool = True
) -> None:
    """Run every contract check on ``robot``.

    Args:
        robot: The backend to check.
        steps: Steps per episode in the step and determinism checks.
        determinism: Check that equal seeds give equal runs (turn off for real robots).
        close: Finish with :func:`check_close`, which closes the robot.

    Raises:
        RobotContractError: Naming the first check that failed and why.
    """
    check_interface(robot)
    assert_robot = cast(RobotInterface, robot)
    check_reset(assert_robot)
    check_metadata(assert_robot)
    check_step(assert_robot, steps=steps)
    if determinism:
        check_determinism(assert_robot, steps=steps)
    check_image(assert_robot)
    if close:
        check_close(assert_robot)
