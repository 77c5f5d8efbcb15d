"""``heyrobot bench tmpc``: the single MPC and the topology-guided MPC on the same scenarios.

Every scenario runs twice in closed loop, once with :class:`~heyrobot.mpc.MPCSolver` and
once with :class:`~heyrobot.mpc.TopologyPlanner` (``n_guided`` guided solvers plus
the unguided one), from the same seed:

- ``headon_group``: a 6 m wide corridor (walls at ``y = +-3`` m) and a group of five people
  walking abreast towards the robot at 1 m/s, shoulder to shoulder (0.6 m apart), followed
  by a group of three; they move at constant velocity and do not make way. The robot must
  leave the centre line early to get past; a local MPC whose warm start runs straight into
  the group brakes in front of it.
- ``headon_fast``: the same corridor, four abreast then three, at 1.6 m/s.
- the standard simulated scenarios of :mod:`heyrobot.scenarios` (social-force pedestrians),
  each with a few seeds.

The standard scenarios run through the public :class:`~heyrobot.Navigator` (simulated
clock, the offline default model, no queries): per tick it predicts the people at constant
velocity, builds the safe flight corridor around the previous plan with the wall clearance
of the MPC configuration, solves and applies the first command. The head-on worlds are not
robots; their loop plans each tick with the Navigator's own
:class:`~heyrobot.control.TickPlanner` (the same predictions, corridor and path
window) and moves the robot with the unicycle model. Reported per
planner and scenario: success rate (task reached within the time limit), collisions (contact
events), mean duration [s], minimum disc-to-disc distance to a person [m], and the per-step
solve time (wall time of ``solve``, median and 95th percentile [ms]).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

if TYPE_CHECKING:
    from heyrobot.mpc import Planner

__all__ = [
    "HEADON",
    "STANDARD",
    "EpisodeFigures",
    "HeadOnGroupWorld",
    "add_arguments",
    "format_report",
    "headon_episode",
    "run",
    "run_benchmark",
    "thread_speedup",
]


STANDARD = (("corridor", 10), ("crossing", 12), ("open_crowd", 20), ("headon", 5))
"""Standard scenarios (name, people) of the benchmark."""


@dataclass(frozen=True, kw_only=True)
class EpisodeFigures:
    """Figures of one closed-loop episode."""

    scenario: str
    seed: int
    planner: str
    success: bool
    collisions: int
    duration_s: float
    min_distance: float
    steps: int
    step_ms: tuple[float, ...]
    non_optimal: int
    """Ticks whose plan was a fallback or a brake."""
    at_fault_contacts: int = 0
    """Contacts with people the robot caused (moving or closing in; see
    :func:`heyrobot.metrics.episode_metrics`)."""
    passive_contacts: int = 0
    """Contacts with people who walked into the robot at rest."""
    intimate_s: float = 0.0
    """Time inside 0.45 m of free space of anyone [s]."""


class HeadOnGroupWorld:
    """People at constant velocity in a straight corridor; contact is checked, not prevented.

    Args:
        groups: Each group is ``(x, lateral offsets)``: people abreast at ``x`` [m].
        speed: Walking speed towards ``-x`` [m/s].
        half_width: Distance of the walls from the centre line [m].
        length: Length of the path the robot follows from ``x = 0`` [m].
    """

    def __init__(
        self,
        groups: Sequence[tuple[float, Sequence[float]]] = (
            (9.0, (-1.2, -0.6, 0.0, 0.6, 1.2)),
            (16.0, (-0.6, 0.0, 0.6)),
        ),
        *,
        speed: float = 1.0,
        half_width: float = 3.0,
        length: float = 30.0,
    ) -> None:
        pos = [(x, y) for x, ys in groups for y in ys]
        self.start = np.array(pos, dtype=float).reshape(-1, 2)
        self.velocity = np.tile((-float(speed), 0.0), (self.start.shape[0], 1))
        self.half_width = float(half_width)
        self.length = float(length)
        self.path = np.array([[0.0, 0.0], [length, 0.0]])
        self.walls = np.array(
            [
                [[-10.0, -half_width], [length + 10.0, -half_width]],
                [[-10.0, half_width], [length + 10.0, half_width]],
            ]
        )

    def humans_at(self, t: float | FloatArray) -> FloatArray:
        """Positions at time(s) ``t``: ``(n, 2)`` or ``(T, n, 2)``."""
        tt = np.asarray(t, dtype=float)
        out: FloatArray = self.start + self.velocity * tt[..., None, None]
        return out


HEADON = {
    "headon_group": {},
    "headon_fast": {
        "groups": ((9.0, (-0.9, -0.3, 0.3, 0.9)), (15.0, (-0.6, 0.0, 0.6))),
        "speed": 1.6,
    },
}
"""The constant-velocity head-on scenarios (options of :class:`HeadOnGroupWorld`)."""


def headon_episode(
    planner: Planner,
    config: Any,
    behavior: Any,
    *,
    scenario: str = "headon_group",
    max_time: float = 30.0,
    name: str = "",
) -> EpisodeFigures:
    """One closed-loop episode of a head-on scenario (see :data:`HEADON`).

    Each tick is planned by a :class:`~heyrobot.control.TickPlanner`, as the
    Navigator plans: constant-velocity predictions, the safe flight corridor (with
    ``config.wall_clearance``) around the previous plan, the path.

    Args:
        planner: An :class:`~heyrobot.mpc.MPCSolver` or a
            :class:`~heyrobot.mpc.TopologyPlanner` built for ``config``.
        config: The planner's :class:`~heyrobot.mpc.MPCConfig`.
        behavior: The behaviour to drive with (J_path).
        scenario: A key of :data:`HEADON`.
        max_time: Episode time limit [s].
        name: The planner's name in the figures.

    Returns:
        The figures; ``success`` means the robot got to 1 m before the path's end.
    """
    from heyrobot.control import TickPlanner
    from heyrobot.dynamics import UnicycleModel
    from heyrobot.perception import ConstantVelocityPredictor
    from heyrobot.task import Task

    world = HeadOnGroupWorld(**HEADON[scenario])  # type: ignore[arg-type]
    dt = config.dt
    model = UnicycleModel(limits=config.limits)
    ticks = TickPlanner(config, ConstantVelocityPredictor(), dt)
    x = np.zeros(4)
    contact = config.robot_radius + config.human_radius
    times: list[float] = []
    collisions = non_optimal = 0
    in_contact = False
    min_distance = math.inf
    success = False
    steps = int(round(max_time / dt))
    track = _Track()
    k = 0
    for k in range(steps):
        t = k * dt
        plan = ticks.plan(
            _headon_observation(world, t, x, config.human_radius),
            behavior,
            planner,
            task=Task(path=world.path),
        ).plan
        times.append(plan.solve_time_s)
        non_optimal += int(plan.status != "optimal")
        x_next = model.step(x, np.array([plan.command.a, plan.command.omega]), dt)
        hit = False
        for frac in (0.25, 0.5, 0.75, 1.0):
            p = x[:2] + frac * (x_next[:2] - x[:2])
            gap = float(np.min(np.hypot(*(world.humans_at(t + frac * dt) - p).T))) - contact
            min_distance = min(min_distance, gap)
            hit = hit or gap < 0.0 or abs(p[1]) > world.half_width - config.robot_radius
        collisions += int(hit and not in_contact)
        in_contact = hit
        track.add(t, x, plan.command, world.humans_at(t), hit)
        x = x_next
        if x[0] >= world.length - 1.0:
            success = True
            break
    track.add((k + 1) * dt, x, None, world.humans_at((k + 1) * dt), False)
    safety = track.safety(config.robot_radius, config.human_radius)
    return EpisodeFigures(
        scenario=scenario,
        seed=0,
        planner=name,
        success=success,
        collisions=collisions,
        duration_s=(k + 1) * dt,
        min_distance=min_distance,
        steps=len(times),
        step_ms=tuple(1e3 * v for v in times),
        non_optimal=non_optimal,
        **safety,
    )


def _headon_observation(world: HeadOnGroupWorld, t: float, x: FloatArray, radius: float) -> Any:
    """What the robot observes in ``world`` at time ``t`` from state ``x``."""
    from heyrobot.robots import HumanState, Observation, RobotState

    people = world.humans_at(t)
    humans = tuple(
        HumanState(
            id=i, x=float(p[0]), y=float(p[1]), vx=float(v[0]), vy=float(v[1]), radius=radius
        )
        for i, (p, v) in enumerate(zip(people, world.velocity, strict=True))
    )
    return Observation(
        time=t,
        robot=RobotState(x=float(x[0]), y=float(x[1]), theta=float(x[2]), v=float(x[3])),
        humans=humans,
        obstacles=world.walls,
    )


class _Track:
    """Samples of an episode, for the contact classification of :mod:`heyrobot.metrics`."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.states: list[FloatArray] = []
        self.commands: list[tuple[float, float]] = []
        self.humans: list[FloatArray] = []
        self.flags: list[bool] = []

    def add(self, t: float, x: Any, command: Any, humans: FloatArray, hit: bool) -> None:
        self.times.append(float(t))
        self.states.append(np.asarray(x, dtype=float)[:4].copy())
        if command is not None:
            self.commands.append((float(command.a), float(command.omega)))
        self.humans.append(np.asarray(humans, dtype=float).reshape(-1, 2))
        self.flags.append(bool(hit))

    def safety(self, robot_radius: float, human_radius: float) -> dict[str, Any]:
        """``at_fault_contacts``, ``passive_contacts`` and ``intimate_s`` of the samples."""
        from heyrobot.metrics import episode_metrics

        if len(self.times) < 2:
            return {}
        width = max(h.shape[0] for h in self.humans)
        people = np.full((len(self.humans), width, 2), np.nan)
        for k, h in enumerate(self.humans):
            people[k, : h.shape[0]] = h
        m = episode_metrics(
            self.times,
            np.array(self.states),
            np.array(self.commands).reshape(-1, 2),
            people,
            human_radii=human_radius,
            robot_radius=robot_radius,
            collisions=self.flags,
        )
        return {
            "at_fault_contacts": m.at_fault_contacts,
            "passive_contacts": m.passive_contacts,
            "intimate_s": m.intimate_s,
        }


