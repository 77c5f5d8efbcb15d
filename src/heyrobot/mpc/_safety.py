"""Numpy helpers for the failure contract: rollouts, collision checks and braking."""

from __future__ import annotations

from typing import Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.dynamics import UnicycleModel

__all__ = [
    "SPEED_SMOOTHING",
    "brake_inputs",
    "collision_violation",
    "deviation_shares",
    "human_row",
    "rollout",
    "smooth_abs",
]


def human_row(
    dx: Any,
    dy: Any,
    axis: tuple[Any, Any],
    shares: tuple[Any, Any],
    inv_r2: Any,
    grow: Any,
) -> Any:
    """The collision row of one person (``<= 0`` when clear), CasADi or numpy.

    The clearance is the contact distance ``r = 1 / sqrt(inv_r2)`` (radii, margin, chord
    inflation) plus the speed-dependent clearance ``m = grow`` where a person can get to
    (docs/safety.md): ``r + m`` behind them along their predicted motion ``axis`` (a unit
    vector: they can stop or turn back at once), ``r + ahead m`` in front of them (they
    can hardly speed up) and ``r + lateral m`` to their sides (they depart sideways only by
    turning), with ``shares = (lateral, ahead)``: two half ellipses joined at the person's
    sides. The row is ``(B / r)^2 - (d_a^2 B^2 / A^2 + d_l^2) / r^2``, ``A = r + m`` or
    ``r + ahead m`` the semi-axis on the robot's side, ``B = r + lateral m``, ``d_a`` and
    ``d_l`` the offset ``(dx, dy)`` of the robot from the person along and across the axis;
    the disc row ``(1 + m / r)^2 - |d|^2 / r^2`` when both shares are 1. It is continuous
    with a continuous gradient where the halves meet (``d_a = 0``).
    """
    ex, ey = axis
    lateral, ahead = shares
    root = inv_r2**0.5
    d_a = dx * ex + dy * ey
    d_l = dy * ex - dx * ey
    if isinstance(d_a, np.ndarray) or isinstance(d_a, float):
        front: Any = np.where(d_a > 0.0, ahead, 1.0)
    else:
        import casadi as ca

        front = ca.if_else(d_a > 0, ahead, 1.0)
    along = 1 + front * grow * root
    across = 1 + lateral * grow * root
    ratio = across / along
    return across * across - (d_a * d_a * ratio * ratio + d_l * d_l) * inv_r2


WALKING_SPEED = 0.5
"""Speed [m/s] from which a person counts as walking for :func:`lateral_share` (below it,
the clearance across their motion shrinks linearly from the full one)."""


def deviation_shares(
    speed: FloatArray, lateral: float, ahead: float
) -> tuple[FloatArray, FloatArray]:
    """The shares of the speed-dependent clearance kept across a person's direction of
    motion and in front of them (see :func:`human_row`).

    Someone standing can step off in any direction (1: a disc); someone walking at
    :data:`WALKING_SPEED` or faster departs sideways from their line only by turning and can
    hardly speed up, while they can stop or turn back at once (``lateral``, ``ahead``). In
    between, linear.

    Args:
        speed: The person's predicted speed per stage and slot [m/s].
        lateral: :attr:`~heyrobot.mpc.MPCConfig.human_deviation_lateral`.
        ahead: :attr:`~heyrobot.mpc.MPCConfig.human_deviation_ahead`.
    """
    walking = np.minimum(np.asarray(speed, dtype=float) / WALKING_SPEED, 1.0)
    across: FloatArray = 1.0 - (1.0 - lateral) * walking
    front: FloatArray = 1.0 - (1.0 - ahead) * walking
    return across, front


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
    axes: FloatArray | None = None,
    shares: tuple[FloatArray, FloatArray] | None = None,
) -> float:
    """Largest collision-constraint value of a trajectory (``<= 0`` when collision-free).

    The human rows are those of the MPC (:func:`human_row`), with the speed-dependent
    clearance ``m(v) = c1 |v| + c2 v^2`` (``stop_clearance = (c1, c2)``, see
    :meth:`~heyrobot.mpc.MPCConfig.stop_clearance`) along each person's predicted motion
    and its ``shares`` across it and in front of the person.

    Args:
        positions: Robot positions per stage ``(S, 2)``.
        humans: Human positions per stage ``(S, K, 2)``.
        inv_r2: ``1 / r^2`` per stage and human ``(S, K)``.
        halfspaces: Rows ``[a_x, a_y, b']`` per stage ``(S, H, 3)``, ``a`` normalised and the
            robot radius already subtracted from ``b``.
        skip_first: Ignore stage 0 (the current state cannot be changed).
        speeds: Robot speed per stage ``(S,)``; needed for a speed-dependent clearance.
        stop_clearance: ``(c1, c2)`` of the speed-dependent clearance.
        axes: Direction of each person's motion per stage ``(S, K, 2)`` (unit vectors);
            without, the clearance is a disc.
        shares: The shares of the clearance across that direction and in front of the
            person ``(S, K)`` each (:func:`deviation_shares`).
    """
    start = 1 if skip_first else 0
    pos = positions[start:]
    worst = -np.inf
    if humans.shape[1] > 0:
        d = pos[:, None, :] - humans[start:]
        q2 = inv_r2[start:]
        c1, c2 = stop_clearance
        if speeds is not None and (c1 > 0.0 or c2 > 0.0):
            magnitude = smooth_abs(np.asarray(speeds, dtype=float)[start:])
            grow = (c1 * magnitude + c2 * magnitude * magnitude)[:, None]
            if axes is None or shares is None:
                pair: tuple[Any, Any] = (1.0, 0.0)
                share: tuple[Any, Any] = (1.0, 1.0)
            else:
                pair = (axes[start:, :, 0], axes[start:, :, 1])
                share = (shares[0][start:], shares[1][start:])
            g = human_row(d[..., 0], d[..., 1], pair, share, q2, grow)
        else:
            g = 1.0 - np.einsum("skj,skj->sk", d, d) * q2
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
