"""The value of each cost term over an MPC plan, for the live view's timelines.

:class:`PlanTermEvaluator` sums every term of the behaviour in effect over the plan's stages
``0 .. N`` (the last with ``u = 0``), as the MPC's objective does, so the weighted values add
up to the plan's objective. The per-stage context (reference-path point from the plan's
progress, goal, people, followed person) is packed in the cost's :class:`ContextLayout`,
the way :class:`~heyrobot.mpc.MPCSolver` packs it. The compiled cost is cached per cost
structure and the summing CasADi function per horizon; a tick's evaluation is one call
through a zero-copy buffer (tens of microseconds).

Two details of the solver are not known from a tick's frame and are approximated: the path
segment of a stage is the one holding the plan's progress (the solver takes the one holding
the warm start's progress; they differ only for a stage crossing a path corner, where the
segment's straight extension is used), and with more people than the solver's slots every
person is counted (the solver keeps those closest to its warm start). Inactive slots are
parked as :meth:`ContextLayout.pack` parks them; every library term and helper ignores them.
"""

from __future__ import annotations

import logging
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import casadi as ca
import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.costs import FOLLOWED_NAMES, CompiledCost, compile_cost
from heyrobot.errors import CostSpecError
from heyrobot.mpc import Polyline

if TYPE_CHECKING:
    from heyrobot.costs import WeightedCost
    from heyrobot.mpc import MPCContext, Plan

__all__ = ["DEFAULT_SLOTS", "PlanTermEvaluator", "PlanTerms"]

logger = logging.getLogger(__name__)


DEFAULT_SLOTS = 6
"""Human slots the cost is compiled with (``MPCConfig.n_humans``' default); more when a tick
has more people (at most 64, the layout's limit)."""
MAX_SLOTS = 64
_CACHED_COSTS = 8
"""Compiled costs kept (least recently used first out)."""


@dataclass(frozen=True, kw_only=True)
class PlanTerms:
    """Every term of one tick's cost over its plan, keyed by term name."""

    values: dict[str, float]
    """Unweighted value of each term, summed over stages ``0 .. N``."""
    weighted: dict[str, float]
    """Each value times its weight in effect (they sum to the plan's objective)."""


class _PlanFunction:
    """``(states, inputs, contexts, params) -> sum over stages of the term values`` for one
    compiled cost and horizon, called through a zero-copy buffer."""

    def __init__(self, cost: CompiledCost, horizon: int) -> None:
        layout = cost.layout
        stages = horizon + 1
        n_terms = len(cost.term_names)
        x = ca.SX.sym("x", 4, stages)
        u = ca.SX.sym("u", 2, stages)
        ctx = ca.SX.sym("ctx", layout.size, stages)
        p = ca.SX.sym("p", len(cost.param_names))
        ones = ca.DM.ones(n_terms, 1)
        total = ca.sum2(cost.term_values.map(stages)(x, u, ctx, ones, p))
        fn = ca.Function("plan_terms", [x, u, ctx, p], [total])
        # Column-major (rows, stages) matrices are C-ordered (stages, rows) arrays.
        self.x = np.zeros((stages, 4))
        self.u = np.zeros((stages, 2))
        self.ctx = np.zeros((stages, layout.size))
        self.p = np.zeros(len(cost.param_names))
        self.out = np.zeros(n_terms)
        buf, trigger = fn.buffer()
        buf = cast(Any, buf)  # the stubs' set_arg/set_res signatures differ from the binding
        arrays: list[Any] = [self.x, self.u, self.ctx, self.p, self.out]
        for i, array in enumerate(arrays[:4]):
            buf.set_arg(i, memoryview(array.reshape(-1)))
        buf.set_res(0, memoryview(arrays[4]))
        self._fn = fn  # keeps the function alive with its buffer
        self._buffer = buf
        self._trigger = trigger
        self.path_cols = [layout.index(name) for name in ("path_x", "path_y", "path_heading")]
        self.goal_cols = [layout.index("goal_x"), layout.index("goal_y")]
        self.human_cols = np.array(
            [
                [layout.index(f"{kind}_{i}") for kind in ("human_x", "human_y", "human_active")]
                for i in range(layout.n_humans)
            ],
            dtype=np.intp,
        ).reshape(layout.n_humans, 3)
        self.followed_cols = [layout.index(name) for name in FOLLOWED_NAMES]
        self.parked = float(layout.parked_position)

    def __call__(self) -> FloatArray:
        self._trigger()
        result: FloatArray = self.out.copy()
        return result