def _episode_navigator(
    label: str,
    planner: Any,
    config: Any,
    scenario: str,
    humans: int,
    seed: int,
    max_time: float,
) -> EpisodeFigures:
    """One episode of a standard scenario through the :class:`~heyrobot.Navigator`, with
    the planner factory ``planner`` (the T-MPC's settings: ``--guided``, the one-thread
    rows)."""
    from dataclasses import replace

    from heyrobot.assistants import offline_client
    from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig
    from heyrobot.scenarios import make

    robot = make(scenario, seed=seed, humans=humans, max_time=max_time)
    sim = robot.config
    mpc = replace(
        config,
        limits=sim.limits,
        robot_radius=sim.robot_radius,
        human_radius=sim.human_radius,
    )
    clock = NavigatorConfig(clock="simulated", latency=FixedLatency(seconds=0.0))
    navigator = Navigator(
        robot, llm=offline_client(), mpc=mpc, planner=planner, config=clock, seed=seed
    )
    try:
        episode = navigator.run()
    finally:
        navigator.close()
    metrics = episode.metrics()
    times = [tick.solve_time_s for tick in episode.ticks]
    statuses = episode.status_counts()
    return EpisodeFigures(
        scenario=scenario,
        seed=seed,
        planner=label,
        success=bool(metrics.success),
        collisions=int(metrics.collisions),
        duration_s=float(metrics.duration),
        min_distance=float(metrics.min_distance),
        steps=len(times),
        step_ms=tuple(1e3 * v for v in times),
        non_optimal=int(sum(v for k, v in statuses.items() if k != "optimal")),
        at_fault_contacts=int(metrics.at_fault_contacts),
        passive_contacts=int(metrics.passive_contacts),
        intimate_s=float(metrics.intimate_s),
    )


