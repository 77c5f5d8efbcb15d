"""One solver attempt of a tick: run a compiled solver from a guess and accept or reject it.

:class:`SolverRunner` owns the numpy buffers bound to the compiled solvers (zero-copy
evaluation), runs one solver (iterated for RTI), and checks the result: finite, collision
constraints within tolerance and a small enough dynamics defect.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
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
RTI_STEP_TOL = 0.05
"""A usable RTI iterate counts as converged once a step changes no entry of the plan by more
than this [m, rad, m/s, m/s^2, rad/s] (see :attr:`MPCConfig.rti_iterations`)."""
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
    violation: float = math.nan
    """The largest collision-constraint value of the result (``nan`` if not checked)."""
    gap: float = math.nan
    """Its largest dynamics defect (``nan`` if not checked)."""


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
        self.give_up: Callable[[int], bool] | None = None
        """Asked with the steps taken after each RTI step that leaves the iterate not
        usable yet: ``True`` ends the attempt there (``None``: never)."""
        self._expected: dict[str, float] = {}
        """How long each converging solver takes, a moving average of its runs [s] (see
        :meth:`attempt`)."""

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

    def attempt(
        self,
        name: NLPSolverName,
        guess: FloatArray,
        *,
        rti_steps: int,
        deadline: float | None = None,
        converge_steps: int | None = None,
    ) -> Attempt:
        """Run solver ``name`` from ``guess`` and check the result.

        RTI takes up to ``rti_steps`` steps while its iterate is not usable yet (the
        violation shrinking), and up to ``converge_steps`` (by default
        :attr:`MPCConfig.rti_iterations`) while a usable iterate still changes by more than
        :data:`RTI_STEP_TOL` per step; a step that
        breaks down (NaN, or a usable iterate made unusable) leaves the last usable one. No
        step is started that would end past ``deadline`` (a ``time.perf_counter()`` value),
        judged by the steps taken so far; a converging solver is not started at all when its
        runs take longer on average than what is left. An RTI iterate that is not usable
        yet after ``k`` steps takes no more if :attr:`give_up` says so.
        """
        if deadline is not None and name != "rti":
            expected = self._expected.get(name)
            left = deadline - time.perf_counter()
            if expected is not None and expected > left:
                return Attempt(
                    guess,
                    math.nan,
                    0,
                    False,
                    f"not started: {1e3 * max(left, 0.0):.0f} ms left before the tick's "
                    f"deadline, its runs take about {1e3 * expected:.0f} ms",
                )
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
        if name == "rti":
            more = self._config.rti_iterations if converge_steps is None else converge_steps
            return self._rti(begin, rti_steps, more, deadline)
        started = time.perf_counter()
        try:
            cost, violation, gap = self.call(name, begin)
        except RuntimeError as exc:
            return Attempt(begin, math.nan, 0, False, f"raised {exc}")
        took = time.perf_counter() - started
        previous = self._expected.get(name)
        # A moving average of its runs (a failing run takes the longest, up to max_iter).
        self._expected[name] = took if previous is None else previous + 0.3 * (took - previous)
        z = self._z_out_pad.copy()
        stats = self.io.buffers[name].stats()
        iterations = int(stats.get("iter_count", 0))
        if not stats.get("success", False):
            status = stats.get("return_status", stats.get("unified_return_status", "?"))
            return Attempt(z, cost, iterations, False, f"not converged ({status})")
        return self._judge(z, cost, violation, gap, iterations, CONVERGED_GAP_TOL)

    def _rti(self, guess: FloatArray, steps: int, more: int, deadline: float | None) -> Attempt:
        """Iterated RTI from ``guess`` (see :meth:`attempt`)."""
        give_up = self.give_up
        tol = self._config.constraint_tol
        most = max(steps, more)
        z = guess
        best: tuple[FloatArray, float, float, float] | None = None  # last usable iterate
        last = (math.nan, math.inf, math.inf)
        previous = math.inf
        iterations = 0
        stopped = ""
        started = time.perf_counter()
        try:
            for step in range(most):
                if step > 0 and deadline is not None:
                    now = time.perf_counter()
                    if now + (now - started) / step > deadline:
                        stopped = f" (stopped at the tick's deadline after {step} steps)"
                        break
                cost, violation, gap = self.call("rti", z)
                out = self._z_out_pad
                if not (math.isfinite(cost) and np.all(np.isfinite(out))):
                    if step == 0:
                        return Attempt(out.copy(), cost, 1, False, "non-finite result")
                    break  # a further step broke down: keep the last iterate
                iterations += 1
                usable = violation <= tol and gap <= RTI_GAP_TOL
                if best is not None and not usable:
                    break  # the previous iterate was usable and this one is not
                moved = float(np.max(np.abs(out - z)))
                z = out.copy()
                last = (cost, violation, gap)
                if usable:
                    best = (z, cost, violation, gap)
                    if iterations >= more or moved <= RTI_STEP_TOL:
                        break
                    continue
                # Not usable yet: go on while the collision violation shrinks (an
                # infeasible QP will not recover), unless the caller gives up on it.
                if iterations >= steps or violation > 0.9 * previous:
                    break
                if give_up is not None and give_up(iterations):
                    stopped = f" (given up after {iterations} steps: the tick has a plan)"
                    break
                previous = max(violation, tol)
        except RuntimeError as exc:
            return Attempt(z, math.nan, iterations, False, f"raised {exc}")
        if best is not None:
            z, cost, violation, gap = best
        else:
            cost, violation, gap = last
        attempt = self._judge(z, cost, violation, gap, iterations, RTI_GAP_TOL)
        if stopped and not attempt.ok:
            attempt.message += stopped
        return attempt

    def _judge(
        self,
        z: FloatArray,
        cost: float,
        violation: float,
        gap: float,
        iterations: int,
        gap_tol: float,
    ) -> Attempt:
        """Accept or reject a result: finite, collision-free within tolerance, consistent."""
        tol = self._config.constraint_tol
        if not (math.isfinite(cost) and np.all(np.isfinite(z))):
            return Attempt(z, cost, iterations, False, "non-finite result")
        if violation > tol:
            message = f"collision constraint {violation:.2g}"
            return Attempt(z, cost, iterations, False, message, violation, gap)
        if gap > gap_tol:
            message = f"dynamics defect {gap:.2g}"
            return Attempt(z, cost, iterations, False, message, violation, gap)
        return Attempt(z, cost, iterations, True, "ok", violation, gap)
