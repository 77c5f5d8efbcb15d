"""Fan-out of simulated episodes over any :class:`concurrent.futures.Executor`.

An experiment is a list of :class:`EpisodeJob` (small, frozen, picklable descriptions: the
scenario, its options, the seed, the query and the time limit). :func:`run_episode` turns one
job into an :class:`EpisodeResult` of plain data (a metrics dictionary and, on request, the
trajectories as arrays), so a job gives the same result whatever runs it: the calling process
(:class:`SerialExecutor`), a local process pool, or a Dask cluster (:func:`open_executor`).
Every result carries its job, seed included, so any row can be rerun alone.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any, Literal, TypeVar, cast

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot._validate import is_int
from heyrobot.errors import ConfigError, HeyRobotError, MissingExtraError
from heyrobot.llm_spec import mask_spec
from heyrobot.metrics import EpisodeMetrics
from heyrobot.mpc import MPCConfig, PlannerFactory, planner_label

if TYPE_CHECKING:
    from heyrobot.costs import Behavior
    from heyrobot.llm import LLMClient
    from heyrobot.robots.sim import Scene
    from heyrobot.task import Task

__all__ = [
    "PROTOCOLS",
    "EpisodeJob",
    "EpisodeResult",
    "PaperAnswer",
    "Progress",
    "QueryProtocol",
    "SerialExecutor",
    "dask_client",
    "fan_out",
    "open_executor",
    "paper_answer",
    "run_episode",
]

logger = logging.getLogger(__name__)

OptionValue = int | float | str | bool
J = TypeVar("J")
R = TypeVar("R")

QueryProtocol = Literal["paper", "incremental"]
"""How an episode's query is processed.

- ``"paper"``: as the authors did, the cost of the run is generated from scratch for its
  query: the query goes straight to cost generation (then weight retrieval), before the
  robot sets off.
- ``"incremental"``: the query is asked to the running navigator, whose capability
  assistant decides whether the current cost is updated or a new one is generated.
"""

PROTOCOLS: tuple[str, ...] = ("paper", "incremental")
"""The protocol names."""


@dataclass(frozen=True, kw_only=True)
class PaperAnswer:
    """The assistants' answer to a request under the paper's protocol (a cost generated from
    scratch, then weight retrieval), computed once and handed to several runs
    (:attr:`EpisodeJob.answer`), as the authors' runs of one launch share one answer."""

    behavior: Behavior
    """The behaviour the runs start with (the task's default if the request failed)."""
    route: str | None
    """The route the request took (``None`` if it failed)."""
    summary: str | None
    """What the request changed, in words."""
    error: str | None
    """Why the request failed, if it did."""


