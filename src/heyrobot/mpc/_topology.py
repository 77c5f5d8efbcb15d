"""Topology-guided MPC (T-MPC++): several local MPCs in distinct homotopy classes, in parallel.

In the spirit of de Groot et al. (2024), "Topology-Driven Parallel Trajectory Optimization in
Dynamic Environments": a single local MPC follows its warm start and can get trapped behind
(or steered into) a group of oncoming people. Each tick, :class:`TopologyPlanner`

1. enumerates the homotopy classes with respect to the nearest predicted people (pass each
   on the left or the right) and computes a geometric guidance trajectory per feasible class
   in space-time (:func:`~heyrobot.mpc._guidance.guidance_candidates`);
2. solves up to ``n_guided`` guided MPCs, each initialised from its class's guidance (or its
   own previous solution when it stayed in the same class) and kept in the class by one
   separating halfspace per person and stage (a tangent of the person's disc, facing the
   guidance), plus one unguided MPC that is exactly the single solver;
3. runs them in parallel threads when there are at least three (CasADi releases the GIL
   while a solver runs; shorter ticks run on the calling thread);
4. executes the cheapest collision-free plan (status ``"optimal"``), with a bonus for the
   class executed at the previous tick so the robot does not dither between classes.

If no candidate is optimal, the unguided solver's plan is returned; it implements the single
solver's failure contract (shifted previous plan, then braking), so :meth:`solve` never raises
for numerical trouble. The unguided solver always continues from the executed plan.

Classes are keyed by the index of the person in :attr:`MPCContext.humans`, which therefore
should list the same people in the same order from tick to tick (tracker order).
"""

from __future__ import annotations

import logging
import math
import os
import queue
import threading
import time
import weakref
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from heyrobot._switch import lowered
from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError, SolverError
from heyrobot.mpc._attempt import RTI_GAP_TOL
from heyrobot.mpc._config import MPCConfig, TopologySettings
from heyrobot.mpc._context import MPCContext, check_context
from heyrobot.mpc._guidance import GuidanceCandidate, class_label, guidance_candidates
from heyrobot.mpc._guided import GuidedSolver, Slot, assign_slots, guided_context
from heyrobot.mpc._path import Polyline, reference_polyline
from heyrobot.mpc._plan import Plan, state_is_usable, state_vector
from heyrobot.mpc._planner import Planner, WarmStart, frozen_copy
from heyrobot.mpc._ranking import CandidateResult, TopologyChoice, rank_candidates, sides_of
from heyrobot.mpc._solver import MPCSolver, default_cost_limits, default_cost_spec
from heyrobot.state import RobotState

if TYPE_CHECKING:
    from heyrobot.costs import CompiledCost, CostLimits, CostSpec, WeightedCost

__all__ = ["GuidedWarmStart", "Sides", "TopologyPlanner", "TopologyWarmStart"]

logger = logging.getLogger(__name__)


_PARALLEL_FROM = 3
"""Solves per tick from which they are spread over the worker threads."""
_WARMING_TICKS = 2
"""Ticks a guided candidate that is not usable yet goes on from its iterate (RTI over
ticks) before it starts again from its guidance."""


Sides = tuple[tuple[int, int], ...]
"""A homotopy class as ``(person index, side)`` pairs (``+1`` left, ``-1`` right)."""


@dataclass(frozen=True, kw_only=True)
class GuidedWarmStart:
    """The warm start of one guided solver of a topology-guided planner."""

    solver: WarmStart
    """The guided solver's own warm start."""
    sides: Sides | None
    """The class that warm start is in (``None``: no usable warm start)."""


@dataclass(frozen=True, kw_only=True)
class TopologyWarmStart(WarmStart):
    """The warm start of a :class:`TopologyPlanner`: the fields of :class:`WarmStart` are its
    unguided MPC's (what a single solver continues from); the rest is its own."""

    guided: tuple[GuidedWarmStart, ...] = ()
    """The guided solvers' warm starts, in slot order."""
    last_sides: Sides | None = None
    """The class executed at the previous tick."""
    last_states: FloatArray | None = None
    """The executed plan's states ``(N + 1, 4)``."""


