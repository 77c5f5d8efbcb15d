"""Numpy helpers for the failure contract: rollouts, collision checks and braking."""

from __future__ import annotations

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.dynamics import UnicycleModel

__all__ = ["SPEED_SMOOTHING", "brake_inputs", "collision_violation", "rollout", "smooth_abs"]


def rollout(model: UnicycleModel, x0: FloatArray, inputs: FloatArray, dt: float) -> FloatArray:
    """States ``(N + 1, 4)`` reached from ``x0`` under ``inputs`` ``(N, 2)`` (saturating)."""
    states = np.empty((inputs.shape[0] + 1, 4))
    states[0] = x0
    for k in range(inputs.shape[0]):
        states[k + 1] = model.step(states[k], inputs[k], dt)
    return states


def brake_inputs(model: UnicycleModel, v0: float, horizon: int, dt: float) -> FloatArray:
    """Inputs ``(N, 2)`` of a straight stop at maximum deceleration (``omega = 0``).

    Forwards the robot brakes at ``a_min``, reversing at ``a_max``; the step that reaches
    standstill is shortened so the speed ends at 0 (never driven beyond it), and the robot
    then stays at rest.
    """
    lim = model.limits
    inputs = np.zeros((horizon, 2))
    v = float(v0)
    for k in range(horizon):
        if v > 0.0:
            a = max(lim.a_min, -v / dt)
        elif v < 0.0:
            a = min(lim.a_max, -v / dt)
        else:
            a = 0.0
        inputs[k, 0] = a
        v = v + a * dt
        if abs(v) < 1e-12:
            v = 0.0
    return inputs


def collision_violation(
    positions: FloatArray,
    humans: FloatArray,
    inv_r2: FloatArray,
    halfspaces: FloatArray,
    skip_first: bool = True,
    *,
    speeds: FloatArray | None = None,
    stop_clearance: tuple[float, float] = (0.0, 0.0),
) -> float:
    """Largest collision-constraint value of a trajectory (``<= 0`` when collision-free).

    The human rows are those of the MPC, ``(1 + m(v) / r)^2 - |p - o|^2 / r^2`` with
    ``m(v) = c1 |v| + c2 v^2`` (``stop_clearance = (c1, c2)``, see
    :meth:`~heyrobot.mpc.MPCConfig.stop_clearance`).

    Args:
        positions: Robot positions per stage ``(S, 2)``.
        humans: Human positions per stage ``(S, K, 2)``.
        inv_r2: ``1 / r^2`` per stage and human ``(S, K)``.
        halfspaces: Rows ``[a_x, a_y, b']`` per stage ``(S, H, 3)``, ``a`` normalised and the
            robot radius already subtracted from ``b``.
        skip_first: Ignore stage 0 (the current state cannot be changed).
        speeds: Robot speed per stage ``(S,)``; needed for a speed-dependent clearance.
        stop_clearance: ``(c1, c2)`` of the speed-dependent clearance.
    """
    start = 1 if skip_first else 0
    pos = positions[start:]
    worst = -np.inf
    if humans.shape[1] > 0:
        d = pos[:, None, :] - humans[start:]
        q2 = inv_r2[start:]
        lead: float | FloatArray = 1.0
        c1, c2 = stop_clearance
        if speeds is not None and (c1 > 0.0 or c2 > 0.0):
            magnitude = smooth_abs(np.asarray(speeds, dtype=float)[start:])
            grow = c1 * magnitude + c2 * magnitude * magnitude
            lead = (1.0 + grow[:, None] * np.sqrt(q2)) ** 2
        g = lead - np.einsum("skj,skj->sk", d, d) * q2
        worst = max(worst, float(np.max(g)))
    if halfspaces.shape[1] > 0:
        hs = halfspaces[start:]
        g = np.einsum("shj,sj->sh", hs[:, :, :2], pos) - hs[:, :, 2]
        worst = max(worst, float(np.max(g)))
    return worst


SPEED_SMOOTHING = 0.01
"""``eps`` [m/s] of the smooth speed magnitude ``sqrt(v^2 + eps^2) - eps``."""


def smooth_abs(v: FloatArray) -> FloatArray:
    """``sqrt(v^2 + eps^2) - eps``: ``|v|`` within ``eps``, 0 at rest, smooth (numpy)."""
    out: FloatArray = np.sqrt(v * v + SPEED_SMOOTHING**2) - SPEED_SMOOTHING
    return out