@dataclass(frozen=True, kw_only=True)
class EpisodeJob:
    """One simulated episode to run: everything needed to reproduce it, and nothing more."""

    label: str
    """Row label the episode belongs to (e.g. ``"a"`` or ``"follow_human"``)."""
    scenario: str = "corridor"
    """Registered scenario name (see :func:`heyrobot.scenarios.names`)."""
    seed: int = 0
    """Seed of the scenario and of the robot's reset."""
    query: str | None = None
    """The user's request, or ``None`` to keep the task's default behaviour."""
    query_at: float = 0.0
    """Robot time at which the query is asked [s]."""
    latency_s: float = 0.0
    """Modelled time from asking the query to its taking effect [s]. With the default 0 an
    instruction asked at t = 0 is in effect from the first tick, as in the paper's runs, where
    the instruction was given before the robot set off."""
    options: tuple[tuple[str, OptionValue], ...] = ()
    """Scenario options as ``(name, value)`` pairs, e.g. ``(("humans", 10),)``."""
    max_time: float = 60.0
    """Robot-time limit of the episode [s] (the episode also ends when the task is done)."""
    llm: str = "stub"
    """Language-model spec for :func:`heyrobot.llm_spec.from_spec`."""
    trajectory: bool = False
    """Also return the robot's states and the people's positions per tick."""
    mpc: MPCConfig | None = None
    """The planning problem; ``None`` is the navigator's default (:class:`~heyrobot.mpc.MPCConfig`
    with the robot's limits). See :func:`~heyrobot.experiments.paper_mpc_config`."""
    planner: PlannerFactory | None = None
    """How the planner is built for ``mpc`` (a planner class or a ``functools.partial`` of
    one, sent to the worker that runs the episode); ``None``: the single
    :class:`~heyrobot.mpc.MPCSolver`. See :func:`~heyrobot.experiments.paper_planner`."""
    protocol: QueryProtocol = "incremental"
    """How the query is processed (see :data:`QueryProtocol`)."""
    templates: Literal["full", "paper"] = "full"
    """Templates offered to cost generation (``"paper"``: only the paper's base terms;
    needs ``protocol="paper"``, where the episode builds the assistants itself)."""
    answer: PaperAnswer | None = None
    """With the paper's protocol: the answer to :attr:`query` to start with, shared with
    other runs (see :func:`paper_answer`); ``None``: the run asks the assistants itself."""

    def __post_init__(self) -> None:
        if not isinstance(self.label, str) or not self.label:
            raise ConfigError("an episode job needs a non-empty label")
        if not is_int(self.seed) or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not (isinstance(self.max_time, (int, float)) and 0 < self.max_time < math.inf):
            raise ConfigError(f"max_time must be a positive number of seconds, got {self.max_time}")
        if not (isinstance(self.query_at, (int, float)) and 0 <= self.query_at < math.inf):
            raise ConfigError(f"query_at must be a time >= 0, got {self.query_at!r}")
        if not (isinstance(self.latency_s, (int, float)) and 0 <= self.latency_s < math.inf):
            raise ConfigError(f"latency_s must be a time >= 0, got {self.latency_s!r}")
        if self.query is not None and not self.query.strip():
            raise ConfigError("query must be None or a non-empty request")
        if self.mpc is not None and not isinstance(self.mpc, MPCConfig):
            raise ConfigError(f"mpc must be an MPCConfig or None, got {self.mpc!r}")
        if self.planner is not None and not callable(self.planner):
            raise ConfigError(
                f"planner must be a planner class or a partial of one, got {self.planner!r}"
            )
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"protocol must be 'paper' or 'incremental', got {self.protocol!r}")
        if self.templates not in ("full", "paper"):
            raise ConfigError(f"templates must be 'full' or 'paper', got {self.templates!r}")
        if (
            self.protocol == "paper"
            and self.query is not None
            and (self.query_at != 0.0 or self.latency_s != 0.0)
        ):
            raise ConfigError(
                "the paper protocol gives the query before the robot sets off: query_at and "
                "latency_s must be 0"
            )
        if self.templates == "paper" and self.protocol != "paper":
            raise ConfigError(
                "templates='paper' needs protocol='paper' (the running navigator's assistants "
                "offer the full template library)"
            )
        if self.answer is not None and (self.protocol != "paper" or self.query is None):
            raise ConfigError("a shared answer needs protocol='paper' and a query")

    @property
    def planner_name(self) -> str:
        """The planner's short name (``"single"``, ``"tmpc"``, ...)."""
        return "single" if self.planner is None else planner_label(self.planner)

    def with_trajectory(self) -> EpisodeJob:
        """A copy that also returns the trajectories."""
        return dataclasses.replace(self, trajectory=True)


