"""The solver cascade of one tick: which solvers run in which order, and the plans it makes
from their results (accepted, failed, or deferred to later in the tick)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import SolverError
from heyrobot.mpc._attempt import Attempt
from heyrobot.mpc._config import MPCConfig, NLPSolverName
from heyrobot.mpc._fallback import stored_trajectory
from heyrobot.mpc._plan import Plan, PlanStatus
from heyrobot.mpc._problem import NU, NX
from heyrobot.state import Command

__all__ = [
    "FALLBACK_EVERY",
    "Pending",
    "Step",
    "attempt_order",
    "failed_plan",
    "optimal_plan",
    "start_guess",
    "stored_plan",
]

FALLBACK_EVERY = 3
"""While ticks keep failing, the converging fallback runs on every third failed tick."""


class Step(NamedTuple):
    """One attempt of a tick's cascade."""

    solver: NLPSolverName
    """The solver that runs."""
    start: FloatArray
    """Its start point (the flat initial guess)."""
    yielding: bool
    """Whether the rows keeping the rest point out of people's paths are on."""
    rti_steps: int
    """RTI steps it may take."""
    sidestep: bool
    """Whether it is one of the guesses that step aside (the cheaper one that succeeds is
    taken, after all of them ran)."""


def attempt_order(
    primary: NLPSolverName,
    fallback: NLPSolverName | None,
    *,
    failed_ticks: int,
    converge_next: bool,
    warm: bool,
) -> list[NLPSolverName]:
    """The solvers of a tick, in order.

    Warm: the primary solver, then the fallback. After a failed tick: the converging
    fallback first, then the primary. With no warm start at all (first tick, after a reset)
    RTI is iterated first (cheap from the constant-velocity guess), then the fallback. While
    ticks keep failing (typically an infeasible problem, where an interior-point fallback
    spends tens of milliseconds before giving up), the fallback runs only on every
    :data:`FALLBACK_EVERY`-th failed tick.
    """
    if fallback is None:
        return [primary]
    if failed_ticks and failed_ticks % FALLBACK_EVERY:
        return [primary]
    if converge_next and warm:
        return [fallback, primary]
    return [primary, fallback]


@dataclass(frozen=True)
class Pending:
    """What a failed ``solve(..., defer_converging=True)`` left for later in the tick."""

    x0: FloatArray
    """The state the tick plans from."""
    start: float
    """When the tick started (``time.perf_counter()``)."""
    order: list[Step]
    """The deferred attempts."""
    attempts: list[str]
    """What the attempts so far said."""
    iterations: int
    """Iterations spent so far."""
    relaxed: bool
    """Whether the corridor clearance was relaxed this tick."""


def optimal_plan(
    config: MPCConfig, attempt: Attempt, name: str, iterations: int, start: float
) -> Plan:
    """The plan of an accepted attempt (status ``"optimal"``), its first input clipped to
    the actuator limits."""
    n = config.horizon
    z = attempt.z.reshape(n + 1, NX + NU)
    xs = z[:, :NX]
    us = z[:n, NX:]
    lim = config.limits
    command = Command(
        a=min(max(float(us[0, 0]), lim.a_min), lim.a_max),
        omega=min(max(float(us[0, 1]), -lim.omega_max), lim.omega_max),
    )
    return Plan(
        command=command,
        states=xs[:, :4].copy(),
        inputs=us.copy(),
        status="optimal",
        cost=attempt.cost,
        iterations=iterations,
        solve_time_s=time.perf_counter() - start,
        message=name,
        progress=xs[:, 4].copy(),
        solver=name,
    )


def failed_plan(
    config: MPCConfig, guess: FloatArray, start: float, iterations: int, reason: str
) -> Plan:
    """A plan that reports a failed tick without computing a fallback, for a candidate that
    is never executed when it fails: status ``"brake"``, the states of ``guess``
    ``(N + 1, NX + NU)``."""
    n = config.horizon
    return Plan(
        command=Command(a=config.limits.a_min, omega=0.0),
        states=guess[:, :4].copy(),
        inputs=guess[:n, NX:].copy(),
        status="brake",
        cost=math.nan,
        iterations=iterations,
        solve_time_s=time.perf_counter() - start,
        message=f"failed ({reason})",
        progress=guess[:, 4].copy(),
        solver="none",
    )


def start_guess(
    z: FloatArray,
    x0: FloatArray,
    s0: float,
    previous: FloatArray | None,
    dt: float,
    initial: tuple[FloatArray, FloatArray] | None = None,
) -> None:
    """Write the tick's start point into ``z`` ``(N + 1, NX + NU)``.

    The previous plan ``previous`` shifted by one stage (its last stage extrapolated with the
    last inputs, the progress moved to ``s0``, the heading unwrapped to the robot's), or a
    constant-velocity guess along the heading without one; stage 0 is the state ``x0`` at
    progress ``s0``. An ``initial`` guess (states ``(N + 1, 4)``, inputs ``(N, 2)``, e.g. a
    guidance trajectory) replaces it, its progress following its arc length.
    """
    n = z.shape[0] - 1
    if previous is not None:
        z[:-1] = previous[1:]
        x, y, th, v, s = previous[-1, :NX].tolist()
        a, om = previous[-2, NX:].tolist()
        z[-1] = (
            x + dt * v * math.cos(th),
            y + dt * v * math.sin(th),
            th + dt * om,
            v + dt * a,
            s + dt * v,
            a,
            om,
        )
        z[-2, NX:] = (a, om)
        z[:, 4] += s0 - z[0, 4]
        turns = round((x0[2] - z[0, 2]) / (2.0 * math.pi))
        if turns:
            z[:, 2] += 2.0 * math.pi * turns
    else:
        t = dt * np.arange(n + 1)
        v0 = max(float(x0[3]), 0.0)
        z[:, 0] = x0[0] + v0 * t * math.cos(x0[2])
        z[:, 1] = x0[1] + v0 * t * math.sin(x0[2])
        z[:, 2] = x0[2]
        z[:, 3] = x0[3]
        z[:, 4] = s0 + v0 * t
        z[:, NX:] = 0.0
    z[0, :NX] = (x0[0], x0[1], x0[2], x0[3], s0)
    if initial is not None:
        states, inputs = initial
        z[:, :4] = states
        z[0, :4] = x0
        step = np.hypot(np.diff(z[:, 0]), np.diff(z[:, 1]))
        z[0, 4] = s0
        z[1:, 4] = s0 + np.cumsum(step)
        z[:n, NX:] = inputs
        z[n, NX:] = inputs[-1]


def stored_plan(
    config: MPCConfig,
    s0: float,
    states: FloatArray,
    inputs: FloatArray,
    status: PlanStatus,
    iterations: int,
    start: float,
    message: str,
    solver: str,
) -> tuple[Plan, FloatArray]:
    """A plan made without a solver (the shifted previous plan, a stop) and its decision
    vector ``(N + 1, NX + NU)``, the next warm start."""
    if config.horizon != inputs.shape[0]:  # pragma: no cover - internal invariant
        raise SolverError("internal error: plan length mismatch")
    z, progress = stored_trajectory(states, inputs, s0, config.dt)
    plan = Plan(
        command=Command(a=float(inputs[0, 0]), omega=float(inputs[0, 1])),
        states=states,
        inputs=inputs,
        status=status,
        cost=math.nan,
        iterations=iterations,
        solve_time_s=time.perf_counter() - start,
        message=message,
        progress=progress,
        solver=solver,
    )
    return plan, z