def run_benchmark(
    *,
    seeds: Sequence[int] = (0, 1, 2),
    n_guided: int = 4,
    scenarios: Sequence[str] | None = None,
    max_time: float = 40.0,
    serial_too: bool = True,
    progress: Callable[[str], Any] | None = None,
) -> dict[str, Any]:
    """Run every scenario with both planners; the figures as a JSON-ready dictionary.

    Args:
        seeds: Seeds of the standard scenarios (the head-on ones are deterministic).
        n_guided: Guided solvers of the T-MPC.
        scenarios: Scenario names to run (default :data:`HEADON` and :data:`STANDARD`).
        max_time: Episode time limit [s].
        serial_too: Also run the T-MPC with one thread (the parallel speed-up).
        progress: Called with a line of text after each episode.

    Raises:
        ConfigError: For an unknown scenario.
    """
    from heyrobot.costs import Behavior
    from heyrobot.mpc import MPCConfig, MPCSolver, TopologyPlanner, TopologySettings

    known = list(HEADON) + [name for name, _ in STANDARD]
    names = list(scenarios) if scenarios is not None else known
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise ConfigError(f"unknown scenario(s) {unknown}; choose from {known}")
    config = MPCConfig(n_humans=6)
    behavior = Behavior.default("path")
    start = time.perf_counter()
    single = MPCSolver(config, behavior.spec)
    single_build = time.perf_counter() - start
    load_before = os.getloadavg()[0]
    guided = TopologySettings(n_guided=n_guided)
    tmpc = TopologyPlanner(config, behavior.spec, settings=guided)
    planners: list[tuple[str, Any, Any]] = [
        ("single", single, MPCSolver),
        (f"tmpc G={n_guided}", tmpc, functools.partial(TopologyPlanner, settings=guided)),
    ]
    serial_planner = None
    if serial_too and tmpc.workers > 1:
        serial = TopologySettings(n_guided=n_guided, workers=1)
        serial_planner = TopologyPlanner(config, behavior.spec, settings=serial)
        planners.append(
            (
                f"tmpc G={n_guided}, 1 thread",
                serial_planner,
                functools.partial(TopologyPlanner, settings=serial),
            )
        )
    episodes: list[EpisodeFigures] = []
    for scenario in names:
        runs = [0] if scenario in HEADON else list(seeds)
        for seed in runs:
            for label, planner, factory in planners:
                if scenario in HEADON:
                    planner.reset_warm_start()
                    figures = headon_episode(
                        planner,
                        config,
                        behavior,
                        scenario=scenario,
                        max_time=max_time,
                        name=label,
                    )
                else:
                    people = dict(STANDARD)[scenario]
                    figures = _episode_navigator(
                        label, factory, config, scenario, people, seed, max_time
                    )
                episodes.append(figures)
                if progress is not None:
                    progress(
                        f"{scenario} seed {seed} {label}: "
                        f"{'ok' if figures.success else 'FAIL'}, {figures.collisions} "
                        f"collisions, {figures.duration_s:.1f} s, "
                        f"{np.median(figures.step_ms):.2f} ms median\n"
                    )
    workers = tmpc.workers
    tmpc.close()
    if serial_planner is not None:
        serial_planner.close()
    threads = thread_speedup(config, behavior, solves=n_guided + 1)
    rows = []
    for scenario in names:
        for label, *_ in planners:
            mine = [e for e in episodes if e.scenario == scenario and e.planner == label]
            steps = np.concatenate([np.asarray(e.step_ms) for e in mine])
            rows.append(
                {
                    "scenario": scenario,
                    "planner": label,
                    "episodes": len(mine),
                    "success_rate": float(np.mean([e.success for e in mine])),
                    "collisions": int(sum(e.collisions for e in mine)),
                    "at_fault_contacts": int(sum(e.at_fault_contacts for e in mine)),
                    "passive_contacts": int(sum(e.passive_contacts for e in mine)),
                    "intimate_s": float(np.mean([e.intimate_s for e in mine])),
                    "mean_duration_s": float(np.mean([e.duration_s for e in mine])),
                    "min_distance_m": float(min(e.min_distance for e in mine)),
                    "non_optimal_ticks": int(sum(e.non_optimal for e in mine)),
                    "step_ms_median": float(np.median(steps)),
                    "step_ms_p95": float(np.percentile(steps, 95)),
                }
            )
    all_steps = {
        label: np.concatenate([np.asarray(e.step_ms) for e in episodes if e.planner == label])
        for label, *_ in planners
    }
    medians = {label: float(np.median(v)) for label, v in all_steps.items()}
    p95 = {label: float(np.percentile(v, 95)) for label, v in all_steps.items()}
    return {
        "n_guided": n_guided,
        "workers": workers,
        "cpus": os.cpu_count(),
        "horizon": config.horizon,
        "dt": config.dt,
        "max_time_s": max_time,
        "build_ms": {"single": 1e3 * single_build, "tmpc": 1e3 * tmpc.build_time_s},
        "step_ms_median": medians,
        "step_ms_p95": p95,
        "step_ratio_median": medians[planners[1][0]] / medians["single"],
        "thread_speedup": threads,
        "load_average": [load_before, os.getloadavg()[0]],
        "rows": rows,
        "episodes": [{k: v for k, v in asdict(e).items() if k != "step_ms"} for e in episodes],
    }


