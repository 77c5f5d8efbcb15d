"""The :class:`Navigator` facade: a fixed-rate control loop and a reconfiguration worker."""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from types import TracebackType
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from heyrobot._switch import Priority
from heyrobot._validate import is_number
from heyrobot.control import (
    ActiveBehavior,
    TickPlan,
    TickPlanner,
    carry_over,
    close_quietly,
    initial_behavior,
    observation_faults,
    scene_limits,
)
from heyrobot.costs import Behavior, CostLimits, CostSpec
from heyrobot.episodes import Episode, QueryRecord, TickRecord
from heyrobot.errors import ConfigError, RobotError
from heyrobot.navigator._calls import SplitStep, initial_time, robot_call, tick_record
from heyrobot.navigator._config import NavigatorConfig
from heyrobot.navigator._recorder import QueryEvent, Recorder, RecorderLink, SceneInfo
from heyrobot.navigator._tasks import TaskSlot
from heyrobot.navigator._worker import Pending, ReconfigurationQueue
from heyrobot.perception import ConstantVelocityPredictor, HumanPredictor
from heyrobot.robots import Observation, RobotInterface, robot_metadata
from heyrobot.task import Task, TaskCheck

if TYPE_CHECKING:
    from heyrobot.assistants import Reconfiguration
    from heyrobot.llm import LLMClient
    from heyrobot.mpc import MPCConfig, Plan, Planner, PlannerFactory

__all__ = ["Navigator"]

_R = TypeVar("_R")

logger = logging.getLogger(__name__)


