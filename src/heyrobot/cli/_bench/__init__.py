"""``heyrobot bench ...``: benchmarks that print numbers (and optionally write JSON).

Each module here is one benchmark with ``add_arguments`` and ``run``; :func:`register` adds
them to the command line. They are commands, not library API.
"""

from __future__ import annotations

import argparse
from typing import Any

from heyrobot.cli._args import float_in, planner_factory, usage_errors


def register(commands: Any) -> None:
    """Add the ``bench`` subcommand and its benchmarks."""
    from heyrobot.cli._bench import (
        assistants,
        episode,
        loop,
        mpc,
        realtime,
        ros2,
        safety,
        sim,
        tmpc,
        viewer,
    )

    parser: argparse.ArgumentParser = commands.add_parser(
        "bench", help="run a benchmark on this machine and print the figures"
    )
    benches = parser.add_subparsers(dest="bench", metavar="BENCH", required=True)
    viz = benches.add_parser(
        "viz",
        help="cost of recording for the live view, per tick on the control thread (needs [viz])",
        description="Recording cost per tick on the control thread (target: 1 ms median).",
    )
    viz.add_argument("--max-time", type=float_in(1.0, 600.0), default=20.0, help="robot time (20)")
    viz.add_argument("--planner", choices=("single", "tmpc"), default="single")
    viz.add_argument("--clock", choices=("simulated", "wall"), default="simulated")
    viz.set_defaults(run=_run_viz_bench, parser=viz)
    for name, module, text in (
        ("mpc", mpc, "closed-loop MPC in a 40 m corridor with pedestrians"),
        ("tmpc", tmpc, "single MPC against topology-guided MPC on the same seeded scenarios"),
        (
            "realtime",
            realtime,
            "the planner's time per tick at the paper's settings, slow ticks by phase",
        ),
        ("sim", sim, "simulator step time with a crowd"),
        ("assistants", assistants, "assistant pipeline: wall time and round trips per route"),
        ("loop", loop, "wall-clock tick gaps while the worker parses hostile answers or rebuilds"),
        ("episode", episode, "saving and loading an episode file: time and peak memory"),
        (
            "viewer",
            viewer,
            "the served Rerun web viewer in headless Chromium: load time, live lag (needs [viz])",
        ),
        (
            "safety",
            safety,
            "contacts the robot causes: scenarios x behaviours (a hostile cost too) x planners",
        ),
        (
            "ros2",
            ros2,
            "ROS 2 bridge: cost per tick, odometry-to-command latency across processes, maps",
        ),
    ):
        sub = benches.add_parser(name, help=text, description=text)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)


def _run_viz_bench(args: argparse.Namespace) -> int:
    with usage_errors(args):  # a missing extra is one line and status 2
        from heyrobot.viz import bench_recorder
    result = bench_recorder(
        max_time=args.max_time, planner=planner_factory(args.planner), clock=args.clock
    )
    print(result.format())
    return 0