def thread_speedup(
    config: Any, behavior: Any, *, solves: int = 5, repeats: int = 200
) -> dict[str, float]:
    """Wall time of ``solves`` MPC solves of one tick, one after the other and in two threads.

    Each solve is its own :class:`~heyrobot.mpc.MPCSolver` (as in the T-MPC), on the same
    context (two people ahead), warm. Medians over ``repeats`` [ms]; the threaded figure is
    taken with the switch interval the T-MPC uses (0.2 ms) and with Python's default (5 ms).
    """
    from heyrobot.mpc import MPCContext, MPCSolver

    n = config.horizon
    t = config.dt * np.arange(n + 1)
    humans = np.array([[5.0, 0.4], [7.0, -1.0]])[None] + np.array([-1.0, 0.0]) * t[:, None, None]
    context = MPCContext(humans=humans, path=np.array([[0.0, 0.0], [40.0, 0.0]]))
    x = np.array([0.0, 0.0, 0.0, 1.5])
    solvers = [MPCSolver(config, behavior.spec) for _ in range(solves)]
    for solver in solvers:
        for _ in range(5):
            solver.solve(x, context, behavior)
    half = (solves + 1) // 2

    def serial() -> None:
        for solver in solvers:
            solver.solve(x, context, behavior)

    with ThreadPoolExecutor(max_workers=1) as pool:

        def threaded() -> None:
            future = pool.submit(lambda: [s.solve(x, context, behavior) for s in solvers[half:]])
            for solver in solvers[:half]:
                solver.solve(x, context, behavior)
            future.result()

        def median_ms(fn: Callable[[], None]) -> float:
            samples = []
            for _ in range(repeats):
                start = time.perf_counter()
                fn()
                samples.append(time.perf_counter() - start)
            return float(1e3 * np.median(samples))

        interval = sys.getswitchinterval()
        serial_ms = median_ms(serial)
        default_ms = median_ms(threaded)
        sys.setswitchinterval(2e-4)
        try:
            threads_ms = median_ms(threaded)
        finally:
            sys.setswitchinterval(interval)
    return {
        "solves": float(solves),
        "serial_ms": serial_ms,
        "threads_ms": threads_ms,
        "threads_default_interval_ms": default_ms,
        "speedup": serial_ms / threads_ms,
    }


