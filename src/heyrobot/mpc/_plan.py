"""What a planner returns, and the robot state it plans from.

Shared by the single MPC (:mod:`heyrobot.mpc._solver`) and the topology-guided planner
(:class:`~heyrobot.mpc.TopologyPlanner`); it imports neither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import SolverError
from heyrobot.state import Command, RobotState

__all__ = [
    "MAX_STATE",
    "Plan",
    "PlanStatus",
    "outside_workspace",
    "state_is_usable",
    "state_vector",
]


PlanStatus = Literal["optimal", "fallback", "brake"]
"""How a plan was obtained: solved, shifted from the previous plan, or a braking manoeuvre."""

MAX_STATE = 1e6
"""Largest magnitude of a state entry a plan starts from (position [m], unwrapped heading
[rad], speed [m/s]); a larger one is a sensor fault, handled like a NaN."""


@dataclass(frozen=True, kw_only=True)
class Plan:
    """The result of one MPC tick."""

    command: Command
    """The input to apply now (the first input of the plan)."""
    states: FloatArray
    """Planned robot states ``(x, y, theta, v)`` per stage, shape ``(N + 1, 4)``."""
    inputs: FloatArray
    """Planned inputs ``(a, omega)`` per interval, shape ``(N, 2)``."""
    status: PlanStatus
    """``"optimal"``: a solver produced a collision-free plan for this tick. ``"fallback"``:
    the previous plan, shifted by one step and re-simulated from the current state, still
    clear of the current predictions. ``"brake"``: neither; a straight stop at maximum
    deceleration."""
    cost: float
    """Objective value of the plan (``nan`` for fallback and brake plans)."""
    iterations: int
    """Solver iterations spent this tick (all attempts)."""
    solve_time_s: float
    """Wall time of the whole :meth:`MPCSolver.solve` call [s]."""
    message: str
    """Which solver produced the plan, or why the solvers were not used."""
    progress: FloatArray = field(default_factory=lambda: np.zeros(0))
    """Progress ``s`` along the reference path per stage [m], shape ``(N + 1,)``."""
    solver: str = ""
    """``"rti"``, ``"fatrop"``, ``"ipopt"``, ``"shifted"`` or ``"brake"``."""


def state_vector(state: FloatArray | RobotState) -> FloatArray:
    """The state ``(x, y, theta, v)`` as an array of 4 floats (possibly not finite).

    Raises:
        SolverError: If ``state`` is not 4 numbers or a :class:`RobotState`.
    """
    try:
        if isinstance(state, RobotState):
            x = state.as_array()
        else:
            x = np.array(state, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError) as exc:
        raise SolverError(f"state must be (x, y, theta, v) or a RobotState: {exc}") from exc
    if x.shape != (4,):
        raise SolverError(
            f"state must be 4 numbers (x, y, theta, v) or a RobotState, got {state!r}"
        )
    return x


def state_is_usable(x: FloatArray) -> bool:
    """Whether a plan can start from ``x``: finite, and a position within ``MAX_STATE``."""
    total = float(x[0] + x[1] + x[2] + x[3])  # NaN or inf if any entry is
    return math.isfinite(total) and max(abs(x[0]), abs(x[1]), abs(x[2]), abs(x[3])) <= MAX_STATE


def outside_workspace(x: FloatArray, workspace: tuple[float, float, float, float]) -> str | None:
    """Why the cost may be undefined at ``x`` (outside the ``(x_min, x_max, y_min, y_max)``
    region it was validated for), or ``None`` inside it."""
    x_min, x_max, y_min, y_max = workspace
    if x_min <= x[0] <= x_max and y_min <= x[1] <= y_max:
        return None
    return (
        f"the robot at ({float(x[0]):.2f}, {float(x[1]):.2f}) is outside the workspace x in "
        f"[{x_min:g}, {x_max:g}], y in [{y_min:g}, {y_max:g}] its cost was validated for; the "
        "cost may be undefined here (set CostLimits.workspace to the scene, e.g. "
        "CostLimits.with_workspace_around)"
    )