@dataclass(frozen=True, kw_only=True)
class EpisodeResult:
    """What one episode gave, as plain data (picklable, JSON-friendly through :meth:`row`)."""

    job: EpisodeJob
    """The job that produced it (rerun it with :func:`run_episode`)."""
    metrics: dict[str, float]
    """The episode's :class:`~heyrobot.metrics.EpisodeMetrics` as a dictionary."""
    success: bool
    """Whether the task was reached."""
    ticks: int
    """Number of control ticks."""
    plan_status: dict[str, int]
    """How many ticks ended with each plan status."""
    route: str | None
    """Route the query took (``None`` without a query, or when it failed)."""
    applied_at: float | None
    """Robot time at which the query took effect [s]."""
    query_error: str | None
    """Why the query failed, if it did."""
    summary: str | None
    """What the query changed, in words."""
    wall_s: float = field(default=0.0, compare=False)
    """Wall time of the episode [s] (machine-dependent, not part of equality)."""
    states: FloatArray | None = field(default=None, compare=False, repr=False)
    """Robot states ``(T, 4)`` when the job asked for trajectories."""
    humans: FloatArray | None = field(default=None, compare=False, repr=False)
    """People's positions ``(T, n, 2)`` (NaN where absent) when asked for trajectories."""
    path: FloatArray | None = field(default=None, compare=False, repr=False)
    """The reference path ``(P, 2)`` when asked for trajectories."""
    walls: FloatArray | None = field(default=None, compare=False, repr=False)
    """The scene's wall segments ``(M, 2, 2)`` when asked for trajectories."""
    solve_ms: dict[str, float] = field(default_factory=dict, compare=False)
    """Wall time of the planner per tick [ms]: ``mean``, ``p95`` and ``max``
    (machine-dependent, not part of equality)."""

    def episode_metrics(self) -> EpisodeMetrics:
        """The metrics as an :class:`~heyrobot.metrics.EpisodeMetrics`."""
        values: dict[str, Any] = {
            key: (int(v) if key == "collisions" else bool(v) if key == "success" else float(v))
            for key, v in self.metrics.items()
        }
        return EpisodeMetrics(**values)

    def same_as(self, other: EpisodeResult) -> bool:
        """Whether two results are equal, trajectories included (wall time excluded)."""
        if self != other:
            return False
        for mine, theirs in (
            (self.states, other.states),
            (self.humans, other.humans),
            (self.path, other.path),
            (self.walls, other.walls),
        ):
            if (mine is None) != (theirs is None):
                return False
            if (
                mine is not None
                and theirs is not None
                and not np.array_equal(mine, theirs, equal_nan=True)
            ):
                return False
        return True

    def row(self) -> dict[str, Any]:
        """A flat, JSON-friendly row: the job's identity, the query's fate and the metrics."""
        metrics = {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in self.metrics.items()
        }
        return {
            "label": self.job.label,
            "scenario": self.job.scenario,
            "seed": self.job.seed,
            "query": self.job.query,
            "query_at": self.job.query_at,
            "latency_s": self.job.latency_s,
            "max_time": self.job.max_time,
            "llm": mask_spec(self.job.llm),
            "planner": self.job.planner_name,
            "horizon": None if self.job.mpc is None else self.job.mpc.horizon,
            "protocol": self.job.protocol,
            "templates": self.job.templates,
            "answer": "shared" if self.job.answer is not None else "own",
            "options": dict(self.job.options),
            "success": self.success,
            "ticks": self.ticks,
            "route": self.route,
            "applied_at": self.applied_at,
            "query_error": self.query_error,
            **metrics,
            "wall_s": round(self.wall_s, 3),
            **{f"solve_ms_{k}": round(v, 2) for k, v in self.solve_ms.items()},
        }


def seed_range(runs: int, first_seed: int) -> tuple[int, ...]:
    """The seeds ``first_seed, ..., first_seed + runs - 1`` of a sweep, checked.

    Raises:
        ConfigError: If ``runs`` is not a positive integer or ``first_seed`` is negative.
    """
    if not is_int(runs) or runs < 1:
        raise ConfigError(f"runs must be a positive integer, got {runs!r}")
    if not is_int(first_seed) or first_seed < 0:
        raise ConfigError(f"first_seed must be a non-negative integer, got {first_seed!r}")
    return tuple(range(first_seed, first_seed + runs))


