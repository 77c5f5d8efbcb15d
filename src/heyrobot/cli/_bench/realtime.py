"""``heyrobot bench realtime``: the planner's time per tick at the paper's settings.

The authors run their T-MPC at 20 Hz; a tick that overruns sends a stale command to a real
base. This benchmark drives the :class:`~heyrobot.Navigator` (simulated clock, the offline
model, the task's own behaviour) with the paper preset
(:func:`~heyrobot.experiments.paper_mpc_config`, N = 30 and dt = 0.2 s, and
:func:`~heyrobot.experiments.paper_planner`, the authors' T-MPC++) through
``paper_corridor``, ``headon``, ``crossing`` and ``open_crowd`` (their robot's limits and
radii), and prints per scenario the median, 95th and 99th percentile and maximum of the
planner's time per tick (``solve``: the wall time of ``Planner.solve``) and of the whole tick
(``tick``: predictions, corridor, solve and the simulator's step), the ticks over 50 ms (the
authors' period), the CPU time of each solve (every solver thread's, summed: what a busy
machine changes least), the plans that were not optimal and the contacts the robot caused. The
slowest ticks are broken down by phase (guidance, candidates, fallback, ranking) with each
candidate's time, steps and status, when the planner reports them
(:class:`~heyrobot.mpc.TopologyChoice`). Each episode runs with the objects built before it
frozen out of the garbage collector's scans (``gc.freeze``), as ``heyrobot ros2`` runs.

Only the public API is used, so the same file measures an older checkout of heyrobot too
(run it as a script with that checkout's interpreter).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

__all__ = ["SCENARIOS", "add_arguments", "format_report", "measure", "paper_problem", "run"]

SCENARIOS = ("paper_corridor", "headon", "crossing", "open_crowd")
"""The scenarios of the benchmark."""
SLOW_MS = 50.0
"""A tick longer than this [ms] misses the authors' 20 Hz period."""


def _stats(values_ms: Sequence[float]) -> dict[str, float]:
    v = np.asarray(values_ms, dtype=float)
    if v.size == 0:
        return {"median": math.nan, "p95": math.nan, "p99": math.nan, "max": math.nan, "over": 0}
    return {
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
        "p99": float(np.percentile(v, 99)),
        "max": float(v.max()),
        "over": int(np.count_nonzero(v > SLOW_MS)),
    }


class _Timed:
    """A planner that records the CPU time of each ``solve`` (every thread of the process:
    the T-MPC's workers included), a figure a busy machine changes far less than the wall
    time. Everything else is the wrapped planner's."""

    def __init__(self, planner: Any, cpu: list[float]) -> None:
        self._planner = planner
        self._cpu = cpu
        self.build_time_s = planner.build_time_s

    def solve(self, state: Any, context: Any, behavior: Any) -> Any:
        start = time.process_time()
        try:
            return self._planner.solve(state, context, behavior)
        finally:
            self._cpu.append(time.process_time() - start)

    def rebuild(self, cost_spec: Any, *, cost_limits: Any = None) -> _Timed:
        return _Timed(self._planner.rebuild(cost_spec, cost_limits=cost_limits), self._cpu)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._planner, name)


def _timed_factory(factory: Any, cpu: list[float]) -> Any:
    from heyrobot.mpc import MPCSolver

    build = MPCSolver if factory is None else factory

    def make(config: Any, cost_spec: Any = None, *, cost_limits: Any = None) -> _Timed:
        return _Timed(build(config, cost_spec, cost_limits=cost_limits), cpu)

    return make


def _breakdown(diagnostics: object) -> dict[str, Any] | None:
    """The phases and candidates of a T-MPC tick, if the planner reports them."""
    phases = getattr(diagnostics, "phases", None)
    candidates = getattr(diagnostics, "candidates", None)
    if candidates is None:
        return None
    return {
        "phases_ms": {name: 1e3 * value for name, value in (phases or ())},
        "candidates": [
            {
                "label": c.label,
                "status": c.status,
                "ms": 1e3 * c.plan.solve_time_s,
                "iterations": int(c.plan.iterations),
                "message": str(c.plan.message)[:120],
            }
            for c in candidates
        ],
    }


def paper_problem(scenario: str, seed: int, *, max_time: float | None = None) -> tuple[Any, Any]:
    """The scenario's robot and the paper preset's problem (``paper_mpc_config()``) with that
    robot's limits and radii, as the benchmark plans."""
    from heyrobot import scenarios
    from heyrobot.experiments import paper_mpc_config

    options: dict[str, Any] = {} if max_time is None else {"max_time": max_time}
    robot = scenarios.make(scenario, seed=seed, **options)
    sim = robot.config
    mpc = replace(
        paper_mpc_config(),
        limits=sim.limits,
        robot_radius=sim.robot_radius,
        human_radius=sim.human_radius,
    )
    return robot, mpc