def _shutdown(pool: ThreadPoolExecutor) -> None:
    pool.shutdown(wait=False, cancel_futures=True)


def _settings(
    settings: TopologySettings | None, overrides: dict[str, float | None]
) -> TopologySettings:
    """``settings`` (or the defaults) with the fields named in ``overrides`` replaced.

    Raises:
        ConfigError: For a name that is not a field, or an invalid value.
    """
    base = TopologySettings() if settings is None else settings
    if not isinstance(base, TopologySettings):
        raise ConfigError(f"settings must be a TopologySettings, got {type(base).__name__}")
    if not overrides:
        return base
    unknown = sorted(set(overrides) - set(TopologySettings.__dataclass_fields__))
    if unknown:
        raise ConfigError(
            f"unknown TopologyPlanner option(s) {', '.join(unknown)}; the options are the "
            "fields of TopologySettings"
        )
    return replace(base, **overrides)  # type: ignore[arg-type]


class TopologyPlanner:
    """Topology-guided parallel MPC, a drop-in for :class:`~heyrobot.mpc.MPCSolver`.

    Args:
        config: Problem size, robot geometry and solvers, as for the single solver. The
            unguided MPC uses it as it is; the guided ones get ``settings.class_rows`` extra
            halfspace rows per stage for their class constraints and no converging fallback
            (a guided candidate that fails is simply not chosen).
        cost_spec: The cost to minimise; by default the paper's path following (a Navigator
            rebuilds the planner for its task's cost).
        settings: The planner's options (number of guided MPCs, threads, ranking); the
            defaults of :class:`TopologySettings` if omitted.
        cost_limits: Bounds of the built-in cost parameters (as for ``MPCSolver``).
        **overrides: Fields of :class:`TopologySettings` by name, replacing those of
            ``settings`` (a shorthand: ``TopologyPlanner(config, spec, n_guided=2)``).

    Raises:
        ConfigError: For invalid options.
        CostSpecError: If the cost does not compile.
        SolverError: If a problem cannot be built.
    """

    label = "tmpc"
    """Short name of this kind of planner, for logs, tables and recordings."""

    def __init__(
        self,
        config: MPCConfig,
        cost_spec: CostSpec | None = None,
        *,
        settings: TopologySettings | None = None,
        cost_limits: CostLimits | None = None,
        **overrides: float | None,
    ) -> None:
        from heyrobot.costs import compile_cost

        start = time.perf_counter()
        if not isinstance(config, MPCConfig):
            raise SolverError(f"config must be an MPCConfig, got {type(config).__name__}")
        settings = _settings(settings, overrides)
        self._settings = settings
        self._config = config
        self._last_states: FloatArray | None = None
        limits = cost_limits if cost_limits is not None else default_cost_limits(config)
        self._cost_limits = limits
        spec = cost_spec if cost_spec is not None else default_cost_spec(limits)
        compiled = compile_cost(spec, n_humans=config.n_humans, limits=limits)
        # Without corridor constraints the MPCs get no corridor rows (the guidance still
        # keeps inside the corridor).
        walls = config.n_halfspaces if settings.corridor_constraints else 0
        self._unguided = MPCSolver.from_compiled(replace(config, n_halfspaces=walls), compiled)
        guided_config = replace(
            config, n_halfspaces=walls + settings.class_rows, fallback_nlp_solver=None
        )
        self._guided_config = guided_config
        self._slots: list[Slot] = []
        first: GuidedSolver | None = None
        for _ in range(settings.n_guided):
            # The guided solvers share one compiled problem (each has its own buffers).
            solver = GuidedSolver.from_compiled(guided_config, compiled, like=first)
            if not isinstance(solver, GuidedSolver):  # pragma: no cover - invariant
                raise SolverError("internal error: guided solver of the wrong type")
            solver.set_step_cap(settings.guided_iterations)
            first = first or solver
            self._slots.append(Slot(solver=solver))
        workers = settings.workers
        n_workers = workers if workers is not None else (os.cpu_count() or 1)
        self._n_workers = max(1, min(n_workers, settings.n_guided + 1))
        self._pool: ThreadPoolExecutor | None = None
        if self._n_workers > 1:
            self._pool = ThreadPoolExecutor(
                max_workers=self._n_workers - 1, thread_name_prefix="heyrobot-tmpc"
            )
            weakref.finalize(self, _shutdown, self._pool)
        self._last_sides: dict[int, int] | None = None
        self._last_guided = False
        self._last_choice: TopologyChoice | None = None
        self._polyline: Polyline | None = None
        self._path_points: FloatArray | None = None
        self._s_hint: float | None = None
        self.build_time_s = time.perf_counter() - start
        """Time it took to compile the cost and build all solvers [s]."""
        logger.debug(
            "built T-MPC with %d guided solvers in %.1f ms",
            settings.n_guided,
            1e3 * self.build_time_s,
        )

    # ---- the MPCSolver surface ------------------------------------------------------------
    @property
    def config(self) -> MPCConfig:
        """The configuration the planner was built with (that of the unguided MPC)."""
        return self._config

    @property
    def cost(self) -> CompiledCost:
        """The compiled cost all candidates minimise."""
        return self._unguided.cost

    @property
    def settings(self) -> TopologySettings:
        """The planner's options."""
        return self._settings

    @property
    def n_guided(self) -> int:
        """Number of guided MPCs."""
        return self._settings.n_guided

    @property
    def workers(self) -> int:
        """Threads solving candidates in parallel (the calling thread included)."""
        return self._n_workers

    @property
    def last_choice(self) -> TopologyChoice | None:
        """The candidates of the last tick and which one was executed."""
        return self._last_choice

    @property
    def diagnostics(self) -> TopologyChoice | None:
        """The :class:`Planner` protocol's diagnostics: :attr:`last_choice`."""
        return self._last_choice

    def rebuild(
        self, cost_spec: CostSpec, *, cost_limits: CostLimits | None = None
    ) -> TopologyPlanner:
        """A new planner with the same configuration and settings for ``cost_spec``; it
        takes over this planner's warm starts.

        Args:
            cost_spec: The cost to minimise.
            cost_limits: The limits to check it with; by default this planner's.
        """
        limits = cost_limits if cost_limits is not None else self._cost_limits
        planner = TopologyPlanner(
            self._config, cost_spec, settings=self._settings, cost_limits=limits
        )
        planner.set_warm_start(self.warm_start())
        return planner

    @property
    def unguided(self) -> MPCSolver:
        """The unguided solver (T-MPC++'s extra candidate); it carries the failure contract."""
        return self._unguided

    def warm_start(self) -> TopologyWarmStart:
        """The warm start as a plain value: the unguided MPC's (the fields of
        :class:`WarmStart`, what a single solver continues from), every guided solver's and
        the executed class."""
        unguided = self._unguided.warm_start()
        return TopologyWarmStart(
            **{f.name: getattr(unguided, f.name) for f in fields(WarmStart)},
            guided=tuple(
                GuidedWarmStart(
                    solver=slot.solver.warm_start(),
                    sides=None if slot.sides is None else tuple(slot.sides.items()),
                )
                for slot in self._slots
            ),
            last_sides=None if self._last_sides is None else tuple(self._last_sides.items()),
            last_states=frozen_copy(self._last_states),
        )

    def set_warm_start(self, warm_start: WarmStart) -> None:
        """Continue from ``warm_start``, of another planner or a single solver.

        The unguided MPC takes its top-level fields (same horizon needed, else ignored).
        From a topology-guided planner, the guided solvers take theirs slot by slot, with
        their classes and the class executed last; from a single solver, the guided
        solvers keep their own warm starts but no class.

        Raises:
            SolverError: If ``warm_start`` is not a :class:`WarmStart`.
        """
        self._unguided.set_warm_start(warm_start)
        if not isinstance(warm_start, TopologyWarmStart):
            for slot in self._slots:
                slot.sides = None
            self._last_sides = None
            self._last_states = None
            return
        for mine, theirs in zip(self._slots, warm_start.guided, strict=False):
            mine.solver.set_warm_start(theirs.solver)
            mine.sides = None if theirs.sides is None else dict(theirs.sides)
        last = warm_start.last_sides
        self._last_sides = None if last is None else dict(last)
        self._last_states = warm_start.last_states

    def copy_warm_start_from(self, other: Planner) -> None:
        """Take over another planner's (or single solver's) warm start; the same as
        ``set_warm_start(other.warm_start())``."""
        self.set_warm_start(other.warm_start())

    def reset_warm_start(self) -> None:
        """Forget every previous plan and class; the next tick starts cold."""
        self._unguided.reset_warm_start()
        for slot in self._slots:
            slot.solver.reset_warm_start()
            slot.sides = None
        self._last_sides = None
        self._last_choice = None
        self._last_states = None
        self._s_hint = None

    def close(self) -> None:
        """Stop the worker threads (also done when the planner is garbage collected)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
            self._n_workers = 1

    # ---- one tick -------------------------------------------------------------------------
    def solve(
        self, state: FloatArray | RobotState, context: MPCContext, behavior: WeightedCost
    ) -> Plan:
        """Plan from ``state``: every candidate in parallel, the best optimal one executed.

        Args:
            state: The robot state ``(x, y, theta, v)`` or a :class:`RobotState`.
            context: Human predictions, corridor halfspaces, path and goal.
            behavior: Weights and parameter values (the built cost structure).

        Returns:
            The executed plan; its ``message`` starts with ``"tmpc <class>
            (<optimal>/<candidates> optimal)"`` and :attr:`last_choice` has the details.
            Numerical failures are reported in the status, never raised. A non-finite (or
            out-of-range) state gives the unguided solver's straight stop without any
            guidance or solver (see :meth:`MPCSolver.solve`).

        Raises:
            SolverError: For wrong shapes, a context with a non-finite value, or a
                behaviour with another cost structure.
        """
        start = time.perf_counter()
        x0 = state_vector(state)
        check_context(context)
        n = self._config.horizon
        if context.humans.shape[0] != n + 1:
            raise SolverError(
                f"context.humans has {context.humans.shape[0]} stages but the solver plans "
                f"N + 1 = {n + 1}; predict the people over the solver's horizon"
            )
        if not state_is_usable(x0):
            return self._blind_brake(x0, context, behavior, start)
        deadline = start + self._config.max_wall_time
        settings = self._settings
        own = context
        if not settings.corridor_constraints and context.halfspaces is not None:
            own = MPCContext(
                humans=context.humans,
                human_radii=context.human_radii,
                path=context.path,
                goal=context.goal,
                followed=context.followed,
            )
        job_sides: list[dict[int, int] | None] = [None]
        prepared: list[tuple[list[GuidanceCandidate], list[tuple[Slot, GuidanceCandidate]]]] = []

        phases: list[tuple[str, float]] = []

        def prepare() -> list[tuple[MPCSolver, MPCContext]]:
            begin = time.perf_counter()
            found = self._candidates(x0, context, behavior) if self._slots else []
            pairs = assign_slots(
                self._slots,
                found,
                x0,
                context.humans,
                last_sides=self._last_sides,
                last_states=self._last_states,
                config=self._guided_config,
                cold_starts=settings.cold_starts,
            )
            prepared.append((found, pairs))
            extra: list[tuple[MPCSolver, MPCContext]] = []
            for slot, candidate in pairs:
                guided = guided_context(
                    self._config,
                    context,
                    candidate,
                    x0,
                    class_rows=settings.class_rows,
                    clearances=self._clearances(context),
                    margin=settings.guidance_margin,
                    mode=settings.class_constraints,
                    corridor=settings.corridor_constraints,
                )
                extra.append((slot.solver, guided))
                job_sides.append(dict(zip(candidate.humans, candidate.sides, strict=True)))
            phases.append(("guidance", time.perf_counter() - begin))
            return extra

        begin = time.perf_counter()
        plans = self._run(x0, own, behavior, prepare, deadline)
        phases.append(("solve", time.perf_counter() - begin - phases[0][1]))
        candidates, used = prepared[0]
        near = None
        if any(plan.status == "optimal" for plan in plans):
            self._unguided.drop_deferred()
        elif (near := self._nearly_feasible(plans, used)) is not None:
            if near > 0:
                self._unguided.drop_deferred()
        elif plans[0].solver == "none":
            # Nothing succeeded: the unguided MPC's converging fallback (if the tick has
            # time for it), else its fallback plan (the shifted previous plan, a brake).
            begin = time.perf_counter()
            plans[0] = self._unguided.finish_deferred(deadline)
            phases.append(("fallback", time.perf_counter() - begin))
        begin = time.perf_counter()
        considered = candidates[0].humans if candidates else ()
        credit = settings.consistency_unguided or self._last_guided
        chosen, results = rank_candidates(
            plans,
            job_sides,
            [candidate.label for _, candidate in used],
            candidates,
            context.humans,
            last_sides=self._last_sides if credit else None,
            bonus=settings.consistency_bonus,
            avoid_dead_ends=settings.avoid_dead_ends,
            unguided_bonus=settings.consistency_unguided,
        )
        if near is not None:
            chosen = near
        for (slot, _), plan in zip(used, plans[1:], strict=True):
            if plan.status == "optimal":
                slot.failures = 0
            elif plan.solver == "none" and slot.failures < _WARMING_TICKS:
                slot.failures += 1  # not usable yet: it goes on from its iterate next tick
            else:
                slot.sides = None  # its warm start is not in the class any more
                slot.failures = 0
        busy = {id(slot) for slot, _ in used}
        for slot in self._slots:
            if id(slot) not in busy:
                slot.sides = None  # not solved this tick: its warm start is stale
        best = plans[chosen]
        if chosen > 0:
            # The unguided MPC continues from the executed plan (and its fallback, should
            # every candidate fail next tick, shifts the executed plan).
            self._unguided.copy_warm_start_from(used[chosen - 1][0].solver)
        sides = (
            job_sides[chosen] if chosen > 0 else sides_of(best.states, considered, context.humans)
        )
        self._last_sides = sides if best.status == "optimal" else None
        self._last_guided = chosen > 0
        self._last_states = np.asarray(best.states)
        self._s_hint = float(best.progress[1]) if best.progress.shape[0] > 1 else None
        label = results[chosen].label
        if chosen == 0 and considered and sides:
            label = f"unguided ({class_label(tuple(sides), tuple(sides.values()))})"
        n_feasible = sum(r.status == "optimal" for r in results)
        phases.append(("rank", time.perf_counter() - begin))
        self._last_choice = TopologyChoice(
            label=label,
            sides=tuple(sorted((sides or {}).items())),
            chosen=chosen,
            n_feasible=n_feasible,
            candidates=tuple(results),
            phases=tuple(phases),
        )
        message = f"tmpc {label} ({n_feasible}/{len(results)} optimal): {best.message}"
        iterations = sum(p.iterations for p in plans)
        return replace(
            best,
            message=message,
            iterations=iterations,
            solve_time_s=time.perf_counter() - start,
        )

    def _nearly_feasible(
        self, plans: list[Plan], used: list[tuple[Slot, GuidanceCandidate]]
    ) -> int | None:
        """With no candidate optimal: the one whose RTI iterate violates the collision
        constraints least, if by at most ``settings.slack`` (and is otherwise consistent);
        its plan replaces the failed one in ``plans`` (status ``"fallback"``)."""
        slack = self._settings.slack
        if slack <= 0.0:
            return None
        solvers: list[MPCSolver] = [self._unguided, *(slot.solver for slot, _ in used)]
        best: tuple[float, int] | None = None
        for i, (plan, solver) in enumerate(zip(plans, solvers, strict=True)):
            attempt = solver.last_failed_attempt
            if plan.solver != "none" or attempt is None:
                continue  # skipped, or not this tick's
            violation = attempt.violation
            if not (violation <= slack and attempt.gap <= RTI_GAP_TOL):
                continue
            if np.all(np.isfinite(attempt.z)) and (best is None or violation < best[0]):
                best = (violation, i)
        if best is None:
            return None
        violation, i = best
        label = "unguided" if i == 0 else used[i - 1][1].label
        plans[i] = solvers[i].take_iterate(
            f"nearly feasible {label} (collision constraint {violation:.2g} within the slack "
            f"{slack:g})"
        )
        return i

    def _blind_brake(
        self, x0: FloatArray, context: MPCContext, behavior: WeightedCost, start: float
    ) -> Plan:
        """A state that cannot be planned from: no guidance, the unguided solver's stop."""
        plan = self._unguided.solve(x0, context, behavior)  # checks the behaviour, brakes
        self.reset_warm_start()
        result = CandidateResult(
            label="unguided",
            guided=False,
            status=plan.status,
            cost=math.nan,
            score=math.inf,
            plan=plan,
        )
        self._last_choice = TopologyChoice(
            label="unguided", sides=(), chosen=0, n_feasible=0, candidates=(result,)
        )
        return replace(
            plan,
            message=f"tmpc unguided (0/1 optimal): {plan.message}",
            solve_time_s=time.perf_counter() - start,
        )

    # ---- guidance -------------------------------------------------------------------------
    def _reference(self, x0: FloatArray, context: MPCContext) -> tuple[Polyline, float]:
        polyline, points, same = reference_polyline(
            x0, context.path, context.goal, self._path_points, self._polyline
        )
        self._polyline = None if points is None else polyline
        self._path_points = points
        if points is None:
            return polyline, 0.0
        if not same:
            self._s_hint = None
        return polyline, polyline.project(x0[:2], self._s_hint)

    def _clearances(self, context: MPCContext) -> FloatArray:
        cfg = self._config
        count = context.humans.shape[1]
        radii = (
            np.full(count, cfg.human_radius) if context.human_radii is None else context.human_radii
        )
        clear: FloatArray = (
            cfg.robot_radius + cfg.safety_margin + self._settings.guidance_margin + radii
        )
        return clear

    def _candidates(
        self, x0: FloatArray, context: MPCContext, behavior: WeightedCost
    ) -> list[GuidanceCandidate]:
        cfg = self._config
        lim = cfg.limits
        polyline, s0 = self._reference(x0, context)
        v_ref = behavior.params.get("v_ref") if hasattr(behavior, "params") else None
        v_nom = float(v_ref) if v_ref is not None else 0.6 * lim.v_max
        v_nom = min(max(v_nom, 0.3), lim.v_max)
        if context.goal is not None and context.path is None:
            dist = float(np.hypot(context.goal[0] - x0[0], context.goal[1] - x0[1]))
            v_nom = min(v_nom, max(0.3, math.sqrt(2.0 * 0.5 * lim.a_max * dist)))
        return guidance_candidates(
            x0,
            polyline,
            s0,
            context.humans,
            self._clearances(context),
            dt=cfg.dt,
            v_nominal=v_nom,
            a_max=0.5 * lim.a_max,
            halfspaces=context.halfspaces,
            wall_clearance=cfg.wall_clearance,
            max_humans=self._settings.max_humans,
        )

    # ---- solving and choosing -------------------------------------------------------------
    def _run(
        self,
        x0: FloatArray,
        context: MPCContext,
        behavior: WeightedCost,
        prepare: Callable[[], list[tuple[MPCSolver, MPCContext]]],
        deadline: float,
    ) -> list[Plan]:
        """Solve the unguided MPC and the guided ones ``prepare`` returns.

        Without a pool everything runs here, one after the other. With one (and
        ``overlap_guidance``), a worker starts on the unguided MPC at once while this
        thread computes the guidance (``prepare``); then this thread and the workers take
        the guided solves from a shared queue. Without ``overlap_guidance`` the guidance
        runs first and the pool is only used from ``_PARALLEL_FROM`` solves. Every solve
        stops at ``deadline``; a guided one not started by then is skipped (the unguided
        MPC, first in the queue, defers its converging fallback to the caller).
        """
        jobs: list[tuple[MPCSolver, MPCContext]] = [(self._unguided, context)]
        results: dict[int, Plan | BaseException] = {}
        pending: queue.SimpleQueue[int | None] = queue.SimpleQueue()
        # The unguided MPC's outcome (job 0, always started first): once it has an optimal
        # plan, a guided candidate whose iterate is still not usable after `give_up_after`
        # RTI steps stops there. Only job 0 decides, so which plans a tick makes does not
        # depend on which thread finishes first.
        unguided_done = threading.Event()
        after = self._settings.give_up_after

        def give_up(steps: int) -> bool:
            if after is None or steps < after:
                return False
            unguided_done.wait(max(0.0, deadline - time.perf_counter()))
            first = results.get(0)
            return isinstance(first, Plan) and first.status == "optimal"

        def work(i: int) -> None:
            solver, ctx = jobs[i]
            if i > 0 and time.perf_counter() > deadline:
                return  # skipped: the tick's deadline has passed
            try:
                if isinstance(solver, GuidedSolver):
                    solver.set_give_up(None if after is None else give_up)
                results[i] = solver.solve(
                    x0, ctx, behavior, deadline=deadline, defer_converging=i == 0
                )
            except BaseException as exc:  # re-raised on the calling thread
                results[i] = exc
            finally:
                if i == 0:
                    unguided_done.set()

        def worker() -> None:
            while True:
                i = pending.get()
                if i is None:
                    return
                work(i)

        pool = self._pool
        early = pool is not None and self._settings.overlap_guidance
        if not early:
            jobs.extend(prepare())
        if pool is None or (not early and len(jobs) < _PARALLEL_FROM):
            for i in range(len(jobs)):
                work(i)
        else:
            # A thread whose solver returned waits for the GIL until the thread running
            # Python code hands it over, by default every 5 ms (longer than a solve).
            with lowered(self._settings.switch_interval):
                pending.put(0)
                n_threads = self._n_workers - 1 if early else min(self._n_workers, len(jobs)) - 1
                futures = [pool.submit(worker) for _ in range(n_threads)]
                try:
                    if early:
                        jobs.extend(prepare())  # while a worker solves the unguided MPC
                    for k in range(1, len(jobs)):
                        pending.put(k)
                    while True:
                        try:
                            mine = pending.get_nowait()
                        except queue.Empty:
                            break
                        if mine is not None:
                            work(mine)
                finally:
                    for _ in futures:
                        pending.put(None)
                    for future in futures:
                        future.result()
        results_list = [results.get(i) for i in range(len(jobs))]
        first = results_list[0]
        if isinstance(first, BaseException):
            raise first  # misuse (shapes, structure): the single solver's errors
        if not isinstance(first, Plan):  # pragma: no cover - invariant
            raise SolverError("internal error: the unguided MPC produced no plan")
        plans: list[Plan] = []
        for i, result in enumerate(results_list):
            if isinstance(result, Plan):
                plans.append(result)
                continue
            if i == 0:  # pragma: no cover - invariant
                raise SolverError("internal error: a candidate produced no plan")
            if result is None:
                message = "not solved: the tick's deadline had passed"
                plans.append(
                    replace(first, status="brake", cost=math.nan, message=message, solver="skipped")
                )
                continue
            if isinstance(result, SolverError):
                raise result
            logger.warning("guided candidate %d failed: %s", i, result)
            plans.append(replace(first, status="brake", cost=math.nan))
        return plans