def format_report(result: dict[str, Any]) -> str:
    """The figures as a Markdown table."""
    lines = [
        f"T-MPC benchmark: N={result['horizon']}, dt={result['dt']} s, G={result['n_guided']} "
        f"guided + 1 unguided, {result['workers']} threads on {result['cpus']} CPUs",
        "(step: wall time of solve(); the 1-thread rows are the same planner without the pool)",
        "",
        "| scenario | planner | episodes | success | collisions | at fault | passive "
        "| intimate [s] | mean duration [s] "
        "| min distance [m] | non-optimal ticks | step median [ms] | step p95 [ms] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['scenario']} | {r['planner']} | {r['episodes']} | "
            f"{100 * r['success_rate']:.0f}% | {r['collisions']} | {r['at_fault_contacts']} | "
            f"{r['passive_contacts']} | {r['intimate_s']:.1f} | {r['mean_duration_s']:.1f} | "
            f"{r['min_distance_m']:.3f} | {r['non_optimal_ticks']} | "
            f"{r['step_ms_median']:.2f} | {r['step_ms_p95']:.2f} |"
        )
    med = result["step_ms_median"]
    p95 = result["step_ms_p95"]
    lines.append("")
    lines.append(
        "all steps: "
        + ", ".join(f"{k} median {med[k]:.2f} ms (p95 {p95[k]:.2f})" for k in med)
        + f"; T-MPC / single median = {result['step_ratio_median']:.2f}x"
    )
    lines.append(
        "contacts with people: at fault "
        f"{sum(r['at_fault_contacts'] for r in result['rows'])}, passive "
        f"{sum(r['passive_contacts'] for r in result['rows'])}; intimate zone "
        f"{max((r['intimate_s'] for r in result['rows']), default=0.0):.1f} s per episode at most"
    )
    build = result["build_ms"]
    lines.append(f"build: single {build['single']:.0f} ms, T-MPC {build['tmpc']:.0f} ms")
    th = result["thread_speedup"]
    lines.append(
        f"{th['solves']} MPC solves of one tick: serial {th['serial_ms']:.2f} ms, 2 threads "
        f"{th['threads_ms']:.2f} ms ({th['speedup']:.2f}x); with the default 5 ms switch "
        f"interval {th['threads_default_interval_ms']:.2f} ms"
    )
    load = result["load_average"]
    lines.append(f"load average (1 min) {load[0]:.2f} before, {load[1]:.2f} after")
    return "\n".join(lines) + "\n"


