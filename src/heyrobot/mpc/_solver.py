"""The MPC solver: per-tick parameter packing, warm starts, solver cascade and fallbacks."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.dynamics import UnicycleModel
from heyrobot.errors import CostSpecError, SolverError
from heyrobot.mpc._attempt import COLD_RTI_ITERATIONS, WARM_RTI_ITERATIONS, Attempt, SolverRunner
from heyrobot.mpc._cascade import (
    Pending,
    Step,
    attempt_order,
    failed_plan,
    optimal_plan,
    start_guess,
    stored_plan,
)
from heyrobot.mpc._config import MPCConfig, NLPSolverName
from heyrobot.mpc._context import MPCContext, check_context
from heyrobot.mpc._escape import escape_guess, relax_halfspaces
from heyrobot.mpc._fallback import (
    best_stop,
    blind_stop,
    shifted_plan,
    terminal_violation,
)
from heyrobot.mpc._path import Polyline, reference_polyline
from heyrobot.mpc._people import HumanSlots
from heyrobot.mpc._plan import Plan, PlanStatus, outside_workspace, state_is_usable, state_vector
from heyrobot.mpc._planner import Planner, WarmStart, frozen_copy
from heyrobot.mpc._problem import (
    NO_ARRIVAL,
    NU,
    NX,
    CompiledProblem,
    ParameterLayout,
    build_problem,
)
from heyrobot.state import Command, RobotState

if TYPE_CHECKING:
    from heyrobot.costs import CompiledCost, CostLimits, CostSpec, WeightedCost

__all__ = ["MPCSolver"]

logger = logging.getLogger(__name__)


_TRIVIAL_B = 1e3
"""Right-hand side of the padding halfspace rows ``0 . p <= 1000``."""


class MPCSolver:
    """A built MPC: one optimisation problem compiled for one cost structure.

    Per tick, :meth:`solve` takes the robot state, an :class:`~heyrobot.mpc.MPCContext`
    (human predictions, corridor, path, goal) and a :class:`~heyrobot.costs.Behavior`
    (weights and parameter values). Only a different cost structure needs a new solver
    (:meth:`rebuild`); the build time is in :attr:`build_time_s`.

    A solver keeps per-tick buffers and its warm start: use one instance per control loop
    (thread). Numerical failures never raise; they show in :attr:`Plan.status`.

    Args:
        config: Problem size, robot geometry and solver choice.
        cost_spec: The cost to minimise; compiled with ``n_humans = config.n_humans``. By
            default the paper's path-following cost (a Navigator rebuilds the planner for
            its task's cost, see :meth:`rebuild`).
        cost_limits: Bounds of the built-in cost parameters; by default derived from
            ``config.limits`` (``v_ref`` in ``[0, v_max]``) and the radii.

    Raises:
        CostSpecError: If the cost does not compile.
        SolverError: If the problem cannot be built.
    """

    label = "single"
    """Short name of this kind of planner, for logs, tables and recordings."""

    _warm_rti_iterations = WARM_RTI_ITERATIONS
    """RTI steps a warm tick may take (see ``WARM_RTI_ITERATIONS``)."""
    _step_cap: int | None = None
    """RTI steps per tick at most, whatever the state (``None``: the caps above)."""
    _plans_fallback = True
    """Whether a failed tick computes the fallback plan (a guided candidate that fails is
    never executed and skips it)."""

    def __init__(
        self,
        config: MPCConfig,
        cost_spec: CostSpec | None = None,
        *,
        cost_limits: CostLimits | None = None,
    ) -> None:
        from heyrobot.costs import compile_cost

        start = time.perf_counter()
        if not isinstance(config, MPCConfig):
            raise SolverError(f"config must be an MPCConfig, got {type(config).__name__}")
        limits = cost_limits if cost_limits is not None else default_cost_limits(config)
        spec = cost_spec if cost_spec is not None else default_cost_spec(limits)
        compiled = compile_cost(spec, n_humans=config.n_humans, limits=limits)
        self._setup(config, compiled, {spec.structure_key()}, start)

    @classmethod
    def from_compiled(
        cls, config: MPCConfig, cost: CompiledCost, *, like: MPCSolver | None = None
    ) -> MPCSolver:
        """Build a solver for an already compiled cost (compiled with ``config.n_humans``).

        The solver keeps the limits the cost was compiled with (``cost.limits``), so
        :meth:`rebuild` validates a new cost against the same limits. With ``like`` (a
        solver of the same configuration and cost) it shares that solver's compiled
        problem, with buffers and warm start of its own: building takes microseconds, and
        both may solve at the same time in different threads.
        """
        start = time.perf_counter()
        solver = cls.__new__(cls)
        solver._setup(config, cost, set(), start, None if like is None else like._problem)
        return solver

    def _setup(
        self,
        config: MPCConfig,
        cost: CompiledCost,
        keys: set[str],
        start: float,
        problem: CompiledProblem | None = None,
    ) -> None:
        if not isinstance(config, MPCConfig):
            raise SolverError(f"config must be an MPCConfig, got {type(config).__name__}")
        self._config = config
        self._cost = cost
        self._cost_limits: CostLimits = cost.limits  # rebuild() validates with the same limits
        self._keys = keys | {cost.spec.structure_key()}
        self._model = UnicycleModel(limits=config.limits)
        # The braking plan may decelerate harder than the planner's bound (brake_deceleration).
        braking = config.braking
        self._brake_model = (
            self._model
            if braking <= -config.limits.a_min
            else UnicycleModel(limits=replace(config.limits, a_min=-braking))
        )
        primary: NLPSolverName = config.nlp_solver
        fallback = config.fallback_nlp_solver
        names: list[NLPSolverName] = [primary]
        if fallback is not None and fallback != primary:
            names.append(fallback)
        self._primary = primary
        self._fallback: NLPSolverName | None = fallback if fallback != primary else None
        if problem is None:
            problem = build_problem(config, cost, tuple(names))
        self._problem = problem
        layout = self._layout = self._problem.layout
        n = config.horizon
        self._runner = SolverRunner(self._problem, config, self._model)
        self._p = self._runner.io.p
        self._stages = self._p[layout.stages_start :].reshape(n + 1, layout.stride)
        # Views into the per-stage parameter blocks, written in place each tick.
        n_hs = config.n_halfspaces
        self._people = HumanSlots(config, layout, self._stages, cost.layout.parked_position)
        self._v_hs = self._stages[:, layout.halfspaces].reshape(n + 1, n_hs, 3)
        self._v_seg = self._stages[:, layout.segment]
        self._guess = np.zeros((n + 1, NX + NU))
        self._guess_flat = self._guess.reshape(-1)
        self._v_hs[:, :, 2] = _TRIVIAL_B
        self._hs_trivial = True
        self._behavior: WeightedCost | None = None
        self._polyline: Polyline | None = None
        self._path_points: FloatArray | None = None
        self._prev_z: FloatArray | None = None
        self._prev_inputs: FloatArray | None = None
        self._converge_next = True
        self._failed_ticks = 0
        self._initial_guess: tuple[FloatArray, FloatArray] | None = None
        self._outside_logged = False
        self._blind = False
        self._blind_speed = math.nan
        self._pending: Pending | None = None
        self._last_failed: Attempt | None = None
        self.build_time_s = time.perf_counter() - start
        """Time it took to compile the cost and build the solver(s) [s]."""
        logger.debug("built MPC (%s) in %.1f ms", ", ".join(names), 1e3 * self.build_time_s)

    # ---- public surface -----------------------------------------------------------------
    @property
    def config(self) -> MPCConfig:
        """The configuration the solver was built with."""
        return self._config

    @property
    def cost(self) -> CompiledCost:
        """The compiled cost the solver minimises."""
        return self._cost

    @property
    def layout(self) -> ParameterLayout:
        """Layout of the parameter vector (for diagnostics)."""
        return self._layout

    @property
    def parameters(self) -> FloatArray:
        """A copy of the parameter vector packed at the last tick (see :attr:`layout`)."""
        values: FloatArray = self._p.copy()
        return values

    @property
    def diagnostics(self) -> None:
        """Nothing beyond the plan (for the :class:`Planner` protocol)."""
        return None

    def rebuild(self, cost_spec: CostSpec, *, cost_limits: CostLimits | None = None) -> MPCSolver:
        """A new solver with the same configuration for ``cost_spec``, starting from this
        solver's current warm start.

        Building takes about 0.1 s and does not touch this solver, so it can run off the
        control thread while this one keeps solving; the caller refreshes the warm start at
        swap time (``new.set_warm_start(old.warm_start())``).

        Args:
            cost_spec: The cost to minimise.
            cost_limits: The limits to check it with; by default this solver's.
        """
        limits = cost_limits if cost_limits is not None else self._cost_limits
        solver = MPCSolver(self._config, cost_spec, cost_limits=limits)
        solver.set_warm_start(self.warm_start())
        return solver

    def warm_start(self) -> WarmStart:
        """The warm start as a plain value: the previous plan and the solver's bookkeeping.

        Hand it to another planner of the same horizon with :meth:`set_warm_start`.
        """
        return WarmStart(
            horizon=self._config.horizon,
            trajectory=frozen_copy(self._prev_z),
            path=self._path_points,
            polyline=self._polyline,
            converge_next=self._converge_next,
            failed_ticks=self._failed_ticks,
        )

    def set_warm_start(self, warm_start: WarmStart) -> None:
        """Continue from ``warm_start`` (same horizon needed, else ignored).

        From a topology-guided planner, the warm start of its unguided solver is used (the
        top-level fields of its :class:`WarmStart`): it continues from the plan that was
        executed.

        Raises:
            SolverError: If ``warm_start`` is not a :class:`WarmStart`.
        """
        if not isinstance(warm_start, WarmStart):
            raise SolverError(f"warm_start must be a WarmStart, got {type(warm_start).__name__}")
        n = self._config.horizon
        if warm_start.horizon != n:
            return
        trajectory = warm_start.trajectory
        if trajectory is not None and trajectory.shape != (n + 1, NX + NU):
            raise SolverError(
                f"a warm start's trajectory must have shape ({n + 1}, {NX + NU}), got "
                f"{trajectory.shape}"
            )
        self._prev_z = None if trajectory is None else np.array(trajectory, dtype=float)
        self._prev_inputs = None if self._prev_z is None else self._prev_z[:n, NX:].copy()
        self._polyline = warm_start.polyline
        self._path_points = warm_start.path
        self._converge_next = warm_start.converge_next
        self._failed_ticks = warm_start.failed_ticks

    def copy_warm_start_from(self, other: Planner) -> None:
        """Take over another planner's warm start (same horizon needed, else ignored): the
        same as ``set_warm_start(other.warm_start())``."""
        self.set_warm_start(other.warm_start())

    def close(self) -> None:
        """Nothing to release (a single solver owns no threads); for the :class:`Planner`
        protocol."""

    def set_initial_guess(self, states: FloatArray, inputs: FloatArray | None = None) -> None:
        """Start the next tick from this trajectory instead of the shifted previous plan.

        For guidance trajectories (e.g. one per homotopy class). The next tick treats the
        solver as cold: RTI is iterated from the guess (then the fallback solver).

        Args:
            states: States ``(x, y, theta, v)`` per stage, shape ``(N + 1, 4)``; stage 0 is
                replaced by the measured state, the progress follows the guess's arc length.
            inputs: Inputs ``(a, omega)`` per interval, shape ``(N, 2)``; zeros if omitted.

        Raises:
            SolverError: For wrong shapes or non-finite values.
        """
        n = self._config.horizon
        xs = np.array(states, dtype=float)
        us = np.zeros((n, NU)) if inputs is None else np.array(inputs, dtype=float)
        if xs.shape != (n + 1, 4) or us.shape != (n, NU):
            raise SolverError(
                f"an initial guess needs states ({n + 1}, 4) and inputs ({n}, {NU}), got "
                f"{xs.shape} and {us.shape}"
            )
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(us))):
            raise SolverError("an initial guess must be finite")
        self._initial_guess = (xs, us)
        self._converge_next = True

    def reset_warm_start(self) -> None:
        """Forget the previous plan; the next tick starts cold (iterated RTI from a
        constant-velocity guess, then the fallback)."""
        self._prev_z = None
        self._prev_inputs = None
        self._polyline = None
        self._path_points = None
        self._converge_next = True
        self._failed_ticks = 0
        self._blind_speed = math.nan

    def solve(
        self,
        state: FloatArray | RobotState,
        context: MPCContext,
        behavior: WeightedCost,
        *,
        deadline: float | None = None,
        defer_converging: bool = False,
    ) -> Plan:
        """Plan from ``state`` for this tick's ``context`` under ``behavior``.

        Args:
            state: The robot state ``(x, y, theta, v)`` or a :class:`RobotState`.
            context: Human predictions, corridor halfspaces, path and goal.
            behavior: Weights and parameter values; its cost structure must be the one the
                solver was built for.
            deadline: When the plan must be ready (``time.perf_counter()``); by default
                ``MPCConfig.max_wall_time`` after the call (see there).
            defer_converging: If the primary solver fails, return a provisional failed plan
                (status ``"brake"``, not to be executed) and leave the converging fallback
                to :meth:`finish_deferred` (the topology-guided planner calls it when no
                candidate succeeded).

        Returns:
            The plan; numerical failures are reported in its status, never raised. A state
            that is not finite (a NaN pose or speed, e.g. from a faulty sensor) or beyond
            ``MAX_STATE`` cannot be planned from: the plan is then a straight stop
            (status ``"brake"``, ``solver == "brake"``) computed without any solver, with
            NaN in the planned states where the state is unknown, and the warm start is
            forgotten.

        Raises:
            SolverError: For wrong shapes, a context with a non-finite value (see
                :class:`~heyrobot.mpc.MPCContext`), a behaviour with non-finite weights or
                parameters, or a behaviour whose cost structure differs from the built one
                (build a new solver with :meth:`rebuild` off the control thread, then swap).
        """
        start = time.perf_counter()
        self._pending = self._last_failed = None
        x0 = state_vector(state)
        check_context(context)
        self._apply_behavior(behavior)
        if not state_is_usable(x0):
            return self._blind_brake(x0, start)
        self._blind = False
        self._blind_speed = math.nan
        self._check_workspace(x0)
        guess = self._fill_path_and_guess(x0, context)
        self._people.fill(x0, context, guess, cold=self._prev_z is None)
        self._fill_halfspaces(context)
        if not np.isfinite(self._p).all():  # e.g. halfspace rows too extreme to normalise
            self.reset_warm_start()
            bad = int(np.argmax(~np.isfinite(self._p)))
            reason = f"non-finite solver parameter at index {bad} of {self._p.size}"
            logger.warning("MPC: %s; braking", reason)
            return self._fallback_plan(x0, 0, start, reason)

        relaxed = self._relax_halfspaces(x0)
        if relaxed:
            # The robot is already closer to an obstacle plane than its clearance (after a
            # contact, or pushed there): no plan can restore the clearance at once, so the
            # clearance of those planes is lowered to the current one (the plan never gets
            # closer than now). Standing still facing the obstacle is a stationary point,
            # so the converging solver starts from a guess that turns away first.
            escape = self._escape_guess(x0)
            plain: list[tuple[NLPSolverName, FloatArray]] = [(self._primary, escape)]
            if self._fallback is not None:
                plain.append((self._fallback, escape))
        else:
            plain = [(name, guess) for name in self._attempt_order()]
        steps = self._rti_steps()
        order = [Step(name, begin, False, steps, False) for name, begin in plain]
        if self._people.yielding:
            # Out of people's way first, when a plan can be: the first solver with the rest
            # point kept out of their predicted paths (and, standing, from guesses that step
            # aside), then the whole cascade without.
            name, begin = plain[0]
            order[:0] = [
                Step(name, begin, True, steps, False),
                *(
                    Step(self._primary, g, True, COLD_RTI_ITERATIONS, True)
                    for g in self._people.sidesteps(x0, self._guess)
                ),
            ]
        if deadline is None:
            deadline = start + self._config.max_wall_time
        later: list[Step] = []
        if defer_converging:
            later = [step for step in order if step.solver != self._primary]
            order = [step for step in order if step.solver == self._primary]
        plan, attempts, iterations, last = self._try(order, x0, start, deadline, relaxed, [], 0)
        if plan is not None:
            return plan
        self._last_failed = last
        self._converge_next = True
        self._failed_ticks += 1
        reason = "; ".join(attempts) or "no solver attempted"
        if defer_converging:
            self._pending = Pending(x0, start, later, attempts, iterations, relaxed)
            return failed_plan(self._config, self._guess, start, iterations, reason)
        if not self._plans_fallback:
            # A candidate that is never executed when it fails: the next tick goes on from
            # where its iterations got (RTI over ticks), if that is a finite trajectory.
            n = self._config.horizon
            z = self._guess if last is None else last.z.reshape(n + 1, NX + NU)
            if last is not None and np.all(np.isfinite(z)):
                self._prev_z, self._prev_inputs = z.copy(), z[:n, NX:].copy()
            return failed_plan(self._config, z, start, iterations, reason)
        logger.debug("MPC solvers failed (%s)", reason)
        return self._fallback_plan(x0, iterations, start, reason)

    def finish_deferred(self, deadline: float | None = None) -> Plan:
        """After a failed ``solve(..., defer_converging=True)``: the deferred converging
        solver's plan if it succeeds before ``deadline``, else the fallback plan.

        Raises:
            SolverError: If the last :meth:`solve` left nothing deferred.
        """
        if (pending := self._pending) is None:
            raise SolverError("nothing deferred: the last solve succeeded or deferred nothing")
        self._pending = None
        end = pending.start + self._config.max_wall_time if deadline is None else deadline
        x0, start, iterations = pending.x0, pending.start, pending.iterations
        plan, attempts, iterations, _ = self._try(
            pending.order, x0, start, end, pending.relaxed, pending.attempts, iterations
        )
        reason = "; ".join(attempts) or "no solver attempted"
        return plan if plan is not None else self._fallback_plan(x0, iterations, start, reason)

    def drop_deferred(self) -> None:
        """Forget what the last :meth:`solve` deferred (another plan was executed)."""
        self._pending = self._last_failed = None

    def _try(
        self,
        order: list[Step],
        x0: FloatArray,
        start: float,
        deadline: float,
        relaxed: bool,
        attempts: list[str],
        iterations: int,
    ) -> tuple[Plan | None, list[str], int, Attempt | None]:
        """Attempts in ``order`` until one is accepted: the plan (or ``None``), what the failed
        ones said, the iterations spent, the last attempt."""
        attempts = list(attempts)
        attempt: Attempt | None = None
        stepped: list[tuple[Attempt, NLPSolverName]] = []  # the sidesteps that succeeded
        for index, step in enumerate(order):
            name = step.solver
            if (attempts or index) and time.perf_counter() > deadline:
                attempts.append(f"{name}: not tried (the tick's deadline has passed)")
                break
            if step.yielding != self._people.yielding:
                self._people.set_yield(step.yielding)
            attempt = self._attempt(name, step.start, deadline, step.rti_steps)
            iterations += attempt.iterations
            if step.sidestep:
                if attempt.ok:
                    stepped.append((attempt, name))
                else:
                    attempts.append(f"{name} (stepping aside): {attempt.message}")
                if (index + 1 < len(order) and order[index + 1].sidestep) or not stepped:
                    continue  # the other way aside first; or none worked
                best, name = min(stepped, key=lambda pair: pair[0].cost)
                stepped.clear()
                plan = self._accept(best, name, iterations, start, relaxed, "stepping aside")
                return plan, attempts, iterations, best
            if attempt.ok:
                how = "rest point" if step.yielding else None
                plan = self._accept(attempt, name, iterations, start, relaxed, how)
                return plan, attempts, iterations, attempt
            how = " (relaxed)" if relaxed else " (out of people's way)" if step.yielding else ""
            attempts.append(f"{name}{how}: {attempt.message}")
        if stepped:  # the deadline came between the sidesteps
            best, name = min(stepped, key=lambda pair: pair[0].cost)
            plan = self._accept(best, name, iterations, start, relaxed, "stepping aside")
            return plan, attempts, iterations, best
        return None, attempts, iterations, attempt

    def _accept(
        self,
        attempt: Attempt,
        name: NLPSolverName,
        iterations: int,
        start: float,
        relaxed: bool,
        yielding: str | None,
    ) -> Plan:
        """The tick's plan from an accepted attempt (``yielding``: how it kept out of people's
        way, for the message)."""
        self._converge_next = False
        self._failed_ticks = 0
        plan = self._plan_from_z(attempt, name, iterations, start)
        if relaxed:
            return replace(
                plan,
                message=f"{name} with the corridor clearance relaxed to the current one (the "
                "robot is closer to an obstacle than its clearance)",
            )
        if yielding is not None:
            return replace(plan, message=f"{name} ({yielding} out of people's way)")
        return plan

    def _blind_brake(self, x0: FloatArray, start: float | None = None) -> Plan:
        """The plan for a state that cannot be planned from (NaN, inf or out of range): a
        straight stop without any solver (see :func:`~heyrobot.mpc._fallback.blind_stop`);
        the warm start is forgotten, the next tick starts cold."""
        begin = time.perf_counter() if start is None else start
        n = self._config.horizon
        prev = self._prev_z
        predicted = float(prev[1, 3]) if prev is not None else self._blind_speed
        states, inputs = blind_stop(self._model, self._config, x0, predicted)
        self.reset_warm_start()
        self._blind_speed = float(states[1, 3])  # the speed this stop predicts for next tick
        reason = f"the state {tuple(float(value) for value in x0)} is not finite or out of range"
        # Once per episode of bad states: a faulty sensor at 10 Hz must not flood the log.
        log = logger.debug if self._blind else logger.warning
        log("MPC: %s; braking without planning", reason)
        self._blind = True
        return Plan(
            command=Command(a=float(inputs[0, 0]), omega=0.0),
            states=states,
            inputs=inputs,
            status="brake",
            cost=math.nan,
            iterations=0,
            solve_time_s=time.perf_counter() - begin,
            message=f"braking ({reason})",
            progress=np.full(n + 1, math.nan),
            solver="brake",
        )

    def _check_workspace(self, x0: FloatArray) -> None:
        """Log once when the robot leaves the region its cost was validated in."""
        if not self._outside_logged and (why := outside_workspace(x0, self._cost.limits.workspace)):
            self._outside_logged = True
            logger.warning("MPC: %s", why)

    # ---- per-tick packing -----------------------------------------------------------
    def _apply_behavior(self, behavior: WeightedCost) -> None:
        if behavior is self._behavior:
            return
        try:
            key = behavior.spec.structure_key()
        except AttributeError as exc:
            raise SolverError(
                f"behavior must be a Behavior, got {type(behavior).__name__}"
            ) from exc
        if key not in self._keys:
            raise SolverError(
                "the behavior's cost structure differs from the one this solver was built "
                "for; build a new solver with MPCSolver.rebuild(behavior.spec) (off the "
                "control thread) and swap it in"
            )
        layout = self._layout
        try:
            weights = self._cost.weight_vector(behavior.weights)
            params = self._cost.param_vector(behavior.params)
        except (CostSpecError, AttributeError, TypeError, ValueError) as exc:
            raise SolverError(f"invalid behavior: {exc}") from exc
        self._p[layout.weights] = weights
        self._p[layout.params] = params
        self._behavior = behavior

    def _fill_halfspaces(self, context: MPCContext) -> None:
        cfg = self._config
        n = cfg.horizon
        out = self._v_hs
        hs = context.halfspaces
        if hs is None or hs.shape[1] == 0:
            if not self._hs_trivial:
                out[:, :, 0:2] = 0.0
                out[:, :, 2] = _TRIVIAL_B
                self._hs_trivial = True
            return
        if hs.shape[0] != n + 1:
            raise SolverError(
                f"context.halfspaces has {hs.shape[0]} stages but the solver plans N + 1 = {n + 1}"
            )
        rows = hs.shape[1]
        if rows > cfg.n_halfspaces:
            raise SolverError(
                f"context.halfspaces has {rows} rows per stage but the solver has "
                f"n_halfspaces={cfg.n_halfspaces}; build the corridor with at most that many"
            )
        norm = np.hypot(hs[:, :, 0], hs[:, :, 1])
        if norm.min() >= 1e-12:
            np.divide(hs, norm[:, :, None], out=out[:, :rows])
        else:
            zero = norm < 1e-12
            if np.any(zero & (hs[:, :, 2] < 0.0)):
                raise SolverError("a halfspace row with a = 0 and b < 0 can never be satisfied")
            norm[zero] = 1.0
            scaled = hs / norm[:, :, None]
            scaled[zero] = (0.0, 0.0, _TRIVIAL_B + cfg.wall_clearance)
            out[:, :rows] = scaled
        out[:, :rows, 2] -= cfg.wall_clearance
        if rows < cfg.n_halfspaces:
            out[:, rows:, 0:2] = 0.0
            out[:, rows:, 2] = _TRIVIAL_B
        self._hs_trivial = False

    def _relax_halfspaces(self, x0: FloatArray) -> bool:
        """Relax the clearance of planes the robot is already too close to; True if any."""
        if self._v_hs.shape[1] == 0 or self._hs_trivial:
            return False
        return relax_halfspaces(self._v_hs, x0, self._config.wall_clearance)

    def _escape_guess(self, x0: FloatArray) -> FloatArray:
        """A guess that turns to the free-space side, then drives off (see
        :func:`~heyrobot.mpc._escape.escape_guess`)."""
        return escape_guess(self._config, x0, self._v_hs[1], float(self._v_seg[0, 4]), self._guess)

    def _path_for(self, x0: FloatArray, context: MPCContext) -> tuple[Polyline, bool]:
        """The reference polyline and whether it is the same as at the previous tick."""
        polyline, points, same = reference_polyline(
            x0, context.path, context.goal, self._path_points, self._polyline
        )
        self._polyline = None if points is None else polyline
        self._path_points = points
        return polyline, same

    def _fill_path_and_guess(self, x0: FloatArray, context: MPCContext) -> FloatArray:
        dt = self._config.dt
        polyline, same = self._path_for(x0, context)
        prev = self._prev_z
        hint = None
        if prev is not None and same:
            hint = float(prev[1, 4])  # s at stage 1 of the previous plan
        s0 = polyline.project(x0[:2], hint)
        z = self._guess
        start_guess(z, x0, s0, prev, dt, self._initial_guess)
        self._initial_guess = None
        xs = z[:, :NX]
        layout = self._layout
        polyline.stage_segments(xs[:, 4], out=self._v_seg)
        self._p[layout.x0] = (x0[0], x0[1], x0[2], x0[3], s0)
        if context.goal is not None:
            self._p[layout.goal] = context.goal
            # Where to stand: the path's end (along the path), or the goal (ahead along
            # the heading, for a goal without a path).
            on_path = context.path is not None
            self._stages[:, layout.arrive] = polyline.length if on_path else NO_ARRIVAL
            self._stages[:, layout.arrive_goal] = 0.0 if on_path else 1.0
        else:
            self._p[layout.goal] = polyline.points[-1]
            self._stages[:, layout.arrive] = NO_ARRIVAL
            self._stages[:, layout.arrive_goal] = 0.0
        return self._guess_flat

    # ---- solving --------------------------------------------------------------------
    def _attempt_order(self) -> list[NLPSolverName]:
        return attempt_order(
            self._primary,
            self._fallback,
            failed_ticks=self._failed_ticks,
            converge_next=self._converge_next,
            warm=self._prev_z is not None,
        )

    def _rti_steps(self) -> int:
        return COLD_RTI_ITERATIONS if self._converge_next else self._warm_rti_iterations

    def _attempt(
        self, name: NLPSolverName, guess: FloatArray, deadline: float, steps: int
    ) -> Attempt:
        cap = self._step_cap
        more = None if cap is None else min(cap, self._config.rti_iterations)
        steps = steps if cap is None else min(steps, cap)
        return self._runner.attempt(
            name, guess, rti_steps=steps, deadline=deadline, converge_steps=more
        )

    def _plan_from_z(self, attempt: Attempt, name: str, iterations: int, start: float) -> Plan:
        n = self._config.horizon
        z = attempt.z.reshape(n + 1, NX + NU)
        self._prev_z = z
        self._prev_inputs = z[:n, NX:]
        return optimal_plan(self._config, attempt, name, iterations, start)

    def _fallback_plan(self, x0: FloatArray, iterations: int, start: float, reason: str) -> Plan:
        people = self._people
        people.set_yield(False)
        if self._prev_inputs is not None:
            shifted = shifted_plan(
                self._model,
                self._config,
                x0,
                self._prev_inputs,
                people.xy,
                people.inv_r2,
                self._v_hs,
                self._stop_violation,
                axes=people.axis,
                shares=(people.lateral, people.ahead),
            )
            if shifted is not None:
                return self._stored_plan(
                    *shifted,
                    "fallback",
                    iterations,
                    start,
                    f"shifted previous plan ({reason})",
                    "shifted",
                )
        states, inputs, turn = best_stop(
            self._brake_model, self._config, x0, people.xy, people.inv_r2, self._v_hs
        )
        how = "" if turn == 0.0 else f", turning {'left' if turn > 0 else 'right'}"
        return self._stored_plan(
            states, inputs, "brake", iterations, start, f"braking{how} ({reason})", "brake"
        )

    def _stop_violation(self, last: FloatArray) -> float:
        """The terminal-constraint value at a plan's last state under this tick's parameters."""
        n = self._config.horizon
        return terminal_violation(
            self._problem.terminal_check, last, self._stages[n - 1], self._stages[n]
        )

    def _stored_plan(
        self,
        states: FloatArray,
        inputs: FloatArray,
        status: PlanStatus,
        iterations: int,
        start: float,
        message: str,
        solver: str,
    ) -> Plan:
        s0 = float(self._p[self._layout.x0][4])
        plan, self._prev_z = stored_plan(
            self._config, s0, states, inputs, status, iterations, start, message, solver
        )
        self._prev_inputs = inputs
        return plan

    def take_iterate(self, message: str) -> Plan:
        """After a failed :meth:`solve`: its last attempt (:attr:`last_failed_attempt`, a
        caller judged it good enough) as the tick's plan, status ``"fallback"``."""
        last = self._last_failed
        if last is None:
            raise SolverError("take_iterate needs a failed solve")
        self._pending = self._last_failed = None
        self._converge_next, self._failed_ticks = False, 0
        plan = self._plan_from_z(last, "rti", last.iterations, time.perf_counter())
        return replace(plan, status="fallback", message=message)

    @property
    def last_failed_attempt(self) -> Attempt | None:
        """The last attempt of the last :meth:`solve` if it failed."""
        return self._last_failed


def default_cost_limits(config: MPCConfig) -> CostLimits:
    """The cost limits of a planner built without any: from the robot's actuator limits,
    with the clearance of the configured radii."""
    from heyrobot.costs import CostLimits

    return CostLimits.from_unicycle(
        config.limits, clearance=config.robot_radius + config.human_radius
    )


def default_cost_spec(limits: CostLimits) -> CostSpec:
    """The cost of a planner built without one: the paper's path following."""
    from heyrobot.costs import reference_spec

    return reference_spec("path", limits=limits)
