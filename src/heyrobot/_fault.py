"""Who caused a contact with a person: the robot (moving or closing in) or the person.

The classification of :mod:`heyrobot.metrics` (which exports these names), kept here so the
metrics module stays short.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from heyrobot._typing import FloatArray
from heyrobot._validate import is_number
from heyrobot.errors import ConfigError

__all__ = [
    "CONTACT_CLOSING_THRESHOLD",
    "CONTACT_SPEED_THRESHOLD",
    "FAULT_CLOSING_THRESHOLD",
    "ContactKind",
    "classify_contact",
    "closing_speed",
    "contacts_at_fault",
]

CONTACT_SPEED_THRESHOLD = 0.1
"""Robot speed [m/s] above which a contact with a person is the robot's fault."""
FAULT_CLOSING_THRESHOLD = 0.05
"""Closing speed [m/s] above which a contact is the robot's fault (the default of
:func:`classify_contact` and :func:`contacts_at_fault`, used by every report). A robot at
rest measures a few mm/s of speed (odometry noise, the last sliver of a stop), and closing by
less than 5 cm/s it covers under 5 mm per 0.1 s tick and stops within a millimetre: it is
standing, and a person who walks into it caused the contact. Anything faster counts as the
robot closing in."""
CONTACT_CLOSING_THRESHOLD = 0.0
"""The strictest closing threshold [m/s]: pass ``closing_threshold=CONTACT_CLOSING_THRESHOLD``
to count any approach at all as the robot's fault (no report does)."""

ContactKind = Literal["at_fault", "passive"]
"""Who caused a contact with a person: the robot (``"at_fault"``) or the person
(``"passive"``: the robot stood still or moved away)."""


def _finite_array(values: ArrayLike, what: str) -> FloatArray:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{what} must be numeric: {exc}") from exc
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{what} must be finite numbers")
    return array


def _threshold(value: float, what: str) -> float:
    if not is_number(value):
        raise ConfigError(f"{what} must be a number, got {value!r}")
    if not (math.isfinite(value) and value >= 0.0):
        raise ConfigError(f"{what} must be finite and >= 0, got {value!r}")
    return float(value)


def closing_speed(
    robot_xy: ArrayLike, robot_velocity: ArrayLike, person_xy: ArrayLike
) -> FloatArray:
    """Speed [m/s] at which the robot's own motion closes on each person.

    The component of the robot's velocity along the direction from the robot to the person:
    positive when the robot moves towards the person, negative when it moves away, 0 when it
    stands still. The person's own motion does not count.

    Args:
        robot_xy: Robot position(s) ``(..., 2)`` [m].
        robot_velocity: Robot velocity(ies) ``(..., 2)`` [m/s] (``v cos(theta), v sin(theta)``
            for a unicycle).
        person_xy: Person position(s) ``(..., 2)`` [m]; broadcast against the robot's.

    Returns:
        The closing speeds, shape of the broadcast leading dimensions (0 for a person at the
        robot's centre).

    Raises:
        ConfigError: For non-numeric, non-finite or badly shaped inputs.
    """
    robot = _finite_array(robot_xy, "robot_xy")
    velocity = _finite_array(robot_velocity, "robot_velocity")
    person = _finite_array(person_xy, "person_xy")
    for array, what in ((robot, "robot_xy"), (velocity, "robot_velocity"), (person, "person_xy")):
        if array.ndim == 0 or array.shape[-1] != 2:
            raise ConfigError(f"{what} must have shape (..., 2), got {array.shape}")
    try:
        offset = person - robot
        distance = np.hypot(offset[..., 0], offset[..., 1])
        along = offset[..., 0] * velocity[..., 0] + offset[..., 1] * velocity[..., 1]
    except ValueError as exc:
        raise ConfigError(f"positions and velocities do not broadcast: {exc}") from exc
    result: FloatArray = np.where(distance > 1e-12, along / np.maximum(distance, 1e-12), 0.0)
    return result


def contacts_at_fault(
    robot_speed: ArrayLike,
    closing: ArrayLike,
    *,
    speed_threshold: float = CONTACT_SPEED_THRESHOLD,
    closing_threshold: float = FAULT_CLOSING_THRESHOLD,
) -> NDArray[np.bool_]:
    """Which contacts were the robot's fault (the array form of :func:`classify_contact`).

    Args:
        robot_speed: The robot's speed at the moment of each contact [m/s] (its magnitude
            counts: reversing into someone is moving too).
        closing: The robot's closing speed on the person at that moment [m/s]
            (:func:`closing_speed`); broadcast against ``robot_speed``.
        speed_threshold: Speed above which the robot counts as moving [m/s].
        closing_threshold: Closing speed above which the robot counts as closing in [m/s].

    Returns:
        ``True`` where the contact is the robot's fault, ``False`` where it is passive.

    Raises:
        ConfigError: For non-finite values, negative thresholds or shapes that do not
            broadcast.
    """
    speed = _finite_array(robot_speed, "robot_speed")
    approach = _finite_array(closing, "closing_speed")
    moving = _threshold(speed_threshold, "speed_threshold")
    closing_in = _threshold(closing_threshold, "closing_threshold")
    try:
        result: NDArray[np.bool_] = np.logical_or(np.abs(speed) > moving, approach > closing_in)
    except ValueError as exc:
        raise ConfigError(f"robot_speed and closing_speed do not broadcast: {exc}") from exc
    return result


def classify_contact(
    robot_speed: float,
    closing: float,
    *,
    speed_threshold: float = CONTACT_SPEED_THRESHOLD,
    closing_threshold: float = FAULT_CLOSING_THRESHOLD,
) -> ContactKind:
    """Whether one contact with a person was the robot's fault or passive.

    A contact is ``"at_fault"`` when, at the moment of contact, the robot was moving (speed
    above ``speed_threshold``) or closing on the person (closing speed above
    ``closing_threshold``); otherwise it is ``"passive"``: the person walked into a robot that
    stood (nearly) still or was moving away.

    Example:
        >>> classify_contact(0.8, 0.5)
        'at_fault'
        >>> classify_contact(0.0, 0.0)
        'passive'

    Args:
        robot_speed: The robot's speed at the moment of contact [m/s].
        closing: The robot's closing speed on the person [m/s] (:func:`closing_speed`).
        speed_threshold: Speed above which the robot counts as moving [m/s].
        closing_threshold: Closing speed above which the robot counts as closing in [m/s].

    Raises:
        ConfigError: For a non-finite speed or a negative threshold.
    """
    for value, what in ((robot_speed, "robot_speed"), (closing, "closing_speed")):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
            raise ConfigError(f"{what} must be a number, got {value!r}")
    fault = contacts_at_fault(
        robot_speed,
        closing,
        speed_threshold=speed_threshold,
        closing_threshold=closing_threshold,
    )
    return "at_fault" if bool(fault) else "passive"
