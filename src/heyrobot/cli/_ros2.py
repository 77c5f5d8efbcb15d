"""``heyrobot ros2``: run the navigator as a ROS 2 node (extra ``ros2``)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from pathlib import Path
from types import FrameType
from typing import Any

from heyrobot.cli._args import int_in, output_file, planner_factory, positive_float, usage_errors
from heyrobot.cli._llm import add_llm_options, open_llm

__all__ = [
    "add_mcap_option",
    "check_mcap_option",
    "register",
    "replay_to_mcap",
    "run_ros2",
    "write_mcap",
]

MAX_RUN_S = 7 * 24 * 3600.0
"""Longest ``--max-time`` [s]."""


_KEEP_TICKS = 6000
"""Ticks a ``heyrobot ros2`` node keeps in memory (10 minutes at 10 Hz)."""


def register(commands: Any) -> None:
    """Add the ``ros2`` subcommand."""
    parser: argparse.ArgumentParser = commands.add_parser(
        "ros2",
        help="run the navigator as a ROS 2 node over DDS (needs heyrobot[ros2])",
        description=(
            "Drive a ROS 2 robot: odometry, people, a goal (/goal_pose) or a path (/plan) and "
            "a map (/map) in; /cmd_vel, the plan, markers and the status out; requests in "
            "natural language on /heyrobot/query, answered on /heyrobot/query_result. One "
            "line per request and fault; Ctrl-C stops the robot and the node. See docs/ros2.md."
        ),
    )
    parser.add_argument(
        "--params",
        type=Path,
        metavar="FILE.yaml",
        help="parameter file as Nav2 users write it (heyrobot: ros__parameters: ...)",
    )
    add_llm_options(parser)
    parser.add_argument(
        "--planner",
        choices=("single", "tmpc"),
        default="single",
        help="one MPC, or the topology-guided MPC",
    )
    parser.add_argument(
        "--domain-id",
        type=int_in(0, 232),
        metavar="N",
        help="the DDS domain (default $ROS_DOMAIN_ID, else 0)",
    )
    add_mcap_option(parser, "the run (as it happens)")
    parser.add_argument(
        "--max-time",
        type=positive_float(MAX_RUN_S),
        metavar="SECONDS",
        help="stop after this long (default: until Ctrl-C)",
    )
    parser.set_defaults(run=run_ros2, parser=parser)


def add_mcap_option(parser: argparse.ArgumentParser, what: str) -> None:
    """Add ``--mcap FILE.mcap`` (needs ``mcap``: extra ``ros2``)."""
    parser.add_argument(
        "--mcap",
        type=output_file,
        metavar="OUT.mcap",
        help=f"write {what} as an MCAP file of ROS 2 messages (Foxglove, ros2 bag; needs [ros2])",
    )


def check_mcap_option(args: argparse.Namespace) -> None:
    """With ``--mcap``, fail now (usage error) if MCAP files cannot be written."""
    if getattr(args, "mcap", None) is not None:
        with usage_errors(args):
            from heyrobot.robots.ros2 import check_mcap

            check_mcap()


def write_mcap(args: argparse.Namespace, episode: Any) -> bool:
    """Write ``episode`` to ``--mcap`` if given; whether it was."""
    if getattr(args, "mcap", None) is None:
        return False
    from heyrobot.robots.ros2 import episode_to_mcap

    count = episode_to_mcap(episode, args.mcap)
    print(f"{count} ROS 2 messages written to {args.mcap}", flush=True)
    return True


def replay_to_mcap(args: argparse.Namespace) -> bool:
    """``heyrobot replay FILE.npz --mcap OUT.mcap``: convert the episode; whether asked."""
    if getattr(args, "mcap", None) is None:
        return False
    check_mcap_option(args)
    from heyrobot.navigator import Episode

    return write_mcap(args, Episode.load(args.file))


def _say(line: str) -> None:
    print(line, flush=True)


def run_ros2(args: argparse.Namespace) -> int:
    """Run the node until Ctrl-C (or SIGTERM, or ``--max-time``)."""
    with usage_errors(args):
        from heyrobot.robots.ros2 import (
            Ros2Node,
            Ros2Robot,
            Ros2Settings,
            domain_from_env,
            load_params,
        )

        settings = Ros2Settings() if args.params is None else load_params(args.params)
        domain = args.domain_id if args.domain_id is not None else domain_from_env()
        llm = open_llm(args)
    check_mcap_option(args)
    from heyrobot._heap import frozen_heap
    from heyrobot.costs import Behavior, CostLimits
    from heyrobot.mpc import MPCConfig
    from heyrobot.navigator import Navigator, NavigatorConfig

    stop = threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        robot = Ros2Robot(settings, domain_id=domain)
        t = settings.topics
        _say(
            f"heyrobot ros2: domain {domain}, fixed frame {settings.fixed_frame!r}, "
            f"{settings.control_rate_hz:g} Hz, llm {args.llm!r}; waiting for odometry on {t.odom}"
        )
        from heyrobot.robots.ros2 import McapRecorder

        recorder = (
            None
            if args.mcap is None
            else McapRecorder(
                args.mcap,
                frame=settings.fixed_frame,
                base_frame=settings.base_frame,
                clock="wall",
                target=lambda: robot.task.target,
            )
        )
        node = Ros2Node(robot, record=recorder, report=_say)
        try:
            mpc = MPCConfig(limits=settings.limits)
            limits = CostLimits.from_unicycle(
                settings.limits, clearance=mpc.robot_radius + mpc.human_radius
            )
            nav = Navigator(
                robot,
                llm=llm,
                mpc=mpc,
                # A node runs for hours: the episode keeps the last 10 minutes of ticks.
                config=NavigatorConfig(clock="wall", keep_ticks=_KEEP_TICKS),
                recorder=node,
                planner=planner_factory(args.planner),
                behavior=Behavior.default(settings.behavior, limits=limits),
            )
        except BaseException:
            node.close()
            robot.close()
            raise
        with nav:
            node.bind(nav)
            _say(
                f"ready: goals on {t.goal or '(off)'}, paths on {t.path or '(off)'}, "
                f"requests on {t.query}; commands on {t.cmd_vel}"
            )
            started = time.monotonic()
            deadline = None if args.max_time is None else started + float(args.max_time)
            # What is built by now lives as long as the node (unfrozen, one collection took
            # 22 ms of a tick in `heyrobot bench ros2`).
            with frozen_heap():
                nav.run(
                    until=lambda _: (
                        stop.is_set() or (deadline is not None and time.monotonic() >= deadline)
                    )
                )
            ticks = len(nav.episode().ticks)
        _say(
            f"stopped after {time.monotonic() - started:.1f} s, {ticks} ticks; zero velocity "
            f"published on {t.cmd_vel}"
            + (f"; recording in {args.mcap}" if args.mcap is not None else "")
        )
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    sys.stdout.flush()
    return 0
