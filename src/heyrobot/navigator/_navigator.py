"""The :class:`Navigator` facade: a fixed-rate control loop and a reconfiguration worker."""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from types import TracebackType
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from heyrobot._switch import Priority
from heyrobot._validate import is_int, is_number
from heyrobot.control import (
    Blend,
    TickPlanner,
    initial_behavior,
    observation_faults,
    scene_limits,
    task_flag,
)
from heyrobot.costs import Behavior, CostLimits, CostSpec, WeightedCost
from heyrobot.episodes import Episode, QueryRecord, TickRecord
from heyrobot.errors import ConfigError, RobotError
from heyrobot.navigator._calls import human_arrays, initial_time, robot_call
from heyrobot.navigator._config import NavigatorConfig
from heyrobot.navigator._recorder import QueryEvent, Recorder, SceneInfo, TickFrame
from heyrobot.navigator._worker import Pending, ReconfigurationQueue, close_planner
from heyrobot.perception import ConstantVelocityPredictor, HumanPredictor
from heyrobot.robots import Observation, RobotInterface, robot_metadata

if TYPE_CHECKING:
    from heyrobot.assistants import Reconfiguration
    from heyrobot.llm import LLMClient
    from heyrobot.mpc import MPCConfig, MPCContext, Plan, Planner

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
        llm: The language model; ``None`` uses the offline :class:`~heyrobot.assistants.StubClient`.
        mpc: The MPC configuration; by default :class:`~heyrobot.mpc.MPCConfig` with the
            robot's actuator limits when the robot exposes them.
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
        ConfigError: For invalid arguments.
        SolverError: If the initial solver cannot be built.
    """

    def __init__(
        self,
        robot: RobotInterface,
        *,
        llm: LLMClient | None = None,
        mpc: MPCConfig | None = None,
        config: NavigatorConfig | None = None,
        behavior: Behavior | None = None,
        predictor: HumanPredictor | None = None,
        seed: int | None = None,
        prompt_dir: str | None = None,
        recorder: Recorder | None = None,
    ) -> None:
        from heyrobot.assistants import Pipeline, offline_client
        from heyrobot.mpc import MPCConfig, make_planner

        if not isinstance(robot, RobotInterface):
            raise ConfigError(
                f"robot must implement RobotInterface (reset/step/close/dt), got {robot!r}"
            )
        self._config = config if config is not None else NavigatorConfig()
        if not isinstance(self._config, NavigatorConfig):
            raise ConfigError(f"config must be a NavigatorConfig, got {self._config!r}")
        self._metadata = robot_metadata(robot)
        if mpc is None:
            limits = self._metadata.limits
            mpc = MPCConfig() if limits is None else MPCConfig(limits=limits)
        if not isinstance(mpc, MPCConfig):
            raise ConfigError(f"mpc must be an MPCConfig, got {mpc!r}")
        self._mpc_config = mpc
        self._robot = robot
        self._llm: LLMClient = llm if llm is not None else offline_client()
        self._predictor: HumanPredictor = (
            predictor if predictor is not None else ConstantVelocityPredictor()
        )
        self._simulated = self._resolve_clock()
        # Real robots whose step() already waits for the period must not be paced twice.
        self._self_paced = self._metadata.self_paced
        self._cost_limits = CostLimits.from_unicycle(
            mpc.limits, clearance=mpc.robot_radius + mpc.human_radius
        )
        if recorder is not None and not isinstance(recorder, Recorder):
            raise ConfigError(
                "recorder must implement Recorder (start, tick, query, image, close), "
                f"got {recorder!r}"
            )
        self._recorder: Recorder | None = recorder
        self._robot_lock = threading.Lock()
        self._closed = False
        self._stop = threading.Event()

        first = robot_call("reset", robot.reset, seed=seed)
        self._now = initial_time(first)
        self._faults: tuple[str, ...] = ()
        self._reported_faults: set[str] = set()
        self._observe(first)
        self._cost_limits = scene_limits(self._cost_limits, self._obs, self._metadata.extent)
        start_behavior = (
            behavior
            if behavior is not None
            else initial_behavior(self._obs.task, self._cost_limits)
        )
        if not isinstance(start_behavior, Behavior):
            raise ConfigError(f"behavior must be a Behavior, got {start_behavior!r}")
        self._solver: Planner = make_planner(
            mpc, start_behavior.spec, cost_limits=self._cost_limits
        )
        self._behavior = start_behavior
        self._tick = TickPlanner(
            mpc, self._predictor, float(robot.dt), relax_distance=self._config.relax_distance
        )
        self._version = 0
        self._blend: Blend | None = None
        self._ticks: list[TickRecord] = []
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
            build_planner=lambda spec: make_planner(mpc, spec, cost_limits=self._cost_limits),
            config=self._config,
            simulated=self._simulated,
            base=start_behavior,
            clock=lambda: self._now,
            on_event=self._record_query,
            validate_cost=self._validate_cost,
        )
        self._record_scene()
        logger.info(
            "navigator ready (%s clock, solver built in %.0f ms)",
            "simulated" if self._simulated else "wall",
            1e3 * self._solver.build_time_s,
        )

    # ---- properties -----------------------------------------------------------------------
    @property
    def robot(self) -> RobotInterface:
        """The robot being driven."""
        return self._robot

    @property
    def behavior(self) -> Behavior:
        """The behaviour in effect (the target, while weights are still being blended)."""
        return self._behavior

    @property
    def version(self) -> int:
        """Version of the behaviour in effect: 0 at start, +1 per applied query.

        A query (or :meth:`set_behavior`) whose result equals the behaviour in effect is
        applied without a new version.
        """
        return self._version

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
        :attr:`~heyrobot.robots.TaskContext.follow_id` if that person is tracked, else the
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

    def _validate_cost(self, spec: CostSpec) -> None:
        """Worker thread: check a cost as a new solver would (raises CostSpecError)."""
        from heyrobot.costs import compile_cost

        compile_cost(spec, n_humans=self._mpc_config.n_humans, limits=self._cost_limits)

    def _apply_due(self, now: float) -> None:
        """Control thread: swap in every processed query that is due, in order."""
        for pending in self._queue.due(now):
            self._swap(pending, now)

    def _effective(self, now: float) -> WeightedCost:
        """The behaviour the solver uses at ``now``: the target, or a blend towards it."""
        blend = self._blend
        if blend is None:
            return self._behavior
        if blend.finished(now):
            self._blend = None
            return self._behavior
        return blend.at(now)

    def _swap(self, pending: Pending, now: float) -> None:
        result = pending.result
        if result is None:  # pragma: no cover - guarded by the caller
            return
        target = result.behavior
        if pending.unchanged:
            # The request asked for the behaviour already in effect: nothing to swap or blend.
            if pending.solver is not None:  # pragma: no cover - never built for no change
                close_planner(pending.solver)
            self._queue.mark_applied(pending, now, self._version)
            logger.info(
                "t=%.2f s: %r changed nothing (behaviour v%d)", now, result.query, self._version
            )
            return
        if pending.solver is not None:
            pending.solver.copy_warm_start_from(self._solver)
            old, self._solver = self._solver, pending.solver
            close_planner(old)
            self._blend = None
        elif self._config.blend_time_s > 0.0:
            current = self._effective(now)
            self._blend = Blend(
                start=now,
                duration=self._config.blend_time_s,
                weights=dict(current.weights),
                params=dict(current.params),
                target=target,
            )
        else:
            self._blend = None
        self._behavior = target
        self._version += 1
        self._queue.mark_applied(pending, now, self._version)
        logger.info("t=%.2f s: behaviour v%d in effect (%s)", now, self._version, result.summary)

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
        not faults (``docs/architecture.md``, faults).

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
            self._apply_due(now)
            behavior = self._effective(now)
            blending = self._blend is not None
            planned = self._tick.plan(obs, behavior, self._solver, faults=faults, now=now)
            plan, behavior, context = planned.plan, planned.behavior, planned.context
        with self._robot_lock:
            next_obs = robot_call("step", self._robot.step, plan.command)
        humans, radii = human_arrays(obs)
        record = TickRecord(
            index=len(self._ticks),
            time=now,
            state=obs.robot,
            command=plan.command,
            status=plan.status,
            solve_time_s=plan.solve_time_s,
            tick_time_s=time.perf_counter() - tick_start,
            cost=plan.cost,
            behavior_version=self._version,
            blending=blending,
            humans=humans,
            human_radii=radii,
            collision=next_obs.collision,
            plan_states=plan.states,
            human_ids=tuple(h.id if is_int(h.id) else -1 for h in obs.humans),
            faults=planned.faults,
        )
        self._ticks.append(record)
        if self._recorder is not None:
            self._record_tick(record, obs, plan, behavior, context)
        self._observe(next_obs)
        if plan.status != "optimal":
            logger.debug("t=%.2f s: plan %s (%s)", now, plan.status, plan.message)
        if not self._simulated and not self._self_paced:
            self._pace()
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
        is_done = task_flag(self._robot, self._metadata, "done")
        if max_time is None and until is None and is_done is None:
            raise ConfigError("give max_time or until: this robot cannot tell when it is done")
        if max_time is not None and not (math.isfinite(max_time) and max_time >= 0):
            raise ConfigError(f"max_time must be a non-negative number of seconds, got {max_time}")
        end = None if max_time is None else self._now + max_time
        self._stop.clear()
        while not self._stop.is_set():
            if is_done is not None and is_done():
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
        self._ticks = []
        self._next_wall = None
        self._tick.reset()
        self._solver.reset_warm_start()
        self._record_scene()
        self._queue.restart_times(self._now)
        return self._obs

    def stop(self) -> None:
        """Ask a running :meth:`run` (in another thread) to return after its current tick."""
        self._stop.set()

    def episode(self) -> Episode:
        """The records since the last reset as an :class:`Episode`."""
        succeeded = task_flag(self._robot, self._metadata, "success")
        queries = self._queue.records
        return Episode(
            ticks=tuple(self._ticks),
            queries=queries,
            dt=self._robot.dt,
            path=np.array(self._obs.task.path, dtype=float),
            goal=self._obs.task.goal,
            robot_radius=self._mpc_config.robot_radius,
            success=None if succeeded is None else succeeded(),
            walls=np.array(self._obs.obstacles, dtype=float),
        )

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until every query asked so far is processed (ready or failed).

        Returns:
            Whether the worker became idle within ``timeout`` seconds.
        """
        return self._queue.wait_idle(timeout)

    # ---- recorder -------------------------------------------------------------------------
    def _call_recorder(self, method: str, *args: Any) -> None:
        recorder = self._recorder
        if recorder is None:
            return
        try:
            getattr(recorder, method)(*args)
        except Exception:
            self._recorder = None
            logger.warning(
                "the recorder %r failed in %s(); recording is off for the rest of the run",
                recorder,
                method,
                exc_info=True,
            )

    def _record_scene(self) -> None:
        if self._recorder is None:
            return
        obs = self._obs
        scene = SceneInfo(
            walls=np.array(obs.obstacles, dtype=float),
            path=np.array(obs.task.path, dtype=float),
            goal=obs.task.goal,
            robot_radius=self._mpc_config.robot_radius,
            dt=float(self._robot.dt),
            planner=self._mpc_config.planner,
            cost_source=self._behavior.to_source(),
        )
        self._call_recorder("start", scene)

    def _record_query(self, time_s: float, record: QueryRecord, event: QueryEvent) -> None:
        if self._recorder is not None:
            self._call_recorder("query", time_s, record, event)

    def _record_tick(
        self,
        record: TickRecord,
        obs: Observation,
        plan: Plan,
        behavior: WeightedCost,
        context: MPCContext | None,
    ) -> None:
        predictions = np.zeros((0, 0, 2)) if context is None else np.swapaxes(context.humans, 0, 1)
        topology = getattr(self._solver, "last_choice", None) if context is not None else None
        frame = TickFrame(
            record=record,
            observation=obs,
            plan=plan,
            behavior=behavior,
            weights=dict(behavior.weights),
            predictions=predictions,
            topology=topology,
            context=context,
        )
        self._call_recorder("tick", frame)

    # ---- camera ---------------------------------------------------------------------------
    def _camera_png(self) -> bytes:
        from heyrobot.images import encode_png

        with self._robot_lock:
            image = robot_call("capture_image", self._robot.capture_image)
        png = encode_png(image)
        if self._recorder is not None:
            self._call_recorder("image", self._now, png)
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
        close_planner(self._solver)
        self._pipeline.close()
        if self._recorder is not None:
            self._call_recorder("close")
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
            f"Navigator(robot={type(self._robot).__name__}, version={self._version}, "
            f"t={self._now:.2f}s, clock={'simulated' if self._simulated else 'wall'})"
        )


MANUAL_PREFIX = "set by hand: "
"""How the record text of a behaviour set with :meth:`Navigator.set_behavior` starts."""
MAX_LABEL_CHARS = 200
"""Longest label kept in the record of a behaviour set by hand."""