def _start_behavior(task: Task, mpc: MPCConfig) -> Behavior:
    """The task's default behaviour, as the navigator starts (path, goal or following)."""
    from heyrobot.costs import Behavior, CostLimits, reference_spec

    limits = CostLimits.from_unicycle(mpc.limits, clearance=mpc.robot_radius + mpc.human_radius)
    if task.follow_id is not None:
        return Behavior.from_spec(reference_spec("hf", limits=limits), limits=limits)
    if len(task.path) < 2 and task.goal is not None:
        return Behavior.default("goal", limits=limits)
    return Behavior.default("path", limits=limits)


def _answer(
    query: str, templates: Literal["full", "paper"], scene: Scene, mpc: MPCConfig, llm: LLMClient
) -> PaperAnswer:
    """The paper protocol's answer to ``query``: cost generation from scratch, then weight
    retrieval, from the task's default behaviour."""
    from heyrobot.assistants import Pipeline
    from heyrobot.costs import CostLimits

    start = _start_behavior(scene.task, mpc)
    extent = np.concatenate([scene.all_segments.reshape(-1, 2), scene.task.path, [scene.start[:2]]])
    # New costs are validated over the whole scene (walls, path, start) + 5 m.
    limits = CostLimits.from_unicycle(
        mpc.limits, clearance=mpc.robot_radius + mpc.human_radius
    ).with_workspace_around(extent, margin=5.0)
    pipeline = Pipeline(
        llm, limits=limits, n_humans=mpc.n_humans, templates=templates, speculative=False
    )
    try:
        with pipeline:
            rec = pipeline.process(query, start, route="new_cost")
    except HeyRobotError as exc:
        return PaperAnswer(behavior=start, route=None, summary=None, error=str(exc))
    return PaperAnswer(behavior=rec.behavior, route=rec.route, summary=rec.summary, error=None)


def paper_answer(job: EpisodeJob) -> PaperAnswer:
    """The answer to a job's request under the paper's protocol, without running it: hand it
    to other jobs (``dataclasses.replace(other, answer=...)``) so they share it.

    Raises:
        ConfigError: If the job has no query or another protocol.
        ScenarioError: For an unknown scenario or option.
    """
    from heyrobot import scenarios
    from heyrobot.llm_spec import from_spec

    if job.protocol != "paper" or job.query is None:
        raise ConfigError("paper_answer needs a job with protocol='paper' and a query")
    robot = scenarios.make(job.scenario, seed=job.seed, **dict(job.options))
    try:
        mpc = job.mpc if job.mpc is not None else MPCConfig(limits=robot.config.limits)
        return _answer(job.query, job.templates, robot.scene, mpc, from_spec(job.llm))
    finally:
        robot.close()


