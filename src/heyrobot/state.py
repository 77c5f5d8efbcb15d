"""The robot's state and command: the small types the planner and every backend share.

This module sits at the bottom of the package (it imports only numpy), so the MPC can speak
of states and commands without importing the robot backends. ``heyrobot.robots`` re-exports
both names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heyrobot._typing import FloatArray

__all__ = ["Command", "RobotState"]


@dataclass(frozen=True, kw_only=True)
class RobotState:
    """Pose and speed of the robot (the unicycle state)."""

    x: float
    """Position x [m] in the world frame."""
    y: float
    """Position y [m] in the world frame."""
    theta: float
    """Heading [rad], counter-clockwise from the x axis."""
    v: float
    """Forward speed [m/s]."""
    omega: float = 0.0
    """Measured angular speed [rad/s] (informative; not part of the MPC state)."""

    def as_array(self) -> FloatArray:
        """The MPC state vector ``(x, y, theta, v)``."""
        return np.array([self.x, self.y, self.theta, self.v], dtype=float)


@dataclass(frozen=True, kw_only=True)
class Command:
    """The MPC's command: linear acceleration and angular speed."""

    a: float
    """Linear acceleration [m/s^2]."""
    omega: float
    """Angular speed [rad/s]."""

    @classmethod
    def zero(cls) -> Command:
        """A command that keeps speed and heading rate at zero acceleration and rotation."""
        return cls(a=0.0, omega=0.0)
