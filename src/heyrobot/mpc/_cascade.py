"""The solver cascade of one tick: which solvers run in which order, and the plans it makes
from their results (accepted, failed, or deferred to later in the tick)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from heyrobot._typing import FloatArray
from heyrobot.mpc._attempt import Attempt
from heyrobot.mpc._config import MPCConfig, NLPSolverName
from heyrobot.mpc._plan import Plan
from heyrobot.mpc._problem import NU, NX
from heyrobot.state import Command

__all__ = ["FALLBACK_EVERY", "Pending", "attempt_order", "failed_plan", "optimal_plan"]

FALLBACK_EVERY = 3
"""While ticks keep failing, the converging fallback runs on every third failed tick."""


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
    order: list[tuple[NLPSolverName, FloatArray]]
    """The deferred attempts: solver and start point."""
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