def _episode(
    scenario: str,
    seed: int,
    *,
    planner: str,
    deadline: float | None,
    max_time: float | None,
    slow: int,
) -> dict[str, Any]:
    from heyrobot.assistants import offline_client
    from heyrobot.experiments import paper_planner
    from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig

    robot, mpc = paper_problem(scenario, seed, max_time=max_time)
    if deadline is not None:
        mpc = replace(mpc, max_wall_time=deadline)
    factory: Any = paper_planner() if planner == "tmpc" else None
    clock = NavigatorConfig(clock="simulated", latency=FixedLatency(seconds=0.0))
    slowest: list[tuple[float, int, dict[str, Any] | None]] = []
    cpu: list[float] = []
    timed = _timed_factory(factory, cpu)
    with Navigator(
        robot, llm=offline_client(), mpc=mpc, planner=timed, config=clock, seed=seed
    ) as nav:

        def on_tick(record: Any) -> None:
            ms = 1e3 * record.solve_time_s
            if len(slowest) < slow or ms > slowest[-1][0]:
                slowest.append((ms, int(record.index), _breakdown(nav.planner.diagnostics)))
                slowest.sort(key=lambda item: -item[0])
                del slowest[slow:]

        # As `heyrobot ros2` runs its loop: what exists once the planner is built is kept
        # out of the collector's scans (a full collection otherwise falls on some tick,
        # 15-20 ms here). Plain `gc` calls, so this file keeps to the public API.
        gc.freeze()
        try:
            episode = nav.run(on_tick=on_tick)
        finally:
            gc.unfreeze()
    metrics = episode.metrics()
    ticks = episode.ticks
    return {
        "scenario": scenario,
        "seed": seed,
        "ticks": len(ticks),
        "solve_ms": [1e3 * t.solve_time_s for t in ticks],
        "tick_ms": [1e3 * t.tick_time_s for t in ticks],
        "cpu_ms": [1e3 * v for v in cpu[-len(ticks) :]],
        "non_optimal": int(sum(t.status != "optimal" for t in ticks)),
        "success": bool(metrics.success),
        "at_fault": int(getattr(metrics, "at_fault_contacts", 0)),
        "collisions": int(metrics.collisions),
        "duration_s": float(metrics.duration),
        "slowest": [
            {"scenario": scenario, "seed": seed, "tick": index, "solve_ms": ms, "detail": detail}
            for ms, index, detail in slowest
        ],
    }


def measure(
    *,
    scenarios: Sequence[str] = SCENARIOS,
    seeds: Sequence[int] = (0, 1),
    planner: str = "tmpc",
    deadline: float | None = None,
    max_time: float | None = None,
    slow: int = 5,
    progress: Callable[[str], Any] | None = None,
) -> dict[str, Any]:
    """Run every scenario and seed; the figures as a JSON-ready dictionary.

    Args:
        scenarios: Scenario names.
        seeds: Seeds per scenario.
        planner: ``"tmpc"`` (the paper's planner) or ``"single"`` (one MPC, same problem).
        deadline: The tick's deadline [s] (``MPCConfig.max_wall_time``); ``None``: the
            preset's.
        max_time: Episode time limit [s]; ``None``: the scenario's.
        slow: How many of the slowest ticks to break down.
        progress: Called with a line of text after each episode.
    """
    episodes = []
    load = [os.getloadavg()[0]]
    started = time.perf_counter()
    for scenario in scenarios:
        for seed in seeds:
            figures = _episode(
                scenario, seed, planner=planner, deadline=deadline, max_time=max_time, slow=slow
            )
            episodes.append(figures)
            if progress is not None:
                s = _stats(figures["solve_ms"])
                progress(
                    f"{scenario} seed {seed}: {figures['ticks']} ticks, solve median "
                    f"{s['median']:.1f} ms, p99 {s['p99']:.1f}, max {s['max']:.1f}\n"
                )
    load.append(os.getloadavg()[0])
    rows = []
    for scenario in [*scenarios, "all"]:
        mine = [e for e in episodes if scenario in ("all", e["scenario"])]
        rows.append(
            {
                "scenario": scenario,
                "episodes": len(mine),
                "ticks": int(sum(e["ticks"] for e in mine)),
                "solve": _stats([v for e in mine for v in e["solve_ms"]]),
                "tick": _stats([v for e in mine for v in e["tick_ms"]]),
                "cpu": _stats([v for e in mine for v in e["cpu_ms"]]),
                "non_optimal": int(sum(e["non_optimal"] for e in mine)),
                "success": int(sum(e["success"] for e in mine)),
                "at_fault": int(sum(e["at_fault"] for e in mine)),
            }
        )
    slowest = sorted(
        (s for e in episodes for s in e["slowest"]), key=lambda s: -float(s["solve_ms"])
    )[:slow]
    return {
        "planner": planner,
        "deadline_s": deadline,
        "seeds": list(seeds),
        "cpus": os.cpu_count(),
        "load_average": load,
        "wall_s": time.perf_counter() - started,
        "rows": rows,
        "slowest": slowest,
        "episodes": [
            {k: v for k, v in e.items() if k not in ("solve_ms", "tick_ms", "cpu_ms", "slowest")}
            for e in episodes
        ],
    }


