"""Guesses for stationary points: too close to an obstacle plane, or standing in someone's way.

After a contact, or when pushed there, no plan can restore the clearance at once: the
clearance of those planes is lowered to the current one (:func:`relax_halfspaces`), and the
solvers start from a guess that turns away first (:func:`escape_guess`), because standing
still facing the obstacle is a stationary point of the problem. Standing facing someone who
walks at the robot is one too: :func:`sidestep_headings` and :func:`turn_and_go` make the
guesses that step aside.
"""

from __future__ import annotations

import math

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.mpc._config import MPCConfig
from heyrobot.mpc._problem import NX

__all__ = ["escape_guess", "relax_halfspaces", "sidestep_headings", "turn_and_go"]


def relax_halfspaces(hs: FloatArray, x0: FloatArray, full: float) -> bool:
    """Relax, in place, the planes the robot is already too close to; True if any.

    Args:
        hs: The packed halfspace rows ``(N + 1, H, 3)``, ``a . p <= b - full``.
        x0: The current state.
        full: The wall clearance subtracted from every row's ``b``.
    """
    b = hs[:, :, 2] + full  # the free-space bound a . p <= b
    d0 = b - (hs[:, :, 0] * x0[0] + hs[:, :, 1] * x0[1])  # clearance now, per row
    close = (d0 >= 0.0) & (d0 < full - 1e-6)
    # Only when the robot is too close to a plane of the next stage (else planes of far
    # stages, e.g. the back of a box around a seed ahead, would trigger it all the time).
    if not close[1].any():
        return False
    # Never closer to those planes than now (1 mm of slack); later ticks tighten the
    # bound again as the robot moves away, until the full clearance is back.
    hs[:, :, 2] = np.where(close, b - (d0 - 1e-3), hs[:, :, 2])
    return True


def escape_guess(
    config: MPCConfig, x0: FloatArray, hs: FloatArray, ref: float, guess: FloatArray
) -> FloatArray:
    """A guess that turns in place to the free-space side, then drives off.

    Standing still facing an obstacle is a stationary point of the problem (at v = 0
    the position does not depend on the heading to first order), so solvers started
    from "stay" stay. The guess turns at full rate towards the reference direction
    (or straight away from the closest violated plane if that points into it) and then
    accelerates gently.

    Args:
        config: The MPC configuration.
        x0: The current state ``(x, y, theta, v)``.
        hs: The next stage's packed halfspace rows ``(H, 3)``.
        ref: The reference heading at stage 0 [rad].
        guess: This tick's guess ``(N + 1, NX + NU)`` (its progress at stage 0 is kept).

    Returns:
        The flat decision vector of the escape.
    """
    values = hs[:, 0] * x0[0] + hs[:, 1] * x0[1] - hs[:, 2]
    worst = int(np.argmax(values))
    away = math.atan2(-hs[worst, 1], -hs[worst, 0])
    if hs[worst, 0] * math.cos(ref) + hs[worst, 1] * math.sin(ref) < 0.0:
        away = ref
    return turn_and_go(config, x0, away, guess)


def turn_and_go(
    config: MPCConfig,
    x0: FloatArray,
    heading: float,
    guess: FloatArray,
    *,
    keep_speed: bool = False,
) -> FloatArray:
    """A guess that turns at full rate to ``heading``, then accelerates gently.

    Args:
        config: The MPC configuration.
        x0: The current state ``(x, y, theta, v)``.
        heading: The heading to drive off in [rad].
        guess: This tick's guess ``(N + 1, NX + NU)`` (its progress at stage 0 is kept).
        keep_speed: Turn at the current speed (an arc) instead of braking to turn in place.

    Returns:
        The flat decision vector.
    """
    cfg = config
    n, dt = cfg.horizon, cfg.dt
    lim = cfg.limits
    z = guess.copy()
    x, y, th, v = (float(value) for value in x0)
    s = float(z[0, 4])
    for k in range(n + 1):
        z[k, :NX] = (x, y, th, v, s)
        if k == n:
            break
        err = math.remainder(heading - th, 2.0 * math.pi)
        om = max(-lim.omega_max, min(lim.omega_max, err / dt))
        if abs(err) < 0.3:
            a = 0.5 * lim.a_max
        elif v > 0 and not keep_speed:
            a = max(lim.a_min, -v / dt)
        else:
            a = 0.0
        z[k, NX:] = (a, om)
        x += dt * v * math.cos(th)
        y += dt * v * math.sin(th)
        s += dt * v
        th += dt * om
        v = min(max(v + dt * a, lim.v_min), lim.v_max)
    z[n, NX:] = z[n - 1, NX:]
    flat: FloatArray = z.reshape(-1)
    return flat


def sidestep_headings(
    x0: FloatArray,
    humans: FloatArray,
    axes: FloatArray,
    count: int,
    *,
    dt: float,
    window: float,
    reach: float,
) -> tuple[float, float] | None:
    """The two headings square to the path of the person predicted to walk closest past
    the robot's position within ``window`` after the horizon, or ``None`` if nobody comes
    within ``reach`` of it.

    Standing still facing someone walking at it is a stationary point of the problem (at
    ``v = 0`` the position does not depend on the heading to first order): solvers started
    from "stay" can only brake or back off along the heading. These headings seed guesses
    that turn away first (:func:`turn_and_go`).

    Args:
        x0: The current state.
        humans: The predicted positions per stage and slot ``(N + 1, K, 2)``.
        axes: Each person's direction of motion per stage and slot ``(N + 1, K, 2)``.
        count: Slots in use.
        dt: The MPC step [s].
        window: How far beyond the horizon the paths are extrapolated [s].
        reach: Distance [m] within which a passing person counts.
    """
    if count == 0:
        return None
    people = humans[:, :count]
    velocity = (people[-1] - people[-2]) / dt
    later = people[-1][None] + velocity[None] * np.linspace(0.0, window, 7)[:, None, None]
    track = np.concatenate([people, later], axis=0)  # (S, count, 2)
    distance = np.hypot(track[..., 0] - x0[0], track[..., 1] - x0[1]).min(axis=0)
    moving = np.hypot(velocity[:, 0], velocity[:, 1]) > 0.2
    distance = np.where(moving, distance, np.inf)
    closest = int(np.argmin(distance))
    if not distance[closest] < reach:
        return None
    ex, ey = axes[0, closest]
    across = math.atan2(ex, -ey)  # the person's left
    return across, math.remainder(across + math.pi, 2.0 * math.pi)
