"""One solver attempt of a tick: run a compiled solver from a guess and accept or reject it.

:class:`SolverRunner` owns the numpy buffers bound to the compiled solvers (zero-copy
evaluation), runs one solver (iterated for RTI), and checks the result: finite, collision
constraints within tolerance and a small enough dynamics defect.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.dynamics import UnicycleModel
from heyrobot.mpc._config import MPCConfig, NLPSolverName
from heyrobot.mpc._problem import NU, NX, CompiledProblem
from heyrobot.mpc._safety import brake_inputs, rollout

__all__ = [
    "COLD_RTI_ITERATIONS",
    "WARM_RTI_ITERATIONS",
    "Attempt",
    "SolverIO",
    "SolverRunner",
]


RTI_GAP_TOL = 0.05
"""Largest dynamics defect [state units] an RTI iterate may have to be used as a plan."""
CONVERGED_GAP_TOL = 1e-3
"""Largest dynamics defect of a plan from a converging solver."""
COLD_RTI_ITERATIONS = 10
"""RTI iterations at a cold start (or after a failed tick) before the plan is checked."""
WARM_RTI_ITERATIONS = 5
"""RTI iterations of a warm tick at most: further steps only run while the iterate still
violates a collision constraint and each step shrinks the violation (the constraints are
curved in position and speed, so one Gauss-Newton step can end slightly inside them; a few
more RTI steps cost a millisecond each, a converging fallback tens)."""


@dataclass
class Attempt:
    """The outcome of one solver attempt."""

    z: FloatArray
    """The decision vector reached (or the guess, if the solver did not start)."""
    cost: float
    iterations: int
    ok: bool
    """Whether the result may be used as this tick's plan."""
    message: str


class SolverIO:
    """Numpy arrays bound to the solvers' inputs and outputs (zero-copy evaluation)."""

    def __init__(self, problem: CompiledProblem, z_in: FloatArray, z_out: FloatArray) -> None:
        n_z = problem.layout.n_z
        n_g = problem.lbg.shape[0]
        self.p = np.zeros(problem.layout.size)
        self.lbx = problem.lbx.copy()
        self.ubx = problem.ubx.copy()
        self.lbg = problem.lbg.copy()
        self.ubg = problem.ubg.copy()
        self.lam_x0 = np.zeros(n_z)
        self.lam_g0 = np.zeros(n_g)
        self.f = np.zeros(1)
        self.g = np.zeros(n_g)
        self.lam_x = np.zeros(n_z)
        self.lam_g = np.zeros(n_g)
        self.lam_p = np.zeros(problem.layout.size)
        self.collision_rows = problem.collision_rows
        self.gap_rows = problem.gap_rows
        inputs: list[Any] = [
            z_in[:n_z],
            self.p,
            self.lbx,
            self.ubx,
            self.lbg,
            self.ubg,
            self.lam_x0,
            self.lam_g0,
        ]
        outputs: list[Any] = [z_out[:n_z], self.f, self.g, self.lam_x, self.lam_g, self.lam_p]
        self.buffers: dict[str, Any] = {}
        self.triggers: dict[str, Any] = {}
        self.check_out = np.zeros(1)
        self.check: Any = None
        if problem.objective_check is not None:
            buf, trigger = problem.objective_check.buffer()
            buf = cast(Any, buf)
            arrays: list[Any] = [z_in, self.p, self.check_out]
            buf.set_arg(0, memoryview(arrays[0]))
            buf.set_arg(1, memoryview(arrays[1]))
            buf.set_res(0, memoryview(arrays[2]))
            self._check_buffer = buf  # keeps the buffer alive
            self.check = trigger
        for name, fn in problem.solvers.items():
            buf, trigger = fn.buffer()
            buf = cast(Any, buf)  # the stubs' set_arg/set_res signatures differ from the binding
            for i, array in enumerate(inputs):
                buf.set_arg(i, memoryview(array))
            for i, array in enumerate(outputs):
                buf.set_res(i, memoryview(array))
            self.buffers[name] = buf
            self.triggers[name] = trigger