def run_episode(job: EpisodeJob) -> EpisodeResult:
    """Run one episode on the simulated clock (deterministic) and return plain data.

    A top-level function of a picklable argument, so any executor can run it. With the
    ``"paper"`` protocol the query's cost is generated from scratch (cost generation, then
    weight retrieval) before the robot sets off, and the run starts with it (or with the
    job's shared :attr:`~EpisodeJob.answer`); with ``"incremental"`` the query is asked to
    the running navigator.

    Raises:
        ScenarioError: For an unknown scenario or option.
        ConfigError: If the episode is too short for metrics.
    """
    from heyrobot import scenarios
    from heyrobot.llm_spec import from_spec
    from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig

    started = time.perf_counter()
    robot = scenarios.make(job.scenario, seed=job.seed, **dict(job.options))
    mpc = job.mpc if job.mpc is not None else MPCConfig(limits=robot.config.limits)
    llm = from_spec(job.llm)
    before_start = job.query_at == 0.0 and job.latency_s == 0.0
    config = NavigatorConfig(
        clock="simulated",
        latency=FixedLatency(seconds=job.latency_s),
        # An instruction given before the robot sets off is not blended in.
        blend_time_s=0.0 if before_start else NavigatorConfig().blend_time_s,
        # The paper's protocol keeps a distance request as asked, as the authors' robot did;
        # the library's default relaxes one the scene cannot meet (docs/safety.md).
        relax_distance=job.protocol != "paper",
    )
    behavior = None
    route: str | None = None
    applied_at: float | None = None
    query_error: str | None = None
    summary: str | None = None
    if job.protocol == "paper" and job.query is not None:
        answer = job.answer
        if answer is None:
            answer = _answer(job.query, job.templates, robot.scene, mpc, llm)
        behavior, route, summary, query_error = (
            answer.behavior,
            answer.route,
            answer.summary,
            answer.error,
        )
        applied_at = None if answer.error is not None else 0.0
    with Navigator(
        robot,
        llm=llm,
        mpc=mpc,
        planner=job.planner,
        config=config,
        seed=job.seed,
        behavior=behavior,
    ) as nav:
        if job.query is not None and job.protocol == "incremental":
            nav.schedule(job.query, at=job.query_at)
        episode = nav.run(max_time=job.max_time)
        history = nav.history
        walls = np.asarray(robot.scene.walls, dtype=float) if job.trajectory else None
    if job.protocol == "incremental":
        record = history[0] if history else None
        rec_in = None if record is None else record.reconfiguration
        route = None if rec_in is None else rec_in.route
        applied_at = None if record is None else record.applied_at
        query_error = None if record is None else record.error
        summary = None if rec_in is None else rec_in.summary
    metrics = dataclasses.asdict(episode.metrics())
    states = humans = path = None
    if job.trajectory:
        states = episode.states
        humans, _ = episode.humans_padded()
        path = np.asarray(episode.path, dtype=float)
    solve = np.array([t.solve_time_s for t in episode.ticks], dtype=float) * 1e3
    solve_ms = (
        {
            "mean": float(solve.mean()),
            "p95": float(np.percentile(solve, 95)),
            "max": float(solve.max()),
        }
        if solve.size and np.all(np.isfinite(solve))
        else {}
    )
    return EpisodeResult(
        job=job,
        metrics={k: (v if isinstance(v, (bool, int)) else float(v)) for k, v in metrics.items()},
        success=bool(episode.success),
        ticks=len(episode.ticks),
        plan_status=episode.status_counts(),
        route=route,
        applied_at=applied_at,
        query_error=query_error,
        summary=summary,
        wall_s=time.perf_counter() - started,
        states=states,
        humans=humans,
        path=path,
        walls=walls,
        solve_ms=solve_ms,
    )


class SerialExecutor(Executor):
    """Runs every task in the calling thread, at submission (the default executor)."""

    def submit(self, fn: Callable[..., R], /, *args: Any, **kwargs: Any) -> Future[R]:
        """Run ``fn(*args, **kwargs)`` now; the returned future is already done."""
        future: Future[R] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future
            future.set_exception(exc)
        return future


