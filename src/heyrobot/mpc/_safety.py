"""Numpy helpers for the failure contract: rollouts, collision checks and braking."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from heyrobot.dynamics import UnicycleModel

__all__ = ["brake_inputs", "collision_violation", "rollout"]

FloatArray = NDArray[np.float64]


def rollout(model: UnicycleModel, x0: FloatArray, inputs: FloatArray, dt: float) -> FloatArray:
    """States ``(N + 1, 4)`` reached from ``x0`` under ``inputs`` ``(N, 2)`` (saturating)."""
    states = np.empty((inputs.shape[0] + 1, 4))
    states[0] = x0
    for k in range(inputs.shape[0]):
        states[k + 1] = model.step(states[k], inputs[k], dt)
    return states


def brake_inputs(model: UnicycleModel, v0: float, horizon: int, dt: float) -> FloatArray:
    """Inputs ``(N, 2)`` of a straight stop at maximum deceleration (``omega = 0``).

    The deceleration of the last step before standstill is reduced so the speed ends at
    ``max(v_min, 0)`` instead of being driven below it.
    """
    lim = model.limits
    inputs = np.zeros((horizon, 2))
    v = float(v0)
    floor = max(lim.v_min, 0.0)
    for k in range(horizon):
        a = max(lim.a_min, (floor - v) / dt) if v > floor else 0.0
        inputs[k, 0] = a
        v = v + a * dt
    return inputs


def collision_violation(
    positions: FloatArray,
    humans: FloatArray,
    inv_r2: FloatArray,
    halfspaces: FloatArray,
    skip_first: bool = True,
) -> float:
    """Largest collision-constraint value of a trajectory (``<= 0`` when collision-free).

    Args:
        positions: Robot positions per stage ``(S, 2)``.
        humans: Human positions per stage ``(S, K, 2)``.
        inv_r2: ``1 / r^2`` per stage and human ``(S, K)``.
        halfspaces: Rows ``[a_x, a_y, b']`` per stage ``(S, H, 3)``, ``a`` normalised and the
            robot radius already subtracted from ``b``.
        skip_first: Ignore stage 0 (the current state cannot be changed).
    """
    start = 1 if skip_first else 0
    pos = positions[start:]
    worst = -np.inf
    if humans.shape[1] > 0:
        d = pos[:, None, :] - humans[start:]
        g = 1.0 - np.einsum("skj,skj->sk", d, d) * inv_r2[start:]
        worst = max(worst, float(np.max(g)))
    if halfspaces.shape[1] > 0:
        hs = halfspaces[start:]
        g = np.einsum("shj,sj->sh", hs[:, :, :2], pos) - hs[:, :, 2]
        worst = max(worst, float(np.max(g)))
    return worst
