"""The navigator's calls into a robot backend and what it reads off an observation."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot._validate import is_number
from heyrobot.errors import HeyRobotError, RobotError
from heyrobot.robots import Observation

__all__ = ["human_arrays", "initial_time", "robot_call"]

_R = TypeVar("_R")


def robot_call(what: str, call: Callable[..., _R], *args: Any, **kwargs: Any) -> _R:
    """Call a robot backend; anything but a HeyRobotError is wrapped in RobotError."""
    try:
        return call(*args, **kwargs)
    except HeyRobotError:
        raise
    except Exception as exc:
        raise RobotError(f"the robot's {what}() failed: {type(exc).__name__}: {exc}") from exc


def initial_time(obs: Observation) -> float:
    t = getattr(obs, "time", math.nan)
    if is_number(t) and math.isfinite(t):
        return float(t)
    return 0.0


def human_arrays(obs: Observation) -> tuple[FloatArray, FloatArray]:
    if not obs.humans:
        return np.zeros((0, 2)), np.zeros(0)
    humans = np.array([(h.x, h.y) for h in obs.humans], dtype=float)
    radii = np.array([h.radius for h in obs.humans], dtype=float)
    return humans, radii