class Progress:
    """A one-line progress display: count/total, elapsed time and estimated time left.

    On a terminal the line is rewritten in place at most every ``min_interval`` seconds; on
    anything else (a file, a pipe, a CI log) only the final line is written. With no stream
    nothing is written.

    Args:
        total: Number of items.
        label: Text shown before the count.
        stream: Where to write (e.g. ``sys.stderr``); ``None`` is silent.
        min_interval: Shortest time between two redraws [s].
    """

    def __init__(
        self,
        total: int,
        *,
        label: str = "",
        stream: IO[str] | None = None,
        min_interval: float = 0.2,
    ) -> None:
        if not is_int(total) or total < 0:
            raise ConfigError(f"total must be a non-negative integer, got {total!r}")
        self.total = total
        self.done = 0
        self.label = label
        self._stream = stream
        self._tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self._min_interval = min_interval
        self._started = time.monotonic()
        self._last_draw = -math.inf
        self._closed = False

    @property
    def elapsed_s(self) -> float:
        """Wall time since the display started [s]."""
        return time.monotonic() - self._started

    def line(self) -> str:
        """The current progress line (without line ending)."""
        elapsed = self.elapsed_s
        head = f"{self.label}: " if self.label else ""
        text = f"{head}{self.done}/{self.total}  elapsed {_clock(elapsed)}"
        if 0 < self.done < self.total:
            eta = elapsed / self.done * (self.total - self.done)
            text += f"  ETA {_clock(eta)}"
        return text

    def update(self, count: int = 1) -> None:
        """Count ``count`` more items done and redraw (on a terminal)."""
        self.done = min(self.total, self.done + count)
        if not self._tty or self._stream is None:
            return
        now = time.monotonic()
        if now - self._last_draw >= self._min_interval or self.done == self.total:
            self._last_draw = now
            self._stream.write("\r" + self.line() + "\x1b[K")
            self._stream.flush()

    def close(self) -> None:
        """Write the final line (on every stream). Safe to call twice."""
        if self._closed or self._stream is None:
            self._closed = True
            return
        self._closed = True
        prefix = "\r" if self._tty else ""
        self._stream.write(prefix + self.line() + ("\x1b[K" if self._tty else "") + "\n")
        self._stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _clock(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, secs = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes}m{secs:02d}s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m"


def fan_out(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    *,
    executor: Executor | None = None,
    progress: Progress | None = None,
) -> list[R]:
    """Run ``fn`` on every job and return the results in the order of ``jobs``.

    Args:
        fn: A picklable top-level function of one job (e.g. :func:`run_episode`).
        jobs: The jobs.
        executor: Where to run them; ``None`` (or a :class:`SerialExecutor`) runs them one
            after another in this process.
        progress: Updated after every finished job.

    Returns:
        One result per job, in job order, whatever order they finished in.

    Raises:
        Exception: The first failure of a job, after logging which job it was.
    """
    results: list[R | None] = [None] * len(jobs)
    if executor is None or isinstance(executor, SerialExecutor):
        for index, job in enumerate(jobs):
            results[index] = _call(fn, job)
            if progress is not None:
                progress.update()
    else:
        futures = {executor.submit(fn, job): index for index, job in enumerate(jobs)}
        try:
            for future in as_completed(futures):
                index = futures[future]
                try:
                    results[index] = future.result()
                except Exception:
                    logger.error("job %r failed", jobs[index])
                    raise
                if progress is not None:
                    progress.update()
        finally:
            for future in futures:
                future.cancel()
    if any(r is None for r in results):
        raise ConfigError(f"{sum(r is None for r in results)} job(s) returned no result")
    return cast("list[R]", results)


def _call(fn: Callable[[J], R], job: J) -> R:
    try:
        return fn(job)
    except Exception:
        logger.error("job %r failed", job)
        raise


MAX_WORKERS = 4 * (os.cpu_count() or 1)
"""Most local worker processes :func:`open_executor` starts (four per core)."""


@contextmanager
def open_executor(
    *, workers: int | None = None, scheduler: str | None = None
) -> Iterator[Executor]:
    """The executor the command-line options ask for, closed on exit.

    Args:
        workers: Number of local worker processes (a ``ProcessPoolExecutor`` with the
            ``spawn`` start method); ``None`` or 0 runs serially in this process.
        scheduler: Address of a Dask distributed scheduler (``tcp://HOST:PORT``); its
            client's executor is used. Needs the ``cluster`` extra.

    Raises:
        ConfigError: If both are given or ``workers`` is negative.
        MissingExtraError: If ``scheduler`` is given and dask.distributed is not installed.
    """
    if workers is not None and scheduler is not None:
        raise ConfigError("give either workers or scheduler, not both")
    if workers is not None and (
        isinstance(workers, bool)
        or not isinstance(workers, int)
        or workers < 0
        or workers > MAX_WORKERS
    ):
        raise ConfigError(f"workers must be an integer from 0 to {MAX_WORKERS}, got {workers!r}")
    if scheduler is not None:
        client = dask_client(scheduler)
        try:
            yield client.get_executor()
        finally:
            client.close()
    elif workers:
        import multiprocessing

        pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context("spawn")
        )
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    else:
        yield SerialExecutor()


