"""The MPC's failure contract without a solver: the shifted previous plan, or a stop.

When no solver attempt of a tick is accepted, the single MPC re-simulates its previous plan
shifted by one step (if that is still clear of this tick's predictions), else brakes: the
stop at full deceleration that keeps clearest of people and obstacle planes. A state that
cannot be planned from (NaN, inf, out of range) gets a straight stop computed here too.
Everything here works on arrays; the solver packs and stores.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.dynamics import UnicycleModel
from heyrobot.mpc._config import MPCConfig
from heyrobot.mpc._plan import MAX_STATE
from heyrobot.mpc._problem import NU, NX
from heyrobot.mpc._safety import brake_inputs, collision_violation, rollout

__all__ = [
    "best_stop",
    "blind_stop",
    "shift_tolerance",
    "shifted_plan",
    "stored_trajectory",
    "terminal_violation",
]


def shifted_plan(
    model: UnicycleModel,
    config: MPCConfig,
    x0: FloatArray,
    previous_inputs: FloatArray,
    humans_xy: FloatArray,
    inv_r2: FloatArray,
    halfspaces: FloatArray,
    terminal: Callable[[FloatArray], float],
    *,
    axes: FloatArray | None = None,
    shares: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray] | None:
    """The previous plan's inputs shifted by one step, re-simulated from ``x0``, if clear.

    Args:
        model: The robot model.
        config: The MPC configuration.
        x0: The current state ``(x, y, theta, v)``.
        previous_inputs: The previous plan's inputs ``(N, 2)``.
        humans_xy: This tick's slot positions ``(N + 1, K, 2)``.
        inv_r2: Their inverse squared radii ``(N + 1, K)``.
        halfspaces: This tick's normalised halfspace rows ``(N + 1, H, 3)``.
        terminal: The terminal-constraint value at a plan's last state
            (see :func:`terminal_violation`).
        axes: Each person's direction of motion per stage ``(N + 1, K, 2)``.
        shares: The shares of the speed-dependent clearance kept across it and in front
            of the person ``(N + 1, K)`` each.

    Returns:
        States ``(N + 1, 4)`` and inputs ``(N, 2)``, or ``None`` if they collide (beyond
        :func:`shift_tolerance`).
    """
    inputs = np.vstack([previous_inputs[1:], previous_inputs[-1:]])
    states = rollout(model, x0, inputs, config.dt)
    violation = collision_violation(
        states[:, :2],
        humans_xy,
        inv_r2,
        halfspaces,
        speeds=states[:, 3],
        stop_clearance=config.stop_clearance_coefficients,
        axes=axes,
        shares=shares,
    )
    tolerance = shift_tolerance(config)
    if violation <= tolerance:
        violation = max(violation, terminal(states[-1]))
    if violation <= tolerance:
        return states, inputs
    return None


def shift_tolerance(config: MPCConfig) -> float:
    """How far the shifted previous plan may violate a collision row and still be used.

    The solvers' plans hold within ``constraint_tol``; an RTI iterate is accepted with small
    dynamics defects, so re-simulated one step on it can come a few millimetres closer than
    planned. Braking instead, in front of someone walking on, gets the robot walked into
    while it still moves: the plan stays usable as long as it keeps at least half the
    ``safety_margin`` (the row value ``2 d / r`` of coming ``d`` closer than the contact
    distance ``r``, in metres for the corridor rows).
    """
    half = 0.5 * config.safety_margin
    return max(config.constraint_tol, min(half, 2.0 * half / config.min_distance))


def best_stop(
    model: UnicycleModel,
    config: MPCConfig,
    x0: FloatArray,
    humans_xy: FloatArray,
    inv_r2: FloatArray,
    halfspaces: FloatArray,
) -> tuple[FloatArray, FloatArray, float]:
    """The stop at full deceleration that keeps clearest of this tick's predictions.

    Straight, or turning at full or half angular speed to either side while braking (a
    small set of braking manoeuvres, as in passive-safety planners): the one whose
    closest approach to a person (or an obstacle plane) while the robot still moves is
    the largest; straight on a tie. Once at rest, the robot stays. With
    ``config.brake_turns`` off it is always straight; ``model`` brakes at its ``a_min``
    (the solver hands it a model whose ``a_min`` is ``-config.braking``).

    Returns:
        States ``(N + 1, 4)``, inputs ``(N, 2)`` and the angular speed turned at.
    """
    cfg = config
    n, dt = cfg.horizon, cfg.dt
    base = brake_inputs(model, float(x0[3]), n, cfg.dt)
    moving = np.abs(x0[3] + np.cumsum(base[:, 0]) * dt) > 1e-9
    moving = np.concatenate(([True], moving[:-1]))  # the step that reaches rest turns too
    omega_max = cfg.limits.omega_max
    last = int(np.count_nonzero(moving)) + 1
    turns: tuple[float, ...] = (0.0,)  # at rest already: nothing to turn
    if abs(float(x0[3])) >= 1e-9 and cfg.brake_turns:
        turns = (0.0, omega_max, -omega_max, 0.5 * omega_max, -0.5 * omega_max)
    best: tuple[float, FloatArray, FloatArray, float] = (math.inf, base, base, 0.0)
    for turn in turns:
        inputs = base.copy()
        inputs[:, 1] = np.where(moving, turn, 0.0)
        states = rollout(model, x0, inputs, dt)
        worst = collision_violation(
            states[: last + 1, :2],
            humans_xy[: last + 1],
            inv_r2[: last + 1],
            halfspaces[: last + 1],
        )
        if worst < best[0] - 1e-9 or turn == 0.0:
            best = (worst, states, inputs, turn)
    return best[1], best[2], best[3]


def terminal_violation(
    check: Callable[..., object] | None,
    last: FloatArray,
    stage_before: FloatArray,
    stage_last: FloatArray,
) -> float:
    """The largest terminal-constraint value at the last state ``(x, y, theta, v)`` of a
    plan under this tick's parameters (``<= 0``: the stop from there is clear).

    Args:
        check: The compiled terminal check ``(x_N, p_{N-1}, p_N) -> values``, or ``None``
            when the problem has no terminal constraints.
        last: The plan's last state.
        stage_before: The parameters of stage ``N - 1``.
        stage_last: The parameters of stage ``N``.
    """
    if check is None:
        return -math.inf
    x_n = np.array([last[0], last[1], last[2], last[3], 0.0])
    values = np.asarray(check(x_n, stage_before, stage_last)).reshape(-1)
    return float(values.max()) if values.size else -math.inf


def blind_stop(
    model: UnicycleModel, config: MPCConfig, x0: FloatArray, predicted_speed: float
) -> tuple[FloatArray, FloatArray]:
    """A straight stop at maximum deceleration from a state that cannot be planned from.

    The speed it brakes from is the measured one if that is finite, else
    ``predicted_speed`` (what the previous plan or stop predicted for now) if finite, else
    ``v_max`` (the worst case). Planned entries are NaN where the state is unknown.

    Returns:
        States ``(N + 1, 4)`` (stage 0 is ``x0`` as measured) and inputs ``(N, 2)``.
    """
    cfg = config
    lim = cfg.limits
    v = float(x0[3])
    if not (math.isfinite(v) and abs(v) <= MAX_STATE):
        v = predicted_speed if math.isfinite(predicted_speed) else lim.v_max
    v = min(max(v, lim.v_min), lim.v_max)
    inputs = brake_inputs(model, v, cfg.horizon, cfg.dt)
    start_state = np.array(x0, dtype=float)
    start_state[3] = v
    start_state[~np.isfinite(start_state) | (np.abs(start_state) > MAX_STATE)] = math.nan
    with np.errstate(invalid="ignore"):
        states = rollout(model, start_state, inputs, cfg.dt)
    states[0] = x0
    return states, inputs


def stored_trajectory(
    states: FloatArray, inputs: FloatArray, s0: float, dt: float
) -> tuple[FloatArray, FloatArray]:
    """A plan made without a solver as the solver's decision vector (the next warm start).

    Returns:
        The decision vector per stage ``(N + 1, NX + NU)`` (the last stage's inputs are
        zero) and the progress per stage ``(N + 1,)``, ``s0`` plus the distance driven.
    """
    n = inputs.shape[0]
    advance = states[:-1, 3] * dt + 0.5 * dt * dt * inputs[:, 0]
    steps = np.concatenate(([0.0], np.cumsum(advance)))
    progress: FloatArray = s0 + steps
    z = np.zeros((n + 1, NX + NU))
    z[:, :4] = states
    z[:, 4] = progress
    z[:n, NX:] = inputs
    return z, progress
