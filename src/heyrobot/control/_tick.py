"""One control tick's planning, shared by the :class:`Navigator` and the gym ``MPCPolicy``.

:class:`TickPlanner` turns an observation and the behaviour in effect into a plan: it keeps
the followed person (chosen once, see :func:`followed_person`), relaxes a distance request
the scene cannot meet (:class:`DistanceKeeper`), predicts the people, builds the safe flight
corridor and the :class:`~heyrobot.mpc.MPCContext`, and solves, or brakes without the
solver when the observation is faulty. People too far away to matter are left out of
planning (:func:`~heyrobot.control.relevant_people`) and reported once. Both front ends call
it, so they drive the same way.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.control._faults import FAR_PERSON_M, brake_plan, relevant_people
from heyrobot.costs import Behavior, BlendedCost, CostSpec, WeightedCost
from heyrobot.errors import SolverError
from heyrobot.robots import HumanState, Observation
from heyrobot.task import Task

if TYPE_CHECKING:
    from heyrobot.mpc import MPCConfig, MPCContext, Plan, Planner
    from heyrobot.perception import HumanPredictor

__all__ = [
    "DistanceKeeper",
    "TickPlan",
    "TickPlanner",
    "closest_gap",
    "followed_person",
    "uses_followed",
]

logger = logging.getLogger(__name__)


class DistanceKeeper:
    """Relaxes a distance request (``d_safe``) the scene cannot meet, and says so.

    While the robot is held up (slower than half its reference speed) with someone about as
    close as the distance in effect (within 0.3 m of it), for ``hold_s`` (time held up
    counts up, time free counts it down), the distance in effect is lowered at ``rate``
    metres per second (down to ``floor`` m of free space at the least), so the robot keeps as
    much distance as it can and still makes progress; once it moves freely again it returns
    to the requested distance at the same rate. Whenever the distance in effect is below the
    request, or people were closer than it (by more than 0.1 m) for most of the last
    ``window_s``, the request is reported as not fully met.
    """

    def __init__(
        self,
        period: float,
        robot_radius: float,
        *,
        hold_s: float = 2.0,
        rate: float = 0.15,
        floor: float = 0.5,
        window_s: float = 3.0,
        relax: bool = True,
    ) -> None:
        self._relax = relax
        self._period = period
        self._robot_radius = robot_radius
        self._hold_s = hold_s
        self._rate = rate
        self._floor = floor
        self._window = max(1, int(round(window_s / period)))
        self._requested: float | None = None
        self._effective = math.inf
        self._held = 0.0
        self._free = 0.0
        self._short: list[float] = []
        self._cache: tuple[WeightedCost, float, WeightedCost] | None = None
        self.unmet: str | None = None

    def reset(self) -> None:
        self._requested = None
        self._effective = math.inf
        self._held = self._free = 0.0
        self._short = []
        self._cache = None
        self.unmet = None

    def apply(self, obs: Observation, behavior: WeightedCost) -> WeightedCost:
        """The behaviour to plan with: ``behavior``, with ``d_safe`` relaxed if need be."""
        requested = behavior.params.get("d_safe")
        if requested is None or not math.isfinite(requested) or requested <= 0.0:
            if self._requested is not None:
                self.reset()
            return behavior
        if requested != self._requested:
            self._requested = float(requested)
            self._effective = float(requested)
            self._held = self._free = 0.0
            self._short = []
        gap = closest_gap(obs) - self._robot_radius
        v_ref = behavior.params.get("v_ref", 1.0)
        slow = abs(obs.robot.v) < 0.5 * max(float(v_ref), 0.2)
        step = self._period
        # Held up: slow, with someone about as close as the distance in effect (the request
        # is what holds the robot back). A tick of respite does not undo the waiting.
        if math.isfinite(gap) and gap < self._effective + _NEAR_M and slow:
            self._held += step
            self._free = 0.0
        else:
            self._free += step
            self._held = max(0.0, self._held - step)
        floor = min(self._floor, self._requested)
        if self._relax and self._held >= self._hold_s:
            self._effective = max(floor, self._effective - self._rate * step)
        elif self._free >= self._hold_s:
            self._effective = min(self._requested, self._effective + self._rate * step)
        self._short.append(gap if math.isfinite(gap) else math.inf)
        del self._short[: -self._window]
        short = sum(g < self._requested - 0.1 for g in self._short) > len(self._short) / 2
        relaxed = self._effective < self._requested - 1e-6
        if relaxed or short:
            kept = self._effective if relaxed else min(self._short)
            self.unmet = (
                f"cannot keep {self._requested:.1f} m from people here (too narrow or too "
                f"crowded): keeping about {max(kept, 0.0):.2f} m and still moving on"
            )
        else:
            self.unmet = None
        if not relaxed:
            return behavior
        value = round(self._effective, 2)
        cached = self._cache
        if cached is not None and cached[0] is behavior and cached[1] == value:
            return cached[2]
        if isinstance(behavior, BlendedCost):
            target = behavior.target
        elif isinstance(behavior, Behavior):
            target = behavior
        else:  # another kind of cost: planned as given
            return behavior
        relaxed_behavior = BlendedCost.of(
            target, weights=behavior.weights, params={**behavior.params, "d_safe": value}
        )
        self._cache = (behavior, value, relaxed_behavior)
        return relaxed_behavior


def uses_followed(behavior: WeightedCost) -> bool:
    """Whether a behaviour's cost refers to the followed person (the ``followed_*`` symbols,
    e.g. the ``follow_standoff`` term)."""
    return "followed_" in behavior.spec.to_source()


def followed_person(
    obs: Observation, current: Any, task: Task | None = None
) -> tuple[int | None, Any]:
    """Who to follow in ``obs``: ``(index in obs.humans, track id)``, ``(None, None)`` if
    nobody can be.

    The person followed so far (``current``, a track id) while tracked; else the task's
    :attr:`~heyrobot.task.Task.follow_id` if tracked; else the person closest to the
    robot now. The navigator (and the gym policy) call this every tick with the id it
    returned, so the person is chosen once and kept.
    """
    ids = [h.id for h in obs.humans]
    if current is not None and current in ids:
        return ids.index(current), current
    if not obs.humans:
        return None, None
    wanted = None if task is None else task.follow_id
    if wanted is not None and wanted in ids:
        return ids.index(wanted), wanted
    best: tuple[float, int] | None = None
    for i, h in enumerate(obs.humans):
        try:
            gap = math.hypot(h.x - obs.robot.x, h.y - obs.robot.y) - h.radius
        except (TypeError, AttributeError):
            continue
        if math.isfinite(gap) and (best is None or gap < best[0]):
            best = (gap, i)
    if best is None:
        return None, None
    return best[1], ids[best[1]]


NO_TASK = "no task: holding position"
"""Why a tick brakes when its task asks for nothing (no path, goal or person to follow)."""

_NEAR_M = 0.3
"""Someone within the distance in effect plus this [m] counts as holding the robot up."""


def closest_gap(obs: Observation) -> float:
    """Distance from the robot's centre to the closest observed person's disc [m] (inf if
    nobody)."""
    best = math.inf
    for h in obs.humans:
        try:
            gap = math.hypot(h.x - obs.robot.x, h.y - obs.robot.y) - h.radius
        except (TypeError, AttributeError):
            continue
        if math.isfinite(gap):
            best = min(best, gap)
    return best


@dataclass(frozen=True, kw_only=True)
class TickPlan:
    """What one tick planned."""

    plan: Plan
    """The plan (the solver's, or a brake on a faulty observation)."""
    behavior: WeightedCost
    """The behaviour planned with (the one in effect, with a distance request relaxed)."""
    context: MPCContext | None
    """The MPC context built for the tick (``None`` when braking on a fault)."""
    followed: int | None
    """Index in ``obs.humans`` of the followed person, or ``None``."""
    faults: tuple[str, ...] = ()
    """Why the tick braked instead of planning: the faults handed in, or what made the
    observation impossible to plan with (empty when it planned)."""
    left_out: tuple[HumanState, ...] = ()
    """People left out of planning, farther than
    :data:`~heyrobot.control.FAR_PERSON_M` from the robot."""


class TickPlanner:
    """Plans one control tick from an observation; holds what carries over between ticks.

    Carried over: the previous plan (it seeds the next corridor), the followed person's
    id and the distance keeper's state. Call :meth:`reset` at a new episode.

    Args:
        mpc: The MPC configuration (horizon, time step, corridor settings).
        predictor: Predicts the people over the horizon.
        period: The control period [s] (the distance keeper's clock).
        relax_distance: Whether the distance keeper may relax a request the scene cannot
            meet (it reports it either way).
    """

    def __init__(
        self,
        mpc: MPCConfig,
        predictor: HumanPredictor,
        period: float,
        *,
        relax_distance: bool = True,
    ) -> None:
        self._mpc = mpc
        self._predictor = predictor
        self._keeper = DistanceKeeper(float(period), mpc.robot_radius, relax=relax_distance)
        self._followed_id: Any = None
        self._follows: dict[str, bool] = {}
        self._follows_last: tuple[CostSpec, bool] | None = None  # the latest spec asked about
        self._last_plan: Plan | None = None
        # The plan the next corridor is seeded with: the latest planned one, never a brake
        # on a fault (rolled out from a state that could not be trusted).
        self._seed: Plan | None = None
        self._reported: set[str] = set()
        self._planner_failure: str | None = None
        # The corridor of stages 1..N worked out ahead (prepare): the seed plan it was
        # computed from, the obstacles, the rows.
        self._prepared: tuple[Plan, FloatArray, FloatArray] | None = None

    @property
    def followed_id(self) -> Any:
        """Track id of the person being followed, or ``None``."""
        return self._followed_id

    @property
    def unmet(self) -> str | None:
        """Why the distance request in effect cannot be fully met here, or ``None``."""
        return self._keeper.unmet

    @property
    def last_plan(self) -> Plan | None:
        """The plan of the latest tick."""
        return self._last_plan

    def reset(self) -> None:
        """Forget the previous plan, the followed person and the keeper's state."""
        self._last_plan = None
        self._seed = None
        self._prepared = None
        self._followed_id = None
        self._keeper.reset()
        self._reported.clear()

    def plan(
        self,
        obs: Observation,
        behavior: WeightedCost,
        planner: Planner,
        *,
        task: Task,
        faults: tuple[str, ...] = (),
        now: float | None = None,
    ) -> TickPlan:
        """Plan the tick: brake on ``faults``, else solve ``behavior`` from ``obs``.

        People farther than :data:`~heyrobot.control.FAR_PERSON_M` are left out of planning
        (each track logged once). Should the observation still hold something the MPC
        refuses (a custom predictor's prediction beyond ``MAX_COORDINATE``, say), the tick
        brakes with that as its fault: an observation never makes this raise.

        A task with nothing to do (no path, goal or person to follow: ``task.kind`` is
        ``"none"``) brakes to a stop too, without a fault: the robot holds its position until
        it is given a task.

        Args:
            obs: The latest observation.
            behavior: The behaviour in effect.
            planner: The planner to solve with.
            task: The task in effect (its path, goal and person to follow).
            faults: Why the observation cannot be trusted (braking without the solver).
            now: The tick's time for log lines (default ``obs.time``).
        """
        when = obs.time if now is None else now
        if faults or task.kind == "none":
            reasons = faults or (NO_TASK,)
            return self._brake(obs, behavior, reasons, when, task, fault=bool(faults))
        seen, left_out = relevant_people(obs)
        if left_out:
            self._report_left_out(left_out, when)
        planned = self._keeper.apply(seen, behavior)
        followed = self._update_followed(seen, planned, when, task)
        try:
            context = self.context(seen, task, followed)
        except SolverError as exc:
            fault = f"the observation cannot be planned with: {exc}"
            if len(self._reported) < 64 and fault not in self._reported:
                self._reported.add(fault)
                logger.warning("t=%.2f s: %s; braking", when, fault)
            return self._brake(obs, behavior, (fault,), when, task, left_out=left_out)
        try:
            plan = planner.solve(seen.robot, context, planned)
        except Exception as exc:  # a planner that breaks the protocol must not stop the robot
            reason = f"the planner raised {type(exc).__name__}: {exc}"
            if reason != self._planner_failure:
                self._planner_failure = reason
                logger.warning("t=%.2f s: %s; braking", when, reason, exc_info=True)
            plan = brake_plan(self._mpc, obs, (reason,), fault=False)
        self._last_plan = self._seed = plan
        if followed is not None and left_out:
            chosen = seen.humans[followed]
            followed = next(i for i, h in enumerate(obs.humans) if h is chosen)
        return TickPlan(
            plan=plan, behavior=planned, context=context, followed=followed, left_out=left_out
        )

    def _brake(
        self,
        obs: Observation,
        behavior: WeightedCost,
        reasons: tuple[str, ...],
        when: float,
        task: Task,
        *,
        fault: bool = True,
        left_out: tuple[HumanState, ...] = (),
    ) -> TickPlan:
        followed = self._update_followed(obs, behavior, when, task)
        plan = brake_plan(self._mpc, obs, reasons, fault=fault)
        self._last_plan = plan
        if fault:
            self._seed = None  # rolled out from a state that could not be trusted
        return TickPlan(
            plan=plan,
            behavior=behavior,
            context=None,
            followed=followed,
            faults=reasons if fault else (),
            left_out=left_out,
        )

    def _report_left_out(self, people: tuple[HumanState, ...], when: float) -> None:
        """Log each person left out once (per track id, at most 64 lines per episode)."""
        for h in people:
            key = f"far person {h.id!r:.40}"  # ids may be anything a backend sends
            if key in self._reported or len(self._reported) >= 64:
                continue
            self._reported.add(key)
            logger.warning(
                "t=%.2f s: tracked person %s left out of planning: (%.3g, %.3g), farther "
                "than %g m from the robot",
                when,
                h.id,
                h.x,
                h.y,
                FAR_PERSON_M,
            )

    def context(self, obs: Observation, task: Task, followed: int | None = None) -> MPCContext:
        """The MPC context of ``obs`` and ``task``: predictions, radii, corridor, path,
        goal, followed."""
        from heyrobot.mpc import MPCContext

        cfg = self._mpc
        humans = obs.humans
        predictions = self._predictor.predict(humans, cfg.horizon, cfg.dt)
        radii = np.array([h.radius for h in humans], dtype=float) if humans else None
        halfspaces = self._corridor(obs) if len(obs.obstacles) else None
        path = task.path if len(task.path) >= 2 else None
        return MPCContext(
            humans=predictions,
            human_radii=radii,
            halfspaces=halfspaces,
            path=path,
            goal=task.goal,
            followed=followed,
        )

    def prepare(self, obstacles: FloatArray) -> None:
        """Work out ahead what the next tick's corridor is: the polygons of stages 1 to N,
        seeded by the latest plan (which the next observation does not change), around
        ``obstacles``. Call it between two ticks, once the command is out; the next
        :meth:`context` then computes no polygon when its obstacles are these. The corridor
        is the same either way."""
        self._prepared = None
        plan = self._seed
        shifted = self._shifted_plan(plan)
        if plan is None or shifted is None or not len(obstacles):
            return
        rows = self._polygons(shifted[1:], obstacles)
        self._prepared = (plan, np.array(obstacles, dtype=float), rows)

    def _corridor(self, obs: Observation) -> FloatArray:
        """The safe flight corridor of the tick: one polygon per stage around the seeds
        (:meth:`_corridor_seeds`), each computed on its own (so stages 1 to N may come from
        :meth:`prepare`, and equal seeds give one polygon repeated).

        Stage 0 repeats stage 1's polygon. No constraint reads stage 0 (the state there is the
        measured one, which no plan can change; the problem's rows start at stage 1), so a
        polygon around the measured position would only be drawn: the views draw the free
        space the plan's first step must stay in, and the tick computes nothing for them
        after the observation arrives."""
        prepared, self._prepared = self._prepared, None
        obstacles = obs.obstacles
        if (
            prepared is not None
            and prepared[0] is self._seed
            and prepared[1].shape == obstacles.shape
            and np.array_equal(prepared[1], obstacles)
        ):
            ahead = prepared[2]
        else:
            ahead = self._polygons(self._corridor_seeds(obs)[1:], obstacles)
        return np.concatenate([ahead[:1], ahead])

    def _polygons(self, seeds: FloatArray, obstacles: FloatArray) -> FloatArray:
        """One corridor polygon per seed around ``obstacles`` (equal seeds: one, repeated)."""
        from heyrobot.mpc import safe_flight_corridor

        cfg = self._mpc
        same = bool(np.all(seeds == seeds[0]))
        rows = safe_flight_corridor(
            seeds[:1] if same else seeds,
            segments=obstacles,
            n_halfspaces=cfg.n_halfspaces,
            clearance=cfg.wall_clearance,
        )
        return np.repeat(rows, len(seeds), axis=0) if same else rows

    def _shifted_plan(self, plan: Plan | None) -> FloatArray | None:
        """The plan's positions shifted by one stage (the last one repeated), or ``None``
        when it cannot seed a corridor."""
        n = self._mpc.horizon
        if plan is None or plan.states.shape[0] != n + 1 or not np.all(np.isfinite(plan.states)):
            return None
        points = np.asarray(plan.states[:, :2], dtype=float)
        return np.vstack([points[1:], points[-1:]])

    def _corridor_seeds(self, obs: Observation) -> FloatArray:
        """Seed points of the corridor: the previous plan shifted by one stage (the robot's
        position at stage 0), or the robot's position at every stage without one."""
        here = np.array([obs.robot.x, obs.robot.y], dtype=float)
        seeds = self._shifted_plan(self._seed)
        if seeds is None:
            return np.tile(here, (self._mpc.horizon + 1, 1))
        seeds[0] = here
        return seeds

    def _uses_followed(self, behavior: WeightedCost) -> bool:
        spec = behavior.spec
        last = self._follows_last
        if last is not None and last[0] is spec:
            return last[1]
        key = spec.structure_key()
        known = self._follows.get(key)
        if known is None:
            known = uses_followed(behavior)
            if len(self._follows) > 64:
                self._follows.clear()
            self._follows[key] = known
        self._follows_last = (spec, known)
        return known

    def _update_followed(
        self, obs: Observation, behavior: WeightedCost, now: float, task: Task
    ) -> int | None:
        """The index in ``obs.humans`` of the followed person (choosing one if needed)."""
        if not self._uses_followed(behavior):
            self._followed_id = None
            return None
        lost = self._followed_id
        index, self._followed_id = followed_person(obs, lost, task)
        if self._followed_id != lost and self._followed_id is not None:
            if lost is None:
                logger.info("t=%.2f s: following person %s", now, self._followed_id)
            else:
                logger.info(
                    "t=%.2f s: lost person %s; following person %s (the closest) instead",
                    now,
                    lost,
                    self._followed_id,
                )
        return index
