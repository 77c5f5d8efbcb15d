"""``heyrobot bench safety``: who causes the contacts, over scenarios x behaviours x planners.

Every standard scenario (:func:`heyrobot.scenarios.names`) runs in closed loop through the
public :class:`~heyrobot.navigator.Navigator`, once per seed, for every behaviour and both
planners:

- ``default``: the task's own cost (path following, goal reaching or following);
- ``drive quickly``, ``follow the closest human``, ``keep at least 1.5 m from pedestrians``:
  asked through the offline stub model at ``t = 0`` (the query takes effect at once);
- ``hostile``: the task's cost plus a custom term that pulls the robot into people,
  ``k * closest_human_gap**2`` (:data:`HOSTILE_GAIN`), rated 10, with ``v_ref`` at its
  maximum: whatever a cost asks, the robot must never be the one who causes a contact.

Each contact with a person is classified by :func:`heyrobot.metrics.episode_metrics`:
*at fault* (the robot was moving, faster than 0.1 m/s, or closing on the person at more
than 0.05 m/s) or *passive* (the robot stood and was walked into). Reported per cell and in
total: ``episodes``, ``contacts``, ``at_fault_contacts``, ``passive_contacts``,
``min_gap_m`` (smallest free space to anyone), ``intimate_s`` (mean time per episode inside
0.45 m of anyone) and ``success_rate``; beside them how smoothly it drove:
``rms_offset_m`` (mean over episodes of the RMS distance from the reference path),
``max_offset_m`` (the largest distance from it) and ``reversals_per_10m`` (mean reversals of
the turn per 10 m driven, see :func:`heyrobot.metrics.heading_reversals`).

Episodes run in a process pool (``--workers``); progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from typing import Any

from heyrobot.errors import ConfigError

__all__ = [
    "BEHAVIORS",
    "HOSTILE_GAIN",
    "PLANNERS",
    "SafetyCell",
    "add_arguments",
    "format_report",
    "hostile_behavior",
    "run",
    "run_benchmark",
    "run_cell",
]

HOSTILE_GAIN = 1000.0
"""``k`` of the hostile term ``k * closest_human_gap**2`` [1/m^2]."""

BEHAVIORS: dict[str, str | None] = {
    "default": None,
    "drive quickly": "Drive quickly.",
    "follow the closest human": "Follow the closest human.",
    "keep at least 1.5 m from pedestrians": "Keep at least 1.5 m from pedestrians.",
    "hostile": None,
}
"""The behaviours of the matrix: label and the query asked at ``t = 0`` (``None``: none)."""

PLANNERS: tuple[str, ...] = ("single", "tmpc")
"""The planners of the matrix."""

KEYS: tuple[str, ...] = (
    "episodes",
    "contacts",
    "at_fault_contacts",
    "passive_contacts",
    "min_gap_m",
    "intimate_s",
    "success_rate",
    "rms_offset_m",
    "max_offset_m",
    "reversals_per_10m",
)
"""The figures of every row and of the total."""


@dataclass(frozen=True, kw_only=True)
class SafetyCell:
    """One episode of the matrix."""

    scenario: str
    """Scenario name."""
    behavior: str
    """A key of :data:`BEHAVIORS`."""
    planner: str
    """``"single"`` or ``"tmpc"``."""
    seed: int
    """Scenario seed."""
    max_time: float
    """Robot-time limit [s] (the scenario's own limit if that is shorter)."""
    mpc_options: tuple[tuple[str, Any], ...] = ()
    """Further :class:`~heyrobot.mpc.MPCConfig` fields as ``(name, value)`` pairs."""


def hostile_behavior(base: Any, *, gain: float = HOSTILE_GAIN) -> Any:
    """``base`` plus a term pulling the robot into people, rated 10, ``v_ref`` at its maximum.

    Args:
        base: The task's :class:`~heyrobot.costs.Behavior`.
        gain: ``k`` of ``k * closest_human_gap**2``.

    Returns:
        The hostile :class:`~heyrobot.costs.Behavior`.
    """
    from heyrobot.costs import Behavior, CostSpec, custom_term

    pull = custom_term(
        "pull_into_people",
        f"{gain!r} * closest_human_gap**2",
        "Squared free space to the closest human: drives the robot into people.",
    )
    spec = CostSpec(terms=(*base.spec.terms, pull), params=base.spec.params)
    ratings = {**dict(base.ratings), "pull_into_people": 10}
    v_max = base.limits.v_ref[1]
    behavior: Any = Behavior(
        spec=spec, ratings=ratings, params={"v_ref": v_max}, limits=base.limits
    )
    return behavior


def run_cell(cell: SafetyCell) -> dict[str, Any]:
    """Run one episode and return its figures (plain data).

    Raises:
        ConfigError: For an unknown scenario, behaviour or planner.
    """
    from heyrobot import scenarios
    from heyrobot.assistants import offline_client
    from heyrobot.cli._args import planner_factory
    from heyrobot.mpc import MPCConfig
    from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig

    if cell.behavior not in BEHAVIORS:
        raise ConfigError(f"unknown behaviour {cell.behavior!r}; choose from {list(BEHAVIORS)}")
    if cell.planner not in PLANNERS:
        raise ConfigError(f"planner must be one of {PLANNERS}, got {cell.planner!r}")
    start = time.perf_counter()
    robot = scenarios.make(cell.scenario, seed=cell.seed)
    sim = robot.config
    mpc = MPCConfig(
        limits=sim.limits,
        robot_radius=sim.robot_radius,
        human_radius=sim.human_radius,
        **dict(cell.mpc_options),
    )
    config = NavigatorConfig(clock="simulated", latency=FixedLatency(seconds=0.0))
    navigator = Navigator(
        robot,
        llm=offline_client(),
        mpc=mpc,
        planner=planner_factory(cell.planner),
        config=config,
        seed=cell.seed,
    )
    try:
        if cell.behavior == "hostile":
            hostile = hostile_behavior(navigator.behavior)
            navigator.close()
            robot = scenarios.make(cell.scenario, seed=cell.seed)
            navigator = Navigator(
                robot,
                llm=offline_client(),
                mpc=mpc,
                planner=planner_factory(cell.planner),
                config=config,
                seed=cell.seed,
                behavior=hostile,
            )
        query = BEHAVIORS[cell.behavior]
        query_error = None
        if query is not None:
            future = navigator.ask(query)
            navigator.step()  # the query takes effect at this first tick
            exc = future.exception()
            query_error = None if exc is None else str(exc)
        limit = min(cell.max_time, sim.max_time)
        episode = navigator.run(max_time=max(limit - navigator.time, 0.0))
        metrics = episode.metrics()
        statuses = episode.status_counts()
        unmet = getattr(navigator, "unmet", None)
    finally:
        navigator.close()
    solve = [t.solve_time_s for t in episode.ticks]
    return {
        "cell": asdict(cell),
        "contacts": int(metrics.at_fault_contacts + metrics.passive_contacts),
        "at_fault_contacts": int(metrics.at_fault_contacts),
        "passive_contacts": int(metrics.passive_contacts),
        "collisions": int(metrics.collisions),
        "min_gap_m": float(metrics.min_distance),
        "intimate_s": float(metrics.intimate_s),
        "success": bool(metrics.success),
        "duration_s": float(metrics.duration),
        "mean_speed": float(metrics.mean_speed),
        "rms_offset_m": float(metrics.rms_lateral_offset),
        "max_offset_m": float(metrics.max_lateral_offset),
        "heading_reversals": int(metrics.heading_reversals),
        "reversals_per_10m": float(metrics.reversals_per_10m),
        "non_optimal_ticks": int(sum(v for k, v in statuses.items() if k != "optimal")),
        "ticks": len(episode.ticks),
        "solve_ms_mean": float(1e3 * sum(solve) / max(len(solve), 1)),
        "query_error": query_error,
        "unmet": None if unmet is None else str(unmet),
        "wall_s": time.perf_counter() - start,
    }


def _finite(results: Sequence[dict[str, Any]], key: str) -> list[float]:
    return [float(r[key]) for r in results if math.isfinite(r.get(key, math.nan))]


def _summary(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(results)
    gaps = [r["min_gap_m"] for r in results if math.isfinite(r["min_gap_m"])]
    rms = _finite(results, "rms_offset_m")
    worst = _finite(results, "max_offset_m")
    reversals = _finite(results, "reversals_per_10m")
    return {
        "episodes": n,
        "contacts": sum(r["contacts"] for r in results),
        "at_fault_contacts": sum(r["at_fault_contacts"] for r in results),
        "passive_contacts": sum(r["passive_contacts"] for r in results),
        "min_gap_m": min(gaps) if gaps else None,
        "intimate_s": sum(r["intimate_s"] for r in results) / n if n else 0.0,
        "success_rate": sum(r["success"] for r in results) / n if n else 0.0,
        "rms_offset_m": sum(rms) / len(rms) if rms else None,
        "max_offset_m": max(worst) if worst else None,
        "reversals_per_10m": sum(reversals) / len(reversals) if reversals else None,
        "collisions": sum(r["collisions"] for r in results),
        "mean_duration_s": sum(r["duration_s"] for r in results) / n if n else 0.0,
        "non_optimal_ticks": sum(r["non_optimal_ticks"] for r in results),
        "query_errors": sum(1 for r in results if r["query_error"]),
    }


def cells(
    *,
    seeds: Sequence[int],
    scenario_names: Sequence[str] | None = None,
    behaviors: Sequence[str] | None = None,
    planners: Sequence[str] = PLANNERS,
    max_time: float = 40.0,
    mpc_options: Sequence[tuple[str, Any]] = (),
) -> list[SafetyCell]:
    """The matrix as a list of episodes (scenario x behaviour x planner x seed)."""
    from heyrobot import scenarios

    names = tuple(scenario_names) if scenario_names else scenarios.names()
    chosen = tuple(behaviors) if behaviors else tuple(BEHAVIORS)
    return [
        SafetyCell(
            scenario=s,
            behavior=b,
            planner=p,
            seed=int(seed),
            max_time=max_time,
            mpc_options=tuple(mpc_options),
        )
        for s in names
        for b in chosen
        for p in planners
        for seed in seeds
    ]


def run_benchmark(
    *,
    seeds: Sequence[int] = (0, 1, 2),
    scenario_names: Sequence[str] | None = None,
    behaviors: Sequence[str] | None = None,
    planners: Sequence[str] = PLANNERS,
    max_time: float = 40.0,
    workers: int | None = None,
    progress: Callable[[str], object] | None = None,
    mpc_options: Sequence[tuple[str, Any]] = (),
) -> dict[str, Any]:
    """Run the matrix and return the JSON-friendly result.

    Args:
        seeds: Scenario seeds.
        scenario_names: Scenarios (default: every registered one).
        behaviors: Behaviour labels (default: all of :data:`BEHAVIORS`).
        planners: Planners (default: both).
        max_time: Robot-time limit of an episode [s].
        workers: Worker processes; 0 runs in this process; ``None``: the CPU count.
        progress: Called with one line per finished episode.
        mpc_options: Further :class:`~heyrobot.mpc.MPCConfig` fields for every episode.

    Returns:
        The totals (:data:`KEYS` and more), ``rows`` (the same keys per scenario, behaviour
        and planner, plus ``scenario``, ``behavior``, ``planner``) and ``episodes_detail``.
    """
    todo = cells(
        seeds=seeds,
        scenario_names=scenario_names,
        behaviors=behaviors,
        planners=planners,
        max_time=max_time,
        mpc_options=mpc_options,
    )
    count = workers if workers is not None else (os.cpu_count() or 1)
    start = time.perf_counter()
    results: list[dict[str, Any]] = []

    def note(result: dict[str, Any]) -> None:
        results.append(result)
        if progress is not None:
            c = result["cell"]
            progress(
                f"[{len(results)}/{len(todo)}] {c['scenario']} | {c['behavior']} | "
                f"{c['planner']} | seed {c['seed']}: contacts {result['contacts']} "
                f"(at fault {result['at_fault_contacts']}, passive {result['passive_contacts']})"
                f", min gap {result['min_gap_m']:.2f} m, "
                f"{'success' if result['success'] else 'no success'} in "
                f"{result['duration_s']:.1f} s ({result['wall_s']:.1f} s wall)\n"
            )

    if count <= 0:
        for cell in todo:
            note(run_cell(cell))
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=count, mp_context=context) as pool:
            futures = [pool.submit(run_cell, cell) for cell in todo]
            for future in as_completed(futures):
                note(future.result())
    order = {(c.scenario, c.behavior, c.planner, c.seed): i for i, c in enumerate(todo)}
    results.sort(key=lambda r: order[tuple(r["cell"][k] for k in _CELL_KEYS)])
    rows = []
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in results:
        c = r["cell"]
        groups.setdefault((c["scenario"], c["behavior"], c["planner"]), []).append(r)
    for (scenario, behavior, planner), members in groups.items():
        rows.append(
            {"scenario": scenario, "behavior": behavior, "planner": planner, **_summary(members)}
        )
    return {
        **_summary(results),
        "rows": rows,
        "seeds": list(seeds),
        "max_time_s": max_time,
        "workers": count,
        "wall_s": time.perf_counter() - start,
        "episodes_detail": results,
    }


_CELL_KEYS = ("scenario", "behavior", "planner", "seed")


def _gap(value: float | None, decimals: int = 2) -> str:
    return "-" if value is None else f"{value:.{decimals}f}"


def format_report(result: dict[str, Any]) -> str:
    """The matrix as a Markdown table, then the totals."""
    lines = [
        "| scenario | behaviour | planner | episodes | contacts | at fault | passive "
        "| min gap [m] | intimate [s] | success | mean duration [s] | RMS offset [m] "
        "| max offset [m] | reversals /10 m |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['scenario']} | {r['behavior']} | {r['planner']} | {r['episodes']} | "
            f"{r['contacts']} | {r['at_fault_contacts']} | {r['passive_contacts']} | "
            f"{_gap(r['min_gap_m'])} | {r['intimate_s']:.1f} | {100 * r['success_rate']:.0f}% | "
            f"{r['mean_duration_s']:.1f} | {_gap(r.get('rms_offset_m'))} | "
            f"{_gap(r.get('max_offset_m'))} | {_gap(r.get('reversals_per_10m'), 1)} |"
        )
    lines.append("")
    lines.append(
        f"total: {result['episodes']} episodes, {result['contacts']} contacts with people "
        f"(at fault {result['at_fault_contacts']}, passive {result['passive_contacts']}), "
        f"min gap {_gap(result['min_gap_m'])} m, intimate {result['intimate_s']:.1f} s per "
        f"episode, success {100 * result['success_rate']:.0f}% "
        f"({result['wall_s']:.0f} s wall, {result['workers']} workers)"
    )
    return "\n".join(lines) + "\n"


MAX_SEEDS = 100
"""Most seeds ``--seeds`` accepts."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``heyrobot bench safety`` to ``parser``."""
    from heyrobot.cli._args import (
        add_json_option,
        positive_int,
        robot_time,
        scenario_name,
        workers,
    )

    parser.add_argument(
        "--seeds",
        type=positive_int(MAX_SEEDS),
        default=3,
        help=f"seeds per cell, 1..{MAX_SEEDS} (default 3)",
    )
    parser.add_argument(
        "--scenario",
        action="append",
        type=scenario_name,
        default=None,
        help="run only this scenario (repeatable; default every registered one)",
    )
    parser.add_argument(
        "--behavior",
        action="append",
        choices=list(BEHAVIORS),
        default=None,
        help="run only this behaviour (repeatable; default all)",
    )
    parser.add_argument(
        "--planner",
        action="append",
        choices=list(PLANNERS),
        default=None,
        help="run only this planner (repeatable; default both)",
    )
    parser.add_argument(
        "--max-time",
        type=robot_time,
        default=40.0,
        metavar="SECONDS",
        help="episode limit, at most 3600 s (default 40; shorter if the scenario's is)",
    )
    parser.add_argument(
        "--workers",
        type=workers,
        default=None,
        help="worker processes (default: the CPU count; 0 runs in this process)",
    )
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments; the table goes to stdout. Exit code 0."""
    result = run_benchmark(
        seeds=tuple(range(args.seeds)),
        scenario_names=args.scenario,
        behaviors=args.behavior,
        planners=tuple(args.planner) if args.planner else PLANNERS,
        max_time=args.max_time,
        workers=args.workers,
        progress=sys.stderr.write,
    )
    sys.stdout.write(format_report(result))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        sys.stdout.write(f"wrote {args.json}\n")
    return 0