class Navigator:
    """Drive a robot with an MPC whose cost users change by talking to it.

    Two loops share the navigator. The **control loop** (:meth:`step`, :meth:`run`) observes,
    predicts the people around, builds the safe flight corridor, solves the MPC and sends the
    command, at a fixed rate; it never waits for a language model. The **reconfiguration
    worker** (one background thread) turns each :meth:`ask` into a new behaviour with the
    assistants and, when the cost structure changed, builds the new solver; the result is
    swapped in between two ticks. Queries are processed in order, each on top of the
    previous result; a failure leaves the behaviour untouched.

    With the simulated clock (the default for the simulator), a query asked at robot time
    ``t`` takes effect at the first tick at or after ``t + latency`` (see
    :class:`~heyrobot.navigator.NavigatorConfig`), so runs are deterministic; the simulation
    waits for the worker rather than outrunning it. With the wall clock, the loop is paced
    by wall time and a query takes effect at the first tick after it is ready.

    Args:
        robot: The robot to drive (it is reset here and closed by :meth:`close`).
        task: What the robot is asked to do (a path, a goal, a person to follow); by
            default the task the robot's world comes with
            (:attr:`~heyrobot.robots.RobotMetadata.task`, a simulated scenario's), else
            none (the robot holds its position until :meth:`set_task`).
        check: Tells when the task is over and whether it succeeded (a
            :class:`~heyrobot.task.TaskCheck`, e.g. :class:`~heyrobot.task.ReachedTarget`);
            by default the world's own (:attr:`~heyrobot.robots.RobotMetadata.check`), else
            none (:meth:`run` then needs ``max_time`` or ``until``).
        llm: The language model; ``None`` uses the offline
            :class:`~heyrobot.assistants.StubClient`.
        planner: The planner to drive with: a prototype (any
            :class:`~heyrobot.mpc.Planner`, e.g. ``TopologyPlanner(mpc)``), from which the
            navigator builds its own for its cost (``planner.rebuild(...)``; the one handed
            in is neither solved with nor closed, so one prototype can serve several
            navigators), or a :class:`~heyrobot.mpc.PlannerFactory` (a planner class or a
            ``functools.partial`` of one), built once for the navigator's cost. Later cost
            structures are rebuilt from the planner in effect. ``None``: the single
            :class:`~heyrobot.mpc.MPCSolver`.
        mpc: The MPC configuration; by default the planner's, else
            :class:`~heyrobot.mpc.MPCConfig` with the robot's actuator limits when the robot
            declares them.
        config: How the loops run (clock, latency model, blending).
        behavior: The starting behaviour; by default the task's (path following, goal
            reaching or following a person).
        predictor: Human motion prediction; constant velocity by default.
        seed: Seed for the robot's reset.
        prompt_dir: A directory whose prompt files override the packaged ones.
        recorder: Receives the scene, every tick and every query event (a live view, a
            recording); see :class:`~heyrobot.navigator.Recorder`. A recorder that raises is
            disabled with one warning and never stops the robot.

    Raises:
        ConfigError: For invalid arguments (also an ``mpc`` that differs from the
            planner's configuration).
        SolverError: If the initial planner cannot be built.
    """

    def __init__(
        self,
        robot: RobotInterface,
        *,
        task: Task | None = None,
        check: TaskCheck | None = None,
        llm: LLMClient | None = None,
        planner: Planner | PlannerFactory | None = None,
        mpc: MPCConfig | None = None,
        config: NavigatorConfig | None = None,
        behavior: Behavior | None = None,
        predictor: HumanPredictor | None = None,
        seed: int | None = None,
        prompt_dir: str | None = None,
        recorder: Recorder | None = None,
    ) -> None:
        from heyrobot.assistants import Pipeline, offline_client
        from heyrobot.mpc import MPCConfig, Planner, make_planner

        if not isinstance(robot, RobotInterface):
            raise ConfigError(
                f"robot must implement RobotInterface (reset/step/close/dt), got {robot!r}"
            )
        self._config = config if config is not None else NavigatorConfig()
        if not isinstance(self._config, NavigatorConfig):
            raise ConfigError(f"config must be a NavigatorConfig, got {self._config!r}")
        self._metadata = robot_metadata(robot)
        prototype = planner if isinstance(planner, Planner) else None
        if planner is not None and prototype is None and not callable(planner):
            raise ConfigError(
                "planner must implement heyrobot.mpc.Planner (solve, rebuild, warm_start, "
                "set_warm_start, reset_warm_start, close, config, diagnostics) or be a "
                f"planner class or factory, got {planner!r}"
            )
        if mpc is None and prototype is not None:
            mpc = prototype.config
        if mpc is None:
            limits = self._metadata.limits
            mpc = MPCConfig() if limits is None else MPCConfig(limits=limits)
        if not isinstance(mpc, MPCConfig):
            raise ConfigError(f"mpc must be an MPCConfig, got {mpc!r}")
        if prototype is not None and prototype.config != mpc:
            raise ConfigError(
                "mpc differs from the planner's configuration: give one of them (the "
                "planner's config is used when mpc is omitted)"
            )
        self._tasks = TaskSlot(task, self._metadata)
        if check is not None and not isinstance(check, TaskCheck):
            raise ConfigError(f"check must be a TaskCheck (done, succeeded), got {check!r}")
        self._check: TaskCheck | None = check if check is not None else self._metadata.check
        self._mpc_config = mpc
        self._robot = robot
        self._llm: LLMClient = llm if llm is not None else offline_client()
        self._predictor: HumanPredictor = (
            predictor if predictor is not None else ConstantVelocityPredictor()
        )
        self._simulated = self._resolve_clock()
        # Real robots whose step() already waits for the period must not be paced twice.
        self._self_paced = self._metadata.self_paced
        # Sending and waiting in two calls: the bookkeeping runs between them (SplitStep).
        self._split = robot if self._self_paced and isinstance(robot, SplitStep) else None
        self._cost_limits = CostLimits.from_unicycle(
            mpc.limits, clearance=mpc.robot_radius + mpc.human_radius
        )
        if recorder is not None and not isinstance(recorder, Recorder):
            raise ConfigError(
                "recorder must implement Recorder (start, tick, query, image, close), "
                f"got {recorder!r}"
            )
        self._recorder = RecorderLink(recorder)
        self._robot_lock = threading.Lock()
        self._closed = False
        self._stop = threading.Event()

        first = robot_call("reset", robot.reset, seed=seed)
        self._now = initial_time(first)
        self._faults: tuple[str, ...] = ()
        self._reported_faults: set[str] = set()
        self._observe(first)
        self._cost_limits = scene_limits(
            self._cost_limits, self._obs, self._metadata.extent, self._tasks.task
        )
        start_behavior = (
            behavior
            if behavior is not None
            else initial_behavior(self._tasks.task, self._cost_limits)
        )
        if not isinstance(start_behavior, Behavior):
            raise ConfigError(f"behavior must be a Behavior, got {start_behavior!r}")
        self._active = ActiveBehavior(
            start_behavior,
            make_planner(mpc, start_behavior.spec, cost_limits=self._cost_limits, planner=planner),
            blend_time_s=self._config.blend_time_s,
        )
        self._tick = TickPlanner(
            mpc, self._predictor, float(robot.dt), relax_distance=self._config.relax_distance
        )
        self._ticks: deque[TickRecord] = deque(maxlen=self._config.keep_ticks)
        self._tick_count = 0
        self._next_wall: float | None = None
        self._pipeline = Pipeline(
            self._llm,
            image_source=self._camera_png,
            speculative=self._config.speculative,
            max_retries=self._config.max_retries,
            limits=self._cost_limits,
            n_humans=mpc.n_humans,
            prompt_dir=prompt_dir,
        )
        # The simulated clock waits for the worker anyway; only real time needs priority.
        self._priority = None if self._simulated else Priority()
        self._queue = ReconfigurationQueue(
            priority=self._priority,
            pipeline=self._pipeline,
            build_planner=lambda spec: self._active.planner.rebuild(
                spec, cost_limits=self._cost_limits
            ),
            config=self._config,
            simulated=self._simulated,
            base=start_behavior,
            clock=lambda: self._now,
            on_event=self._record_query,
            validate_cost=self._validate_cost,
        )
        self._record_scene()
        if self._tasks.task.kind == "none":
            logger.info("no task: the robot holds its position until set_task() gives one")
        logger.info(
            "navigator ready (%s clock, solver built in %.0f ms)",
            "simulated" if self._simulated else "wall",
            1e3 * self._active.planner.build_time_s,
        )

    # ---- properties -----------------------------------------------------------------------
    @property
    def robot(self) -> RobotInterface:
        """The robot being driven."""
        return self._robot

    @property
    def behavior(self) -> Behavior:
        """The behaviour in effect (the target, while weights are still being blended)."""
        return self._active.behavior

    @property
    def task(self) -> Task:
        """The task in effect (a :meth:`set_task` not yet picked up by a tick excluded)."""
        return self._tasks.task

    @property
    def planner(self) -> Planner:
        """The planner driving now (replaced when a new cost structure takes effect)."""
        return self._active.planner

    @property
    def version(self) -> int:
        """Version of the behaviour in effect: 0 at start, +1 per applied query.

        A query (or :meth:`set_behavior`) whose result equals the behaviour in effect is
        applied without a new version.
        """
        return self._active.version

    @property
    def history(self) -> tuple[QueryRecord, ...]:
        """Every query asked so far, oldest first, with what became of it."""
        return self._queue.records

    @property
    def observation(self) -> Observation:
        """The latest observation."""
        return self._obs

    @property
    def time(self) -> float:
        """Robot time of the latest observation [s].

        The navigator's own clock: the observation's time while it is finite and does not go
        backwards; otherwise the previous time plus one period (and a fault is reported), so
        ``run(max_time=...)`` and scheduled queries keep working with a faulty clock.
        """
        return self._now

    @property
    def faults(self) -> tuple[str, ...]:
        """Faults of the latest observation (empty when it can be trusted).

        While any fault is present the navigator does not plan: it brakes to a stop (see
        :meth:`step`). Faults come from the backend (:attr:`Observation.faults`, e.g. stale
        people tracking) or from the navigator's own checks (non-finite state, people or
        clock, a non-positive radius, values out of the MPC's range, an implausibly fast
        or wide person near the robot).
        """
        return self._faults

    @property
    def followed_id(self) -> int | None:
        """Track id of the person being followed, or ``None``.

        Chosen once, when a behaviour whose cost follows a person (the ``followed_*``
        symbols, e.g. the ``follow_standoff`` term) takes effect: the task's
        :attr:`~heyrobot.robots.Task.follow_id` if that person is tracked, else the
        person closest to the robot at that moment. It is kept while that id is tracked
        (a later "follow at 2 m" keeps following the same person); if the track is lost,
        the closest person is chosen again.
        """
        followed: int | None = self._tick.followed_id
        return followed

    @property
    def unmet(self) -> str | None:
        """Why the request in effect cannot be fully met here, or ``None``.

        Set while a distance request (a ``d_safe`` parameter: "keep 1.5 m from people")
        cannot be kept: people are closer than it for most of the last 3 s, or the robot,
        held up by people closer than that, has relaxed it to keep moving (it keeps as much
        distance as it can, and returns to the request once there is room again). One line,
        for a chat or a status display.
        """
        return self._tick.unmet

    @property
    def last_plan(self) -> Plan | None:
        """The plan of the latest tick."""
        return self._tick.last_plan

    @property
    def cost_limits(self) -> CostLimits:
        """The bounds every cost is checked with here.

        Derived from the robot's actuator limits (built-in parameter bounds such as
        ``v_ref``), the robot and human radii (``clearance``) and the scene (the workspace a
        cost must be defined on: start, path, goal and walls plus a margin). Use it to check a
        cost before handing it to :meth:`set_behavior`:
        ``compile_cost(spec, n_humans=nav.mpc_config.n_humans, limits=nav.cost_limits)``.
        """
        return self._cost_limits

    @property
    def mpc_config(self) -> MPCConfig:
        """The MPC configuration."""
        return self._mpc_config

    @property
    def simulated_clock(self) -> bool:
        """Whether the loop runs on the simulated clock."""
        return self._simulated

    # ---- queries --------------------------------------------------------------------------
    def ask(self, text: str) -> Future[Reconfiguration]:
        """Ask for a change of behaviour; returns at once.

        The future resolves with the :class:`~heyrobot.assistants.Reconfiguration` as soon as
        the new behaviour is ready (its solver built); the behaviour takes effect at a later
        tick (see the class docs; :attr:`history` tells when). On any failure (whatever the
        model client raised) the future raises :class:`~heyrobot.errors.ReconfigurationError`
        and the behaviour stays. The future's done-callbacks run on the navigator's callback
        thread, never on the worker: a callback may wait for a follow-up query.

        Raises:
            ConfigError: If ``text`` is empty or the navigator is closed.
        """
        self._check_open()
        if not isinstance(text, str) or not text.strip():
            raise ConfigError("the query must be a non-empty string")
        future = self._queue.new_future()
        self._queue.submit(text.strip(), future, self._now)
        return future

    def schedule(self, text: str, *, at: float) -> Future[Reconfiguration]:
        """Ask ``text`` when the robot time reaches ``at`` [s] (deterministic in simulation).

        Raises:
            ConfigError: For an empty query or a time that is not a finite number.
        """
        self._check_open()
        if not isinstance(text, str) or not text.strip():
            raise ConfigError("the query must be a non-empty string")
        if not is_number(at) or not math.isfinite(at):
            raise ConfigError(f"at must be a finite time in seconds, got {at!r}")
        future = self._queue.new_future()
        self._queue.schedule(text.strip(), float(at), future)
        return future

    def set_behavior(
        self,
        behavior: Behavior | CostSpec,
        *,
        at: float | None = None,
        label: str | None = None,
    ) -> Future[Reconfiguration]:
        """Set the behaviour by hand, without a language model; returns at once.

        The change takes the same path as a query (:meth:`ask`; :meth:`schedule` with
        ``at``): it is queued behind the queries asked before it, checked and, when the cost
        structure changed, its solver is built on the worker thread; it takes effect at a
        later tick (weights and parameters blended, a new structure at once) and is recorded
        in :attr:`history` with the route ``"manual"``, no round trips and a record text
        starting ``"set by hand: "``. Later queries build on it. On the simulated clock it
        takes effect at the first tick at or after its time plus the latency model's time
        for no round trips (with the default model: at once, or 0.1 s when the solver is
        rebuilt).

        A behaviour is re-checked with :attr:`cost_limits` (built-in parameter bounds come
        from the robot, values are clamped); a spec gets every rating 5 and its own parameter
        values. A behaviour equal to the one it replaces (same structure, weights, parameter
        values and bounds) is recorded as applied with a summary that says it changed
        nothing, and keeps the :attr:`version`.

        Args:
            behavior: The new behaviour, or a cost spec to drive with.
            at: Robot time [s] at which to set it; ``None`` sets it now.
            label: What the record calls the change (e.g. the file it came from); by default
                the spec's term names.

        Returns:
            A future resolving with the :class:`~heyrobot.assistants.Reconfiguration` when
            the behaviour is ready. A cost that is refused (an unknown symbol, a term not
            defined over the workspace) or whose solver cannot be built makes it raise
            :class:`~heyrobot.errors.ReconfigurationError`, and the record fails; the robot
            keeps its last good behaviour.

        Raises:
            ConfigError: If ``behavior`` is neither a Behavior nor a CostSpec, ``at`` is not
                a finite time, ``label`` is not text, or the navigator is closed.
        """
        self._check_open()
        if not isinstance(behavior, (Behavior, CostSpec)):
            raise ConfigError(
                f"set_behavior takes a Behavior or a CostSpec, got {type(behavior).__name__}"
            )
        if label is not None and (not isinstance(label, str) or not label.strip()):
            raise ConfigError(f"label must be a non-empty string or None, got {label!r}")
        if at is not None and (not is_number(at) or not math.isfinite(at)):
            raise ConfigError(f"at must be a finite time in seconds, got {at!r}")
        spec = behavior.spec if isinstance(behavior, Behavior) else behavior
        name = label if label is not None else "cost " + ", ".join(t.name for t in spec.terms)
        text = f"{MANUAL_PREFIX}{' '.join(name.split())[:MAX_LABEL_CHARS]}"
        future = self._queue.new_future()
        if at is None:
            self._queue.submit(text, future, self._now, manual=behavior)
        else:
            self._queue.schedule(text, float(at), future, manual=behavior)
        return future

    def set_task(self, task: Task) -> None:
        """Give the robot a new task (a goal clicked in RViz, a path from a global planner);
        thread-safe, returns at once.

        The task takes effect at the next tick. When what it asks for changes kind (say from
        holding position to a goal, or from a path to following a person), the task's
        starting behaviour is set too, through the query path (:meth:`set_behavior`,
        recorded in :attr:`history` as ``"set by hand: task: <kind>"``), keeping what the
        user asked that still applies (the ratings of the terms both costs have, the values
        of the parameters both declare: "drive slowly" holds for the new goal); a new goal
        or path of the same kind keeps the behaviour in effect. Costs
        were checked over the workspace the navigator started with: a task far outside it
        is driven to but logged once.

        Raises:
            ConfigError: If ``task`` is not a :class:`~heyrobot.task.Task` or the navigator
                is closed.
        """
        self._check_open()
        previous = self._tasks.offer(task)
        if task.kind != previous.kind:
            start = initial_behavior(task, self._cost_limits)
            self.set_behavior(carry_over(start, self._active.behavior), label=f"task: {task.kind}")

    def hold(self, held: bool = True) -> None:
        """Brake to a stop at the next tick and hold there, no model asked (``False``: drive
        on); thread-safe. The behaviour, the task and the queued queries stay; a held tick
        plans as with no task (its plan says so)."""
        self._tasks.held = bool(held)

    @property
    def held(self) -> bool:
        """Whether :meth:`hold` holds the robot."""
        return self._tasks.held

    def cancel(self) -> tuple[QueryRecord, ...]:
        """Cancel every query still waiting for its answer (status ``"pending"``; thread-safe):
        its record becomes ``"cancelled"``, its future is cancelled, a late answer is dropped
        and the behaviour stays. Returns the records cancelled."""
        return self._queue.cancel_pending("cancelled before its answer came")

    def _validate_cost(self, spec: CostSpec) -> None:
        """Worker thread: check a cost as a new solver would (raises CostSpecError)."""
        from heyrobot.costs import compile_cost

        compile_cost(spec, n_humans=self._mpc_config.n_humans, limits=self._cost_limits)

    def _apply_due(self, now: float) -> None:
        """Control thread: swap in every processed query that is due, in order."""
        for pending in self._queue.due(now):
            self._swap(pending, now)

    def _swap(self, pending: Pending, now: float) -> None:
        result = pending.result
        if result is None:  # pragma: no cover - guarded by the caller
            return
        active = self._active
        if pending.unchanged:
            # The request asked for the behaviour already in effect: nothing to swap or blend.
            if pending.solver is not None:  # pragma: no cover - never built for no change
                close_quietly(pending.solver)
            self._queue.mark_applied(pending, now, active.version)
            logger.info(
                "t=%.2f s: %r changed nothing (behaviour v%d)", now, result.query, active.version
            )
            return
        active.swap(result.behavior, pending.solver, now)
        self._queue.mark_applied(pending, now, active.version)
        logger.info("t=%.2f s: behaviour v%d in effect (%s)", now, active.version, result.summary)

    # ---- control loop ---------------------------------------------------------------------
    def step(self) -> TickRecord:
        """One control tick: apply due reconfigurations, plan, command the robot.

        The observation is checked first. While it carries a fault (the backend's
        :attr:`~heyrobot.robots.Observation.faults`, or a non-finite robot state, person or
        clock, a person with a non-positive radius, or a value the MPC cannot plan with: see
        :func:`~heyrobot.control.observation_faults`) the navigator does not plan with it:
        it sends a braking command (straight stop at maximum deceleration), records the
        faults in the tick and logs each distinct fault once. Planning resumes with the
        first trustworthy observation. People far beyond reach are left out of planning,
        not faults (``docs/architecture.md``, faults). A self-paced robot whose step is two
        calls (``send``, ``next_observation``: Ros2Robot) is sent the command first; the
        tick is recorded while it waits for the next one.

        Raises:
            ConfigError: If the navigator is closed.
            RobotError: If the robot backend failed (for example a lost serial link); any
                other exception a backend raises is wrapped in it.
        """
        self._check_open()
        tick_start = time.perf_counter()
        obs = self._obs
        now = self._now
        faults = self._faults
        # On the wall clock the worker yields the GIL while this part runs (not while the
        # robot's own step waits for the period): a solver build cannot stretch the tick.
        with self._priority.busy() if self._priority is not None else contextlib.nullcontext():
            self._tasks.take(now, self._cost_limits)
            self._apply_due(now)
            behavior = self._active.effective(now)
            blending = self._active.blending
            planned = self._tick.plan(
                obs, behavior, self._active.planner, task=self._tasks.active, faults=faults, now=now
            )
            plan = planned.plan
        split = self._split
        if split is None:
            with self._robot_lock:
                next_obs = robot_call("step", self._robot.step, plan.command)
            record = self._record_tick(tick_start, now, obs, planned, blending, next_obs.collision)
        else:  # the command first, the bookkeeping while the robot waits
            with self._robot_lock:
                robot_call("send", split.send, plan.command)
            record = self._record_tick(tick_start, now, obs, planned, blending, False)
            self._tick.prepare(obs.obstacles)
            with self._robot_lock:
                next_obs = robot_call("next_observation", split.next_observation)
            if next_obs.collision:
                record = self._ticks[-1] = dataclasses.replace(record, collision=True)
        self._observe(next_obs)
        if plan.status != "optimal":
            logger.debug("t=%.2f s: plan %s (%s)", now, plan.status, plan.message)
        if not self._simulated and not self._self_paced:
            self._pace()
        return record

    def _record_tick(
        self, start: float, now: float, obs: Observation, planned: TickPlan, blend: bool, hit: bool
    ) -> TickRecord:
        """Record the tick and send it to the recorder (its command is out)."""
        index, version = self._tick_count, self._active.version
        record = tick_record(index, now, start, obs, planned, version, blend, hit)
        self._ticks.append(record)
        self._tick_count += 1
        plan, behavior, context = planned.plan, planned.behavior, planned.context
        self._recorder.tick(record, obs, plan, behavior, context, self._active.planner)
        return record

    def _observe(self, obs: Observation) -> None:
        """Take a new observation: advance the navigator's clock and check it for faults."""
        if not isinstance(obs, Observation):
            raise RobotError(f"the robot returned {type(obs).__name__} instead of an Observation")
        faults = list(obs.faults)
        t = obs.time
        period = float(self._robot.dt)
        if is_number(t) and math.isfinite(t):
            if t >= self._now - 1e-9:
                now = float(t)
            else:
                faults.append(f"the robot clock went backwards ({t:.3f} s after {self._now:.3f} s)")
                now = self._now + period
        else:
            faults.append(f"the robot clock is not a finite time ({t!r})")
            now = self._now + period
        faults.extend(observation_faults(obs))
        self._obs = obs
        self._now = now
        self._faults = tuple(faults)
        for fault in self._faults:
            if fault not in self._reported_faults and len(self._reported_faults) < 64:
                self._reported_faults.add(fault)
                logger.warning("t=%.2f s: observation fault, braking: %s", now, fault)

    def _pace(self) -> None:
        """Keep the wall-clock period: sleep until the next tick is due."""
        period = self._robot.dt
        now = time.monotonic()
        if self._next_wall is None or now - self._next_wall > period:
            self._next_wall = now + period  # first tick, or we fell behind: restart the grid
        else:
            self._next_wall += period
        delay = self._next_wall - now
        if delay > 0:
            time.sleep(delay)

    def run(
        self,
        *,
        max_time: float | None = None,
        until: Callable[[Observation], bool] | None = None,
        on_tick: Callable[[TickRecord], None] | None = None,
    ) -> Episode:
        """Run the control loop until the task is done, ``until`` holds, or ``max_time``.

        Args:
            max_time: Stop after this much robot time from now [s].
            until: Stop when this returns true for the latest observation.
            on_tick: Called after every tick (progress display, logging).

        Returns:
            The episode so far (all ticks since the last reset).

        Raises:
            ConfigError: If no stopping rule applies (the robot cannot tell when it is done
                and neither ``max_time`` nor ``until`` is given).
        """
        self._check_open()
        check = self._check
        if max_time is None and until is None and check is None:
            raise ConfigError(
                "give max_time or until (or a check): nothing tells when this task is done"
            )
        if max_time is not None and not (math.isfinite(max_time) and max_time >= 0):
            raise ConfigError(f"max_time must be a non-negative number of seconds, got {max_time}")
        end = None if max_time is None else self._now + max_time
        self._stop.clear()
        while not self._stop.is_set():
            if check is not None and check.done(self._obs, self._tasks.task):
                break
            if until is not None and until(self._obs):
                break
            if end is not None and self._now >= end - 1e-9:
                break
            record = self.step()
            if on_tick is not None:
                on_tick(record)
        return self.episode()

    def reset(self, *, seed: int | None = None) -> Observation:
        """Start a new episode on the robot; the behaviour and pending queries are kept.

        Returns:
            The first observation of the new episode.
        """
        self._check_open()
        with self._robot_lock:
            obs = robot_call("reset", self._robot.reset, seed=seed)
        self._now = initial_time(obs)
        self._observe(obs)
        self._ticks.clear()
        self._tick_count = 0
        self._next_wall = None
        self._tick.reset()
        self._active.planner.reset_warm_start()
        self._record_scene()
        self._queue.restart_times(self._now)
        return self._obs

    def stop(self) -> None:
        """Ask a running :meth:`run` (in another thread) to return after its current tick."""
        self._stop.set()

    def episode(self) -> Episode:
        """The records since the last reset as an :class:`Episode`."""
        check = self._check
        queries = self._queue.records
        return Episode(
            ticks=tuple(self._ticks),
            queries=queries,
            dt=self._robot.dt,
            path=np.array(self._tasks.task.path, dtype=float),
            goal=self._tasks.task.goal,
            robot_radius=self._mpc_config.robot_radius,
            success=None if check is None else check.succeeded(self._obs, self._tasks.task),
            walls=np.array(self._obs.obstacles, dtype=float),
        )

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until every query asked so far is processed (ready or failed).

        Returns:
            Whether the worker became idle within ``timeout`` seconds.
        """
        return self._queue.wait_idle(timeout)

    # ---- recorder -------------------------------------------------------------------------
    def _record_scene(self) -> None:
        if not self._recorder.active:
            return
        from heyrobot.mpc import planner_label

        scene = SceneInfo(
            walls=np.array(self._obs.obstacles, dtype=float),
            path=np.array(self._tasks.task.path, dtype=float),
            goal=self._tasks.task.goal,
            robot_radius=self._mpc_config.robot_radius,
            dt=float(self._robot.dt),
            planner=planner_label(self._active.planner),
            cost_source=self._active.behavior.to_source(),
        )
        self._recorder.call("start", scene)

    def _record_query(self, time_s: float, record: QueryRecord, event: QueryEvent) -> None:
        self._recorder.call("query", time_s, record, event)

    # ---- camera ---------------------------------------------------------------------------
    def _camera_png(self) -> bytes:
        from heyrobot.images import encode_png

        with self._robot_lock:
            image = robot_call("capture_image", self._robot.capture_image)
        png = encode_png(image)
        self._recorder.call("image", self._now, png)
        return png

    # ---- lifecycle ------------------------------------------------------------------------
    def _resolve_clock(self) -> bool:
        clock = self._config.clock
        if clock == "auto":
            return self._metadata.clock == "simulated"
        return clock == "simulated"

    def _check_open(self) -> None:
        if self._closed:
            raise ConfigError("the navigator is closed")

    def close(self) -> None:
        """Stop the worker, the assistants and the robot. Safe to call twice.

        Every query not yet in effect ends here: its future is cancelled (or keeps the result
        it already had) and its record's status becomes ``"cancelled"``.
        """
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._queue.close()
        self._active.close()
        self._pipeline.close()
        self._recorder.call("close")
        robot_call("close", self._robot.close)

    def __enter__(self) -> Navigator:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"Navigator(robot={type(self._robot).__name__}, version={self._active.version}, "
            f"t={self._now:.2f}s, clock={'simulated' if self._simulated else 'wall'})"
        )


MANUAL_PREFIX = "set by hand: "
"""How the record text of a behaviour set with :meth:`Navigator.set_behavior` starts."""
MAX_LABEL_CHARS = 200
"""Longest label kept in the record of a behaviour set by hand."""