MAX_GUIDED = 16
"""Most guided solvers ``--guided`` accepts."""
MAX_SEEDS = 100
"""Most seeds per scenario ``--seeds`` accepts."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``heyrobot bench tmpc`` to ``parser``."""
    from heyrobot.cli._args import (
        add_json_option,
        non_negative_int,
        positive_int,
        robot_time,
    )

    parser.add_argument(
        "--guided",
        type=non_negative_int(MAX_GUIDED),
        default=4,
        help=f"guided solvers G, 0..{MAX_GUIDED} (default 4)",
    )
    parser.add_argument(
        "--seeds",
        type=positive_int(MAX_SEEDS),
        default=3,
        help=f"seeds per standard scenario, 1..{MAX_SEEDS} (default 3)",
    )
    parser.add_argument(
        "--scenario",
        action="append",
        default=None,
        choices=list(HEADON) + [name for name, _ in STANDARD],
        help="run only this scenario (repeatable; default all)",
    )
    parser.add_argument(
        "--max-time",
        type=robot_time,
        default=40.0,
        metavar="SECONDS",
        help="episode limit, at most 3600 s (default 40)",
    )
    parser.add_argument("--no-serial", action="store_true", help="skip the one-thread T-MPC runs")
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments; the table goes to stdout. Exit code 0."""
    if args.seeds < 1 or args.guided < 0:
        raise ConfigError("--seeds must be >= 1 and --guided >= 0")
    result = run_benchmark(
        seeds=tuple(range(args.seeds)),
        n_guided=args.guided,
        scenarios=args.scenario,
        max_time=args.max_time,
        serial_too=not args.no_serial,
        progress=sys.stderr.write,
    )
    sys.stdout.write(format_report(result))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        sys.stdout.write(f"wrote {args.json}\n")
    return 0
