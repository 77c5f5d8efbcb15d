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
from heyrobot.mpc._config import MPCConfig, NLPSolverName
from heyrobot.mpc._context import MPCContext, check_context
from heyrobot.mpc._escape import escape_guess, relax_halfspaces, sidestep_headings, turn_and_go
from heyrobot.mpc._fallback import (
    best_stop,
    blind_stop,
    shifted_plan,
    stored_trajectory,
    terminal_violation,
)
from heyrobot.mpc._path import Polyline
from heyrobot.mpc._people import YIELD_SPEED, HumanSlots
from heyrobot.mpc._plan import Plan, PlanStatus, state_is_usable, state_vector
from heyrobot.mpc._planner import Planner, WarmStart, frozen_copy
from heyrobot.mpc._problem import (
    NO_ARRIVAL,
    NU,
    NX,
    YIELD_MARGIN,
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
_FALLBACK_EVERY = 3
"""While ticks keep failing, the converging fallback runs on every third failed tick."""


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
    def from_compiled(cls, config: MPCConfig, cost: CompiledCost) -> MPCSolver:
        """Build a solver for an already compiled cost (compiled with ``config.n_humans``).

        The solver keeps the limits the cost was compiled with (``cost.limits``), so
        :meth:`rebuild` validates a new cost against the same limits.
        """
        start = time.perf_counter()
        solver = cls.__new__(cls)
        solver._setup(config, cost, set(), start)
        return solver

    def _setup(self, config: MPCConfig, cost: CompiledCost, keys: set[str], start: float) -> None:
        if not isinstance(config, MPCConfig):
            raise SolverError(f"config must be an MPCConfig, got {type(config).__name__}")
        self._config = config
        self._cost = cost
        self._cost_limits: CostLimits = cost.limits  # rebuild() validates with the same limits
        self._keys = keys | {cost.spec.structure_key()}
        self._model = UnicycleModel(limits=config.limits)
        primary: NLPSolverName = config.nlp_solver
        fallback = config.fallback_nlp_solver
        names: list[NLPSolverName] = [primary]
        if fallback is not None and fallback != primary:
            names.append(fallback)
        self._primary = primary
        self._fallback: NLPSolverName | None = fallback if fallback != primary else None
        self._problem = build_problem(config, cost, tuple(names))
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
        self._parked_inv_r2 = 1.0 / config.min_distance**2
        self._active_count = -1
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
        self, state: FloatArray | RobotState, context: MPCContext, behavior: WeightedCost
    ) -> Plan:
        """Plan from ``state`` for this tick's ``context`` under ``behavior``.

        Args:
            state: The robot state ``(x, y, theta, v)`` or a :class:`RobotState`.
            context: Human predictions, corridor halfspaces, path and goal.
            behavior: Weights and parameter values; its cost structure must be the one the
                solver was built for.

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

        attempts: list[str] = []
        iterations = 0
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
        # (solver, start, rest point out of people's way, RTI steps, one of the sidesteps)
        order = [(name, begin, False, self._rti_steps(), False) for name, begin in plain]
        if self._people.yielding:
            # Out of people's way first, when a plan can be: the first solver with the
            # rest point kept out of their predicted paths (and, standing, from guesses that
            # step aside), then the whole cascade without.
            first = plain[0]
            order[:0] = [
                (first[0], first[1], True, self._rti_steps(), False),
                *((self._primary, g, True, COLD_RTI_ITERATIONS, True) for g in self._sidesteps(x0)),
            ]
        deadline = start + self._config.max_wall_time
        stepped: list[tuple[Attempt, NLPSolverName]] = []
        for index, (name, start_from, yielding, steps, sidestep) in enumerate(order):
            if attempts and time.perf_counter() > deadline:
                attempts.append(
                    f"{name}: not tried (the tick has used its {self._config.max_wall_time:g} s)"
                )
                break
            if not yielding and self._people.yielding:
                self._people.set_yield(False)
            attempt = self._runner.attempt(name, start_from, rti_steps=steps)
            iterations += attempt.iterations
            if attempt.ok and sidestep:
                stepped.append((attempt, name))
            last_sidestep = sidestep and not (index + 1 < len(order) and order[index + 1][4])
            if stepped and last_sidestep:  # the cheaper way aside
                attempt, name = min(stepped, key=lambda pair: pair[0].cost)
            if attempt.ok and (not sidestep or last_sidestep):
                self._converge_next = False
                self._failed_ticks = 0
                plan = self._plan_from_z(attempt, name, iterations, start)
                if relaxed:
                    plan = replace(
                        plan,
                        message=f"{name} with the corridor clearance relaxed to the current "
                        "one (the robot is closer to an obstacle than its clearance)",
                    )
                elif yielding:
                    how = "stepping aside" if sidestep else "rest point"
                    plan = replace(plan, message=f"{name} ({how} out of people's way)")
                return plan
            how = " (relaxed)" if relaxed else " (out of people's way)" if yielding else ""
            if not attempt.ok:
                attempts.append(f"{name}{how}: {attempt.message}")
        self._converge_next = True
        self._failed_ticks += 1
        reason = "; ".join(attempts) or "no solver attempted"
        logger.debug("MPC solvers failed (%s)", reason)
        return self._fallback_plan(x0, iterations, start, reason)

    def _blind_brake(self, x0: FloatArray, start: float | None = None) -> Plan:
        """The plan for a state that cannot be planned from (NaN, inf or out of range).

        A straight stop at maximum deceleration, computed without any solver. The speed it
        brakes from is the measured one if that is finite, else the speed the previous plan
        (or the previous stop) predicted for now, else ``v_max`` (the worst case). Planned
        positions and headings are NaN where the state is unknown. The warm start is
        forgotten: the next tick starts cold.
        """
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
        if self._outside_logged:
            return
        x_min, x_max, y_min, y_max = self._cost.limits.workspace
        if x_min <= x0[0] <= x_max and y_min <= x0[1] <= y_max:
            return
        self._outside_logged = True
        logger.warning(
            "MPC: the robot at (%.2f, %.2f) is outside the workspace x in [%g, %g], y in "
            "[%g, %g] its cost was validated for; the cost may be undefined here (set "
            "CostLimits.workspace to the scene, e.g. CostLimits.with_workspace_around)",
            x0[0],
            x0[1],
            x_min,
            x_max,
            y_min,
            y_max,
        )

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
        path = context.path
        if path is not None:
            last = self._path_points
            same = last is not None and (
                last is path or (last.shape == path.shape and np.array_equal(last, path))
            )
            if same and self._polyline is not None:
                return self._polyline, True
            polyline = Polyline.from_points(path)
            self._polyline, self._path_points = polyline, path
            return polyline, False
        self._polyline = self._path_points = None
        if context.goal is not None:
            goal = np.asarray(context.goal)
            if float(np.hypot(*(goal - x0[:2]))) > 1e-3:
                return Polyline.from_points(np.stack([x0[:2], goal])), False
        return Polyline.ray(x0[:2], float(x0[2])), False

    def _fill_path_and_guess(self, x0: FloatArray, context: MPCContext) -> FloatArray:
        n = self._config.horizon
        dt = self._config.dt
        polyline, same = self._path_for(x0, context)
        prev = self._prev_z
        hint = None
        if prev is not None and same:
            hint = float(prev[1, 4])  # s at stage 1 of the previous plan
        s0 = polyline.project(x0[:2], hint)
        z = self._guess
        if prev is not None:
            z[:-1] = prev[1:]
            x, y, th, v, s = prev[-1, :NX].tolist()
            a, om = prev[-2, NX:].tolist()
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
            v = max(float(x0[3]), 0.0)
            z[:, 0] = x0[0] + v * t * math.cos(x0[2])
            z[:, 1] = x0[1] + v * t * math.sin(x0[2])
            z[:, 2] = x0[2]
            z[:, 3] = x0[3]
            z[:, 4] = s0 + v * t
            z[:, NX:] = 0.0
        z[0, :NX] = (x0[0], x0[1], x0[2], x0[3], s0)
        if self._initial_guess is not None:
            states, inputs = self._initial_guess
            self._initial_guess = None
            z[:, :4] = states
            z[0, :4] = x0
            step = np.hypot(np.diff(z[:, 0]), np.diff(z[:, 1]))
            z[0, 4] = s0
            z[1:, 4] = s0 + np.cumsum(step)
            z[:n, NX:] = inputs
            z[n, NX:] = inputs[-1]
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
        """Warm: the primary solver, then the fallback. After a failed tick: the converging
        fallback first, then the primary. With no warm start at all (first tick, after a
        reset) RTI is iterated first (cheap from the constant-velocity guess), then the
        fallback. While ticks keep failing (typically an infeasible problem, where an
        interior-point fallback spends tens of milliseconds before giving up), the fallback
        runs only on every ``_FALLBACK_EVERY``-th failed tick."""
        if self._fallback is None:
            return [self._primary]
        if self._failed_ticks and self._failed_ticks % _FALLBACK_EVERY:
            return [self._primary]
        if self._converge_next and self._prev_z is not None:
            return [self._fallback, self._primary]
        return [self._primary, self._fallback]

    def _rti_steps(self) -> int:
        return COLD_RTI_ITERATIONS if self._converge_next else self._warm_rti_iterations

    def _sidesteps(self, x0: FloatArray) -> list[FloatArray]:
        """Guesses that turn square to the path of someone walking at the robot's rest point,
        then drive off (see :func:`~heyrobot.mpc._escape.sidestep_headings`): a standing
        robot turns in place first, a moving one turns on an arc."""
        people = self._people
        cfg = self._config
        headings = sidestep_headings(
            x0,
            people.xy,
            people.axis,
            people.count,
            dt=cfg.dt,
            window=cfg.yield_time,
            reach=cfg.min_distance + YIELD_MARGIN,
        )
        if headings is None:
            return []
        moving = abs(float(x0[3])) >= YIELD_SPEED
        return [turn_and_go(cfg, x0, h, self._guess, keep_speed=moving) for h in headings]

    def _plan_from_z(self, attempt: Attempt, name: str, iterations: int, start: float) -> Plan:
        n = self._config.horizon
        z = attempt.z.reshape(n + 1, NX + NU)
        xs = z[:, :NX]
        us = z[:n, NX:]
        self._prev_z = z
        self._prev_inputs = us
        lim = self._config.limits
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

    def _fallback_plan(self, x0: FloatArray, iterations: int, start: float, reason: str) -> Plan:
        if self._prev_inputs is not None:
            people = self._people
            people.set_yield(False)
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
            self._model, self._config, x0, self._people.xy, self._people.inv_r2, self._v_hs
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
        if self._config.horizon != inputs.shape[0]:  # pragma: no cover - internal invariant
            raise SolverError("internal error: plan length mismatch")
        s0 = float(self._p[self._layout.x0][4])
        z, progress = stored_trajectory(states, inputs, s0, self._config.dt)
        self._prev_z = z
        self._prev_inputs = inputs
        return Plan(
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