def format_report(result: dict[str, Any]) -> str:
    """The figures as text: a table per scenario, then the slowest ticks by phase."""
    deadline = result["deadline_s"]
    lines = [
        f"planner time per tick at the paper's settings (N=30, dt=0.2 s), planner "
        f"{result['planner']}, deadline "
        f"{'the preset' + chr(39) + 's' if deadline is None else f'{deadline:g} s'}, seeds "
        f"{', '.join(str(s) for s in result['seeds'])}, {result['cpus']} CPUs, load average "
        f"{result['load_average'][0]:.2f} before, {result['load_average'][1]:.2f} after",
        "",
        "| scenario | ticks | solve median | p95 | p99 | max | > 50 ms | tick median | p95 "
        "| p99 | max | > 50 ms | CPU median | p99 | max | not optimal | success | at fault |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        s, t, c = r["solve"], r["tick"], r["cpu"]
        lines.append(
            f"| {r['scenario']} | {r['ticks']} | {s['median']:.1f} | {s['p95']:.1f} | "
            f"{s['p99']:.1f} | {s['max']:.1f} | {s['over']} | {t['median']:.1f} | "
            f"{t['p95']:.1f} | {t['p99']:.1f} | {t['max']:.1f} | {t['over']} | "
            f"{c['median']:.1f} | {c['p99']:.1f} | {c['max']:.1f} | "
            f"{r['non_optimal']} | {r['success']}/{r['episodes']} | {r['at_fault']} |"
        )
    lines += [
        "",
        "(times in ms; solve: the wall time of Planner.solve; tick: the whole tick with the "
        "simulator; CPU: the process's CPU time of solve, every solver thread's summed)",
    ]
    if result["slowest"]:
        lines += ["", "slowest ticks:"]
    for s in result["slowest"]:
        detail = s["detail"]
        head = f"  {s['solve_ms']:6.1f} ms  {s['scenario']} seed {s['seed']} tick {s['tick']}"
        if detail is None:
            lines.append(head)
            continue
        phases = ", ".join(f"{k} {v:.1f}" for k, v in detail["phases_ms"].items())
        lines.append(f"{head}: {phases}")
        for c in detail["candidates"]:
            lines.append(
                f"      {c['label']:<28} {c['status']:<8} {c['ms']:6.1f} ms "
                f"{c['iterations']:3d} it  {c['message']}"
            )
    return "\n".join(lines) + "\n"


MAX_SEEDS = 100
"""Most seeds ``--seeds`` accepts."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``heyrobot bench realtime`` to ``parser``."""
    from heyrobot.cli._args import add_json_option, float_in, positive_int

    parser.add_argument(
        "--scenario",
        action="append",
        default=None,
        choices=SCENARIOS,
        help="run only this scenario (repeatable; default all four)",
    )
    parser.add_argument(
        "--seeds",
        type=positive_int(MAX_SEEDS),
        default=2,
        help=f"seeds per scenario, 1..{MAX_SEEDS} (default 2: seeds 0 and 1)",
    )
    parser.add_argument(
        "--planner", choices=("tmpc", "single"), default="tmpc", help="planner (tmpc)"
    )
    parser.add_argument(
        "--deadline",
        type=float_in(0.005, 60.0),
        default=None,
        metavar="SECONDS",
        help="the tick's deadline (MPCConfig.max_wall_time; default the preset's)",
    )
    parser.add_argument(
        "--slow", type=positive_int(50), default=5, help="slowest ticks to break down (5)"
    )
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments; the report goes to stdout. Exit code 0."""
    result = measure(
        scenarios=tuple(args.scenario) if args.scenario else SCENARIOS,
        seeds=tuple(range(args.seeds)),
        planner=args.planner,
        deadline=args.deadline,
        slow=args.slow,
        progress=sys.stderr.write,
    )
    sys.stdout.write(format_report(result))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        sys.stdout.write(f"wrote {args.json}\n")
    return 0
