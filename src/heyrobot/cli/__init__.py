"""The ``heyrobot`` command line: ``cost``, ``demo``, ``chat``, ``bench`` and ``reproduce``.

Each subcommand lives in its own module and imports its heavy dependencies only when it
runs, so ``heyrobot --help`` is quick.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence

from heyrobot.errors import HeyRobotError

__all__ = ["build_parser", "main"]

Runner = Callable[[argparse.Namespace], int]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``heyrobot`` command."""
    from heyrobot.cli._bench import register as register_bench
    from heyrobot.cli._cost import register as register_cost
    from heyrobot.cli._demo import register as register_demo
    from heyrobot.cli._reproduce import register as register_reproduce

    parser = argparse.ArgumentParser(
        prog="heyrobot",
        description="Talk to a mobile robot: language-model assistants reconfigure a safe MPC.",
    )
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    register_cost(commands)
    register_demo(commands)
    register_bench(commands)
    register_reproduce(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``heyrobot`` command and return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    run: Runner = args.run
    try:
        return run(args)
    except HeyRobotError as exc:
        print(f"heyrobot: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("heyrobot: interrupted", file=sys.stderr)
        return 130
