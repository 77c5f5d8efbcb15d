"""Predicting where people will be: what the MPC's human constraints are built from.

A :class:`HumanPredictor` maps the tracked humans to their predicted positions over the MPC
horizon. The paper uses the constant-velocity assumption
(:class:`ConstantVelocityPredictor`); a learned or social-force predictor can be plugged in
by implementing the same one-method protocol.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError
from heyrobot.robots import HumanState

__all__ = ["ConstantVelocityPredictor", "HumanPredictor"]


@runtime_checkable
class HumanPredictor(Protocol):
    """Predicts human positions over a horizon."""

    def predict(self, humans: Sequence[HumanState], horizon: int, dt: float) -> FloatArray:
        """Predicted positions of ``humans``.

        Args:
            humans: The tracked humans, in the order the result uses.
            horizon: Number of prediction steps ``N``.
            dt: Step length [s].

        Returns:
            Array ``(horizon + 1, len(humans), 2)``; index 0 is the current position.
        """
        ...


def _check_horizon(horizon: int, dt: float) -> None:
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 0:
        raise ConfigError(
            f"horizon must be a non-negative integer number of steps, got {horizon!r}"
        )
    if not (math.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"dt must be a positive number of seconds, got {dt!r}")


@dataclass(frozen=True, kw_only=True)
class ConstantVelocityPredictor:
    """Every person keeps its current velocity: ``p_k = p_0 + k dt v``."""

    max_speed: float | None = None
    """If set, velocities are scaled down to at most this speed [m/s] (guards against
    tracker spikes)."""

    def __post_init__(self) -> None:
        if self.max_speed is not None and not (
            math.isfinite(self.max_speed) and self.max_speed > 0
        ):
            raise ConfigError(f"max_speed must be a positive speed or None, got {self.max_speed!r}")

    def predict(self, humans: Sequence[HumanState], horizon: int, dt: float) -> FloatArray:
        """Positions ``(horizon + 1, n, 2)`` under constant velocity (see the protocol)."""
        _check_horizon(horizon, dt)
        n = len(humans)
        if n == 0:
            return np.zeros((int(horizon) + 1, 0, 2))
        state = np.array([(h.x, h.y, h.vx, h.vy) for h in humans], dtype=float)
        position, velocity = state[:, :2], state[:, 2:]
        if self.max_speed is not None:
            speed = np.hypot(velocity[:, 0], velocity[:, 1])
            scale = np.minimum(1.0, self.max_speed / np.maximum(speed, 1e-12))
            velocity = velocity * scale[:, None]
        steps = np.arange(int(horizon) + 1, dtype=float)[:, None, None] * dt
        result: FloatArray = position[None, :, :] + steps * velocity[None, :, :]
        return result
