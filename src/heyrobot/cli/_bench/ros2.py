"""``heyrobot bench ros2``: what the ROS 2 bridge costs (see
:func:`heyrobot.robots.ros2.bench_bridge`): per tick on the control thread, the node's
publisher, odometry-in to command-out latency across processes over loopback DDS, and maps."""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``heyrobot bench ros2`` to ``parser``."""
    from heyrobot.cli._args import float_in, int_in

    parser.add_argument("--seconds", type=float_in(3.0, 600.0), default=15.0, help="run time (15)")
    parser.add_argument(
        "--map-m", type=float_in(12.0, 200.0), default=60.0, help="office map side [m] (60)"
    )
    parser.add_argument("--people", type=int_in(0, 50), default=4, help="walkers (4)")


def run(args: argparse.Namespace, write: Callable[[str], Any] | None = None) -> int:
    """Run the benchmark and print the figures."""
    from heyrobot.cli._args import usage_errors

    with usage_errors(args):  # a missing extra is one line and status 2
        from heyrobot.robots.ros2 import bench_bridge, bench_maps

    out = write if write is not None else sys.stdout.write
    r = bench_bridge(seconds=args.seconds, map_m=args.map_m, people=args.people)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    lines = [
        f"heyrobot bench ros2: {r['ticks']} ticks ({r['ticks_moving']} moving), "
        f"{args.map_m:g} m office map ({r['map_segments']} wall segments), "
        f"{args.people} walkers; Python {platform.python_version()}, load {load:.2f}",
        f"  bridge per tick, control thread: median {r['control_thread_ms_median']:.3f} ms, "
        f"p99 {r['control_thread_ms_p99']:.3f} ms (target 1 ms median)",
        f"    of which Ros2Robot.step without its wait: median {r['bridge_ms_median']:.3f} ms, "
        f"p99 {r['bridge_ms_p99']:.3f} ms; Ros2Node.tick: median {r['node_tick_ms_median']:.3f} ms",
        f"  publisher thread per frame (plan, markers, status): median "
        f"{r['publisher_ms_median']:.3f} ms, p99 {r['publisher_ms_p99']:.3f} ms",
        f"  odometry in -> command out across processes: median {r['latency_ms_median']:.2f} ms, "
        f"p99 {r['latency_ms_p99']:.2f} ms over {r['latency_samples']} ticks; target: the MPC "
        f"step + 2 ms, {r['solve_ms_median'] + 2.0:.2f} ms here",
        f"    (the first {r['warmup_ticks']} answers, the node's start-up, left out: their maximum "
        f"{r['startup_ms_max']:.1f} ms)",
        f"    the node's own odometry-to-command time (prediction, corridor, solve, bridge): "
        f"median {r['reaction_ms_median']:.2f} ms, p99 {r['reaction_ms_p99']:.2f} ms; the solve "
        f"alone: median {r['solve_ms_median']:.2f} ms",
        "  maps (conversion off the control thread; per-tick query within 6 m, 64 nearest):",
    ]
    for row in bench_maps():
        lines.append(
            f"    {row['size_m']:5.0f} m: {row['cells']:11.0f} cells, {row['segments']:6.0f} "
            f"segments, conversion {row['convert_s']:.2f} s, query median "
            f"{row['query_ms_median']:.3f} ms"
        )
    out("\n".join(lines) + "\n")
    return 0
