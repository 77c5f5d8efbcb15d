"""``heyrobot bench mpc``: the MPC in closed loop down a 40 m corridor with pedestrians.

The robot follows the corridor's centre line from x = 0 to x = 40 m with the paper's J_path
cost (contour, lag, velocity, acceleration, angular velocity; ``v_ref`` = 2.5 m/s). The
corridor is 6 m wide (walls at y = +-3 m, kept out of with safe-flight-corridor halfspaces);
half of the K pedestrians walk head-on at 1.3 m/s with lateral offsets, the other half cross
the corridor at 1 m/s, timed to meet the robot. Pedestrians move at constant velocity and
are predicted at constant velocity. Every tick the benchmark computes the corridor around the
previous plan, calls :meth:`~heyrobot.mpc.MPCSolver.solve` and applies the first command
with the saturating RK4 unicycle of :mod:`heyrobot.dynamics`.

``step_ms`` is the wall time of ``MPCSolver.solve`` (packing, solver, checks, fallbacks);
``step_cpu_ms`` the CPU time of the calling thread for the same call (a steadier figure on
a busy machine). The corridor computation is reported separately (``corridor_ms_median``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

__all__ = [
    "BenchResult",
    "CorridorScenario",
    "add_arguments",
    "format_report",
    "run",
    "run_benchmark",
]


CORRIDOR_LENGTH = 40.0
"""Length of the corridor the robot drives down [m]."""
CORRIDOR_HALF_WIDTH = 3.0
"""Distance of the walls from the centre line [m]."""


@dataclass(frozen=True, kw_only=True)
class CorridorScenario:
    """The pedestrians of the benchmark: positions at t = 0 and constant velocities."""

    positions: FloatArray
    """Initial positions ``(K, 2)`` [m]."""
    velocities: FloatArray
    """Constant velocities ``(K, 2)`` [m/s]."""

    @classmethod
    def make(cls, n_humans: int) -> CorridorScenario:
        """The deterministic scenario with ``n_humans`` pedestrians.

        Even indices walk head-on (towards -x) at 1.3 m/s, spread along the corridor with
        lateral offsets; odd indices cross at 1 m/s and reach the centre line about when a
        robot driving at 2.3 m/s does.
        """
        offsets = (-0.4, 0.9, -1.3, 0.3, 1.6, -0.8)
        positions = np.zeros((n_humans, 2))
        velocities = np.zeros((n_humans, 2))
        head_on = crossing = 0
        for i in range(n_humans):
            if i % 2 == 0:
                positions[i] = (14.0 + 5.0 * head_on, offsets[head_on % len(offsets)])
                velocities[i] = (-1.3, 0.0)
                head_on += 1
            else:
                x_cross = 9.0 + 6.0 * crossing
                t_meet = x_cross / 2.3
                direction = 1.0 if crossing % 2 == 0 else -1.0
                positions[i] = (x_cross, -direction * 1.0 * t_meet)
                velocities[i] = (0.0, direction * 1.0)
                crossing += 1
        return cls(positions=positions, velocities=velocities)

    def at(self, t: float | FloatArray) -> FloatArray:
        """Positions at time(s) ``t``: ``(K, 2)`` for a scalar, ``(T, K, 2)`` for an array."""
        tt = np.asarray(t, dtype=float)
        if tt.ndim == 0:
            out: FloatArray = self.positions + self.velocities * float(tt)
            return out
        stacked: FloatArray = self.positions[None] + self.velocities[None] * tt[:, None, None]
        return stacked


@dataclass(frozen=True, kw_only=True)
class BenchResult:
    """Figures of one benchmark run (the JSON keys)."""

    horizon: int
    dt: float
    humans: int
    steps: int
    solver: str
    build_ms: float
    rebuild_ms: float
    step_ms_median: float
    step_ms_p95: float
    step_ms_max: float
    step_cpu_ms_median: float
    step_cpu_ms_p95: float
    corridor_ms_median: float
    failures: int
    fallbacks: int
    brakes: int
    collisions: int
    min_distance: float
    progress_m: float
    finished: bool


MAX_HORIZON = 200
"""Longest horizon ``--horizon`` accepts."""
MAX_HUMANS = 64
"""Most pedestrians ``--humans`` accepts (the cost layout's slots)."""
MAX_STEPS = 100_000
"""Most closed-loop steps ``--steps`` accepts."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the benchmark's options to ``parser``."""
    from heyrobot.cli._args import (
        int_in,
        non_negative_int,
        output_file,
        positive_float,
        positive_int,
    )

    parser.add_argument(
        "--horizon",
        type=int_in(2, MAX_HORIZON),
        default=20,
        help=f"MPC horizon N, 2..{MAX_HORIZON} (default 20)",
    )
    parser.add_argument(
        "--dt",
        type=positive_float(1.0),
        default=0.1,
        help="MPC and control period, at most 1 s (default 0.1)",
    )
    parser.add_argument(
        "--humans",
        type=non_negative_int(MAX_HUMANS),
        default=6,
        help=f"pedestrians K, 0..{MAX_HUMANS} (default 6)",
    )
    parser.add_argument(
        "--steps",
        type=positive_int(MAX_STEPS),
        default=300,
        help=f"maximum closed-loop steps, 1..{MAX_STEPS} (default 300)",
    )
    parser.add_argument(
        "--solver",
        choices=("rti", "fatrop", "ipopt"),
        default="rti",
        help="primary MPC solver (default rti, with fatrop as fallback)",
    )
    parser.add_argument(
        "--json",
        type=output_file,
        default=None,
        metavar="PATH",
        help="also write the figures here (checked before the run)",
    )


def run_benchmark(
    *,
    horizon: int = 20,
    dt: float = 0.1,
    humans: int = 6,
    steps: int = 300,
    solver: str = "rti",
) -> BenchResult:
    """Run the closed loop and return its figures.

    The loop ends when the robot has covered the 40 m or after ``steps`` ticks.

    Raises:
        ConfigError: For invalid sizes.
    """
    from heyrobot.costs import Behavior, reference_spec
    from heyrobot.dynamics import UnicycleModel
    from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver, safe_flight_corridor

    if humans < 0 or steps < 1:
        raise ConfigError("--humans must be >= 0 and --steps >= 1")
    if solver not in ("rti", "fatrop", "ipopt"):
        raise ConfigError(f"unknown solver {solver!r}")
    config = MPCConfig(
        horizon=horizon,
        dt=dt,
        n_humans=max(humans, 1),
        nlp_solver=solver,  # type: ignore[arg-type]
    )
    behavior = Behavior.default("path")
    start = time.perf_counter()
    mpc = MPCSolver(config, behavior.spec)
    build_ms = 1e3 * (time.perf_counter() - start)
    # A new cost structure into a ready solver (what a "new cost" query costs).
    start = time.perf_counter()
    other = mpc.rebuild(reference_spec("sd"))
    rebuild_ms = 1e3 * (time.perf_counter() - start)
    del other

    model = UnicycleModel(limits=config.limits)
    scenario = CorridorScenario.make(humans)
    walls = np.array(
        [
            [[-10.0, -CORRIDOR_HALF_WIDTH], [CORRIDOR_LENGTH + 10.0, -CORRIDOR_HALF_WIDTH]],
            [[-10.0, CORRIDOR_HALF_WIDTH], [CORRIDOR_LENGTH + 10.0, CORRIDOR_HALF_WIDTH]],
        ]
    )
    path = np.array([[0.0, 0.0], [CORRIDOR_LENGTH, 0.0]])
    x = np.zeros(4)
    stage_t: FloatArray = dt * np.arange(horizon + 1, dtype=float)
    seeds = np.tile(x[:2], (horizon + 1, 1))
    contact = config.robot_radius + config.human_radius
    step_times: list[float] = []
    cpu_times: list[float] = []
    corridor_times: list[float] = []
    fallbacks = brakes = collisions = 0
    min_distance = math.inf
    finished = False
    for k in range(steps):
        t = k * dt
        predicted = scenario.at(t + stage_t)  # (N + 1, K, 2)
        tic = time.perf_counter()
        halfspaces = safe_flight_corridor(
            seeds,
            segments=walls,
            n_halfspaces=config.n_halfspaces,
            clearance=config.wall_clearance,
        )
        corridor_times.append(time.perf_counter() - tic)
        context = MPCContext(humans=predicted, halfspaces=halfspaces, path=path)
        cpu = time.thread_time()
        plan = mpc.solve(x, context, behavior)
        cpu_times.append(time.thread_time() - cpu)
        step_times.append(plan.solve_time_s)
        if plan.status == "fallback":
            fallbacks += 1
        elif plan.status == "brake":
            brakes += 1
        u = np.array([plan.command.a, plan.command.omega])
        x_next = model.step(x, u, dt)
        # Check contact along the interval (robot interpolated, people exact).
        hit = False
        for frac in (0.25, 0.5, 0.75, 1.0):
            p = x[:2] + frac * (x_next[:2] - x[:2])
            if humans:
                people = scenario.at(t + frac * dt)
                gap = float(np.min(np.hypot(*(people - p).T))) - contact
                min_distance = min(min_distance, gap)
                hit = hit or gap < 0.0
            hit = hit or abs(p[1]) > CORRIDOR_HALF_WIDTH - config.robot_radius
        collisions += int(hit)
        x = x_next
        # Stage k of the next plan starts near stage k + 1 of this one.
        seeds = np.vstack([plan.states[1:, :2], plan.states[-1:, :2]])
        if x[0] >= CORRIDOR_LENGTH:
            finished = True
            break
    times = 1e3 * np.asarray(step_times)
    cpu_ms = 1e3 * np.asarray(cpu_times)
    return BenchResult(
        horizon=horizon,
        dt=dt,
        humans=humans,
        steps=len(step_times),
        solver=solver,
        build_ms=build_ms,
        rebuild_ms=rebuild_ms,
        step_ms_median=float(np.median(times)),
        step_ms_p95=float(np.percentile(times, 95)),
        step_ms_max=float(np.max(times)),
        step_cpu_ms_median=float(np.median(cpu_ms)),
        step_cpu_ms_p95=float(np.percentile(cpu_ms, 95)),
        corridor_ms_median=float(1e3 * np.median(corridor_times)),
        failures=fallbacks + brakes,
        fallbacks=fallbacks,
        brakes=brakes,
        collisions=collisions,
        min_distance=min_distance if math.isfinite(min_distance) else float("nan"),
        progress_m=float(x[0]),
        finished=finished,
    )


def format_report(result: BenchResult) -> str:
    """The figures as a small table."""
    r = result
    lines = [
        f"MPC corridor benchmark: N={r.horizon}, dt={r.dt} s, K={r.humans} pedestrians, "
        f"solver {r.solver}, {r.steps} steps",
        f"  build            {r.build_ms:8.1f} ms   (new cost into a ready solver: "
        f"{r.rebuild_ms:.1f} ms)",
        f"  step median      {r.step_ms_median:8.3f} ms",
        f"  step p95         {r.step_ms_p95:8.3f} ms",
        f"  step max         {r.step_ms_max:8.3f} ms",
        f"  step CPU median  {r.step_cpu_ms_median:8.3f} ms   (p95 {r.step_cpu_ms_p95:.3f} ms; "
        "CPU time of this thread, less sensitive to other load)",
        f"  corridor median  {r.corridor_ms_median:8.3f} ms   (not included in step)",
        f"  failures         {r.failures:8d}      (fallback {r.fallbacks}, brake {r.brakes})",
        f"  collisions       {r.collisions:8d}",
        f"  min clearance    {r.min_distance:8.3f} m    (disc to disc)",
        f"  progress         {r.progress_m:8.2f} m    "
        f"({'finished' if r.finished else 'not finished'})",
    ]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments, write the report to stdout; exit code 0."""
    result = run_benchmark(
        horizon=args.horizon,
        dt=args.dt,
        humans=args.humans,
        steps=args.steps,
        solver=args.solver,
    )
    sys.stdout.write(format_report(result))
    if args.json is not None:
        args.json.write_text(json.dumps(asdict(result), indent=2) + "\n")
    return 0