class SolverRunner:
    """Runs the compiled solvers of one problem and judges their results.

    The parameter vector :attr:`SolverIO.p` of :attr:`io` is packed by the caller before
    each attempt.
    """

    def __init__(self, problem: CompiledProblem, config: MPCConfig, model: UnicycleModel) -> None:
        n = config.horizon
        self._problem = problem
        self._config = config
        self._model = model
        # The decision vector x0, u0, ..., xN is stored padded to (N + 1) x (NX + NU) so
        # states and inputs are plain views.
        self._z_in_pad = np.zeros((n + 1) * (NX + NU))
        self._z_out_pad = np.zeros((n + 1) * (NX + NU))
        self.io = SolverIO(problem, self._z_in_pad, self._z_out_pad)

    def call(self, name: NLPSolverName, guess: FloatArray) -> tuple[float, float, float]:
        """Run one solver from ``guess``; the solution lands in the output buffer.

        Returns:
            The objective, the largest collision-constraint value and the largest
            dynamics defect of the result.
        """
        io = self.io
        self._z_in_pad[:] = guess
        io.triggers[name]()
        g = io.g
        violation = float(np.max(g[io.collision_rows])) if io.collision_rows.size else -math.inf
        gap = float(np.max(np.abs(g[io.gap_rows])))
        return float(io.f[0]), violation, gap

    def start_point(self, name: NLPSolverName, guess: FloatArray) -> FloatArray | None:
        """Where a converging solver may start: ``guess`` if the cost is twice
        differentiable there, else a straight stop from the current state if it is, else
        ``None`` (fatrop would loop for ever on a NaN Hessian; see ``_objective_check``)."""
        io = self.io
        if name == "rti" or io.check is None:
            return guess
        self._z_in_pad[:] = guess
        io.check()
        if math.isfinite(float(io.check_out[0])):
            return guess
        cfg = self._config
        n = cfg.horizon
        x0 = io.p[self._problem.layout.x0]
        inputs = brake_inputs(self._model, float(x0[3]), n, cfg.dt)
        states = rollout(self._model, x0[:4].copy(), inputs, cfg.dt)
        stop = np.zeros((n + 1, NX + NU))
        stop[:, :4] = states
        step = np.hypot(np.diff(states[:, 0]), np.diff(states[:, 1]))
        stop[:, 4] = x0[4] + np.concatenate(([0.0], np.cumsum(step)))
        stop[:n, NX:] = inputs
        flat: FloatArray = stop.reshape(-1)
        self._z_in_pad[:] = flat
        io.check()
        if math.isfinite(float(io.check_out[0])):
            return flat
        return None

    def attempt(self, name: NLPSolverName, guess: FloatArray, *, rti_steps: int) -> Attempt:
        """Run solver ``name`` from ``guess`` (RTI: up to ``rti_steps`` steps) and check it."""
        tol = self._config.constraint_tol
        begin = self.start_point(name, guess)
        if begin is None:
            return Attempt(
                guess,
                math.nan,
                0,
                False,
                "not started: the cost or its derivatives are not finite at the warm start "
                "nor along a stop from the current state",
            )
        guess = begin
        repeats = rti_steps if name == "rti" else 1
        iterations = 0
        z = guess
        last = (math.nan, math.inf, math.inf)
        try:
            previous = math.inf
            for step in range(repeats):
                cost, violation, gap = self.call(name, z)
                if (
                    name == "rti"
                    and step > 0
                    and not (math.isfinite(cost) and np.all(np.isfinite(self._z_out_pad)))
                ):
                    # A further step broke down: keep the last usable iterate.
                    cost, violation, gap = last
                    break
                z = self._z_out_pad.copy()
                if name != "rti" or not math.isfinite(cost):
                    break
                last = (cost, violation, gap)
                iterations += self._config.rti_iterations
                # Iterated RTI stops once the iterate is usable, or when the collision
                # violation stops shrinking (an infeasible QP will not recover).
                if (violation <= tol and gap <= RTI_GAP_TOL) or violation > 0.9 * previous:
                    break
                previous = max(violation, tol)
        except RuntimeError as exc:
            return Attempt(guess, math.nan, iterations, False, f"raised {exc}")
        if name == "rti":
            gap_tol = RTI_GAP_TOL
        else:
            stats = self.io.buffers[name].stats()
            iterations += int(stats.get("iter_count", 0))
            if not stats.get("success", False):
                status = stats.get("return_status", stats.get("unified_return_status", "?"))
                return Attempt(z, cost, iterations, False, f"not converged ({status})")
            gap_tol = CONVERGED_GAP_TOL
        if not (math.isfinite(cost) and np.all(np.isfinite(z))):
            return Attempt(z, cost, iterations, False, "non-finite result")
        if violation > tol:
            return Attempt(z, cost, iterations, False, f"collision constraint {violation:.2g}")
        if gap > gap_tol:
            return Attempt(z, cost, iterations, False, f"dynamics defect {gap:.2g}")
        return Attempt(z, cost, iterations, True, "ok")