_DASK_CONNECT_TIMEOUT_S = 10.0
"""How long connecting to a Dask scheduler, and reading its handshake, may take [s]."""
_MAX_DASK_HANDSHAKE_BYTES = 64 * 1024
"""Largest first message accepted from a scheduler [bytes]; a real handshake is ~200."""


def dask_client(address: str) -> Any:
    """A ``dask.distributed.Client`` connected to ``address``.

    The scheduler must be trusted: Dask's protocol unpickles what the scheduler sends, so a
    hostile one can run code in this process. What can be bounded is: for a ``tcp://``
    address the scheduler's first message (its handshake) is read here, from a plain socket
    with a timeout, and must announce at most :data:`_MAX_DASK_HANDSHAKE_BYTES` (a peer that
    is not a Dask scheduler, an SSH or HTTP server, announces exabytes, which Dask would try
    to allocate); the connection itself has a 10 s timeout; anything Dask raises while
    connecting becomes one :class:`~heyrobot.errors.ConfigError`.

    Raises:
        MissingExtraError: If dask.distributed is not installed.
        ConfigError: If the scheduler cannot be reached, or does not speak Dask's protocol.
    """
    try:
        import dask
        from distributed import Client
    except ImportError as exc:
        raise MissingExtraError(
            'running on a Dask cluster needs dask.distributed: pip install "heyrobot[cluster]"'
        ) from exc
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme == "tcp":
        _probe_dask_handshake(address, rest)
    try:
        connect: Any = Client  # untyped in some versions of distributed
        timeouts = {"distributed.comm.timeouts.connect": f"{_DASK_CONNECT_TIMEOUT_S:g}s"}
        with dask.config.set(timeouts):
            return connect(address, timeout=3 * _DASK_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from exc
    except (ValueError, TypeError) as exc:  # an address Dask cannot parse
        raise ConfigError(f"not a Dask scheduler address: {address!r} ({exc})") from exc
    except Exception as exc:  # whatever a broken peer makes Dask raise (MemoryError, ...)
        raise ConfigError(
            f"the Dask scheduler at {address!r} could not be used ({type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:200]}); is this a Dask scheduler you trust?"
        ) from exc


def _probe_dask_handshake(address: str, host_port: str) -> None:
    """Read the scheduler's first message header over a plain socket, bounded (see above)."""
    import socket
    import struct

    host, _, port = host_port.rpartition(":")
    host = host.strip("[]")
    where = "is this the scheduler's address (port 8786 by default)?"
    try:
        sock = socket.create_connection((host, int(port)), timeout=_DASK_CONNECT_TIMEOUT_S)
    except (OSError, ValueError) as exc:  # refused, unreachable, timed out, a bad port
        raise ConfigError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from exc
    header = b""
    with sock:
        try:
            while len(header) < 8:
                chunk = sock.recv(8 - len(header))
                if not chunk:
                    raise ConfigError(
                        f"{address!r} closed the connection without a Dask handshake; {where}"
                    )
                header += chunk
        except TimeoutError:
            raise ConfigError(
                f"{address!r} sent no Dask handshake within {_DASK_CONNECT_TIMEOUT_S:g} s; {where}"
            ) from None
        except OSError as exc:
            raise ConfigError(f"the connection to {address!r} failed: {exc}; {where}") from exc
    (size,) = struct.unpack("Q", header)  # Dask's frame header: a native 64-bit length
    if size > _MAX_DASK_HANDSHAKE_BYTES:
        raise ConfigError(
            f"{address!r} is not a Dask scheduler: its first message announces {size} bytes "
            f"(a Dask handshake has a few hundred; at most {_MAX_DASK_HANDSHAKE_BYTES} are "
            "accepted); check the address, and connect only to a scheduler you trust"
        )