class PlanTermEvaluator:
    """The value of each cost term of a tick's behaviour over the tick's plan.

    Not thread-safe: use it from one thread (the recorder's logging thread).

    Args:
        slots: Human slots to compile the cost with (more when a tick has more people).
    """

    def __init__(self, *, slots: int = DEFAULT_SLOTS) -> None:
        self._slots = max(1, min(int(slots), MAX_SLOTS))
        self._costs: OrderedDict[tuple[Any, ...], CompiledCost | None] = OrderedDict()
        self._functions: dict[tuple[int, int], _PlanFunction] = {}
        self._path: tuple[FloatArray, Polyline] | None = None
        self._last: (
            tuple[WeightedCost, tuple[CompiledCost, FloatArray, FloatArray] | None] | None
        ) = None
        self.failures = 0
        """Costs that could not be compiled here (their ticks log no term values)."""

    def compiled(self, behavior: WeightedCost, n_people: int = 0) -> CompiledCost | None:
        """The behaviour's compiled cost, built once per cost structure and kept.

        Args:
            behavior: The behaviour whose cost to compile (with its ``limits``).
            n_people: People of the tick: the cost gets at least as many human slots (up
                to 64; more slots means one more compilation).

        Returns:
            The compiled cost, or ``None`` if it does not compile (warned once).
        """
        slots = self._slots
        while slots < min(n_people, MAX_SLOTS):
            slots = min(2 * slots, MAX_SLOTS)
        self._slots = slots
        limits = behavior.limits
        limits_key: object = limits
        try:
            hash(limits)
        except TypeError:
            limits_key = id(limits)
        key = (behavior.spec.structure_key(), slots, limits_key)
        if key in self._costs:
            self._costs.move_to_end(key)
            return self._costs[key]
        cost: CompiledCost | None
        try:
            cost = compile_cost(behavior.spec, n_humans=slots, limits=limits)
        except CostSpecError:
            self.failures += 1
            logger.warning("the cost of a tick does not compile; its terms are not logged")
            cost = None
        self._costs[key] = cost
        if len(self._costs) > _CACHED_COSTS:
            _, old = self._costs.popitem(last=False)
            if old is not None:
                self._functions = {k: f for k, f in self._functions.items() if k[0] != id(old)}
        return cost

    def evaluate(
        self, plan: Plan, behavior: WeightedCost, context: MPCContext | None
    ) -> PlanTerms | None:
        """Sum every term of ``behavior`` over ``plan`` under ``context``.

        Returns:
            The values, or ``None`` when there is nothing to evaluate: no context (the tick
            did not plan), a plan with non-finite states, inputs or progress (a brake
            without a known state), or a cost that does not compile here.
        """
        if context is None:
            return None
        states = np.asarray(plan.states, dtype=float)
        inputs = np.asarray(plan.inputs, dtype=float)
        progress = np.asarray(plan.progress, dtype=float).reshape(-1)
        if states.ndim != 2 or states.shape[0] < 2 or states.shape[1] < 4:
            return None
        stages = states.shape[0]
        horizon = stages - 1
        if inputs.shape != (horizon, 2) or progress.shape != (stages,):
            return None
        if not (
            np.isfinite(states[:, :4]).all()
            and np.isfinite(inputs).all()
            and np.isfinite(progress).all()
        ):
            return None
        humans = np.asarray(context.humans, dtype=float)
        if humans.ndim != 3 or humans.shape[0] != stages:
            return None
        prepared = self._prepare(behavior, humans.shape[1])
        if prepared is None:
            return None
        cost, weights, params = prepared
        fn = self._function(cost, horizon)
        fn.x[:] = states[:, :4]
        fn.u[:horizon] = inputs
        fn.u[horizon] = 0.0
        fn.p[:] = params
        if not self._pack(fn, states[0], progress, humans, context):
            return None
        values = fn()
        if not np.isfinite(values).all():
            return None
        names = cost.term_names
        return PlanTerms(
            values={name: float(v) for name, v in zip(names, values, strict=True)},
            weighted={
                name: float(w * v) for name, w, v in zip(names, weights, values, strict=True)
            },
        )

    def _prepare(
        self, behavior: WeightedCost, n_people: int
    ) -> tuple[CompiledCost, FloatArray, FloatArray] | None:
        """The compiled cost, weight and parameter vectors (kept for the last behaviour:
        the same object is in effect for many ticks)."""
        last = self._last
        if last is not None and last[0] is behavior and n_people <= self._slots:
            return last[1]
        cost = self.compiled(behavior, n_people)
        prepared = None
        if cost is not None:
            try:
                prepared = (
                    cost,
                    cost.weight_vector(behavior.weights),
                    cost.param_vector(behavior.params),
                )
            except CostSpecError:
                prepared = None
        self._last = (behavior, prepared)
        return prepared

    def _function(self, cost: CompiledCost, horizon: int) -> _PlanFunction:
        key = (id(cost), horizon)
        fn = self._functions.get(key)
        if fn is None:
            fn = self._functions[key] = _PlanFunction(cost, horizon)
        return fn

    def _polyline(self, x0: FloatArray, context: MPCContext) -> Polyline:
        """The reference path the solver plans along: the context's path, else the line to
        the goal, else a ray along the heading."""
        path = context.path
        if path is not None:
            cached = self._path
            if cached is not None and (
                cached[0] is path
                or (cached[0].shape == path.shape and np.array_equal(cached[0], path))
            ):
                return cached[1]
            polyline = Polyline.from_points(path)
            self._path = (path, polyline)
            return polyline
        if context.goal is not None:
            goal = np.asarray(context.goal, dtype=float)
            if float(np.hypot(*(goal - x0[:2]))) > 1e-3:
                return Polyline.from_points(np.stack([x0[:2], goal]))
        return Polyline.ray(x0[:2], float(x0[2]))

    def _pack(
        self,
        fn: _PlanFunction,
        x0: FloatArray,
        progress: FloatArray,
        humans: FloatArray,
        context: MPCContext,
    ) -> bool:
        """Write every stage's context into ``fn.ctx``; ``False`` if a value is not finite."""
        ctx = fn.ctx
        polyline = self._polyline(x0, context)
        seg = polyline.stage_segments(progress)
        ctx[:, fn.path_cols[0]] = seg[:, 0] + seg[:, 2] * progress
        ctx[:, fn.path_cols[1]] = seg[:, 1] + seg[:, 3] * progress
        ctx[:, fn.path_cols[2]] = seg[:, 4]
        goal = context.goal if context.goal is not None else polyline.points[-1]
        ctx[:, fn.goal_cols[0]] = goal[0]
        ctx[:, fn.goal_cols[1]] = goal[1]
        count = humans.shape[1]
        slots = fn.human_cols.shape[0]
        if count > slots:  # only past MAX_SLOTS people: keep those closest to the plan
            d = humans - fn.x[:, None, :2]
            closest = np.min(d[..., 0] ** 2 + d[..., 1] ** 2, axis=0)
            humans = humans[:, np.argsort(closest, kind="stable")[:slots]]
            count = slots
        cols = fn.human_cols
        ctx[:, cols[:count, 0]] = humans[:, :count, 0]
        ctx[:, cols[:count, 1]] = humans[:, :count, 1]
        ctx[:, cols[:count, 2]] = 1.0
        ctx[:, cols[count:, 0]] = fn.parked
        ctx[:, cols[count:, 1]] = fn.parked
        ctx[:, cols[count:, 2]] = 0.0
        fx, fy, factive = fn.followed_cols
        if context.followed is not None:
            ctx[:, fx] = context.humans[:, context.followed, 0]
            ctx[:, fy] = context.humans[:, context.followed, 1]
            ctx[:, factive] = 1.0
        else:
            ctx[:, fx] = fn.parked
            ctx[:, fy] = fn.parked
            ctx[:, factive] = 0.0
        return math.isfinite(float(ctx.sum()))
