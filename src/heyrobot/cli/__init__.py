"""The ``heyrobot`` command line: ``cost``, ``demo``, ``chat``, ``bench``, ``reproduce``,
``replay`` and ``ros2``.

Each subcommand lives in its own module and imports its heavy dependencies only when it
runs, so ``heyrobot --help`` is quick.

Every option is checked when the arguments are parsed (numbers, names, specs, and output
paths: their folder must exist and be writable), so a bad argument costs one line and exit
status 2 before any work starts. An error while running is one line and exit status 1; the
traceback is printed only with ``--debug`` (or ``HEYROBOT_DEBUG=1``).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import traceback
from collections.abc import Callable, Sequence

from heyrobot.cli._args import one_line as _one_line
from heyrobot.errors import HeyRobotError

__all__ = ["DEBUG_ENV", "build_parser", "main"]

_Runner = Callable[[argparse.Namespace], int]

DEBUG_ENV = "HEYROBOT_DEBUG"
"""Environment variable that, set to 1, has errors printed with their traceback."""

_EPILOG = f"""\
exit status: 0 done; 1 the run failed (one line 'heyrobot: error: ...'); 2 bad arguments
(the usage and one line, before any work starts); 130 interrupted. Add --debug, or set
{DEBUG_ENV}=1, to see the traceback of an error."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``heyrobot`` command."""
    from heyrobot.cli._bench import register as register_bench
    from heyrobot.cli._chat import register as register_chat
    from heyrobot.cli._cost import register as register_cost
    from heyrobot.cli._demo import register as register_demo
    from heyrobot.cli._reproduce import register as register_reproduce
    from heyrobot.cli._ros2 import register as register_ros2
    from heyrobot.cli._viz import register as register_replay

    parser = argparse.ArgumentParser(
        prog="heyrobot",
        description="Talk to a mobile robot: language-model assistants reconfigure a safe MPC.",
        epilog=_EPILOG,
    )
    parser.add_argument(
        "--version", action="version", version=_version(), help="print the version and exit"
    )
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    parser.add_argument(
        "--debug",
        action="store_true",
        help=f"print the traceback of an error, not just its one line (or set {DEBUG_ENV}=1)",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    register_cost(commands)
    register_demo(commands)
    register_chat(commands)
    register_bench(commands)
    register_reproduce(commands)
    register_replay(commands)
    register_ros2(commands)
    return parser


def _version() -> str:
    """``heyrobot X.Y.Z (Python A.B.C)``: the installed distribution's version."""
    import platform
    from importlib import metadata

    import heyrobot

    try:
        version = metadata.version("heyrobot")
    except metadata.PackageNotFoundError:  # run from a source tree that is not installed
        version = heyrobot.__version__
    return f"heyrobot {version} (Python {platform.python_version()})"


def _debug_from_env() -> bool:
    return os.environ.get(DEBUG_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def _say(message: str) -> None:
    print(f"heyrobot: error: {message}", file=sys.stderr, flush=True)


def _exit_status(exc: SystemExit) -> int:
    if exc.code is None:
        return 0
    if isinstance(exc.code, int):
        return exc.code
    _say(str(exc.code))
    return 1


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``heyrobot`` command and return its exit status.

    Nothing escapes as a traceback: a bad argument is argparse's usage and one line (status
    2), a :class:`~heyrobot.errors.HeyRobotError` or an ``OSError`` while running is one line
    ``heyrobot: error: ...`` (status 1), any other exception is one line naming its type
    (status 1), and Ctrl-C is the one line ``heyrobot: interrupted`` (status 130). With
    ``--debug`` or ``HEYROBOT_DEBUG=1`` the traceback is printed before that line.

    Args:
        argv: The arguments (default: ``sys.argv[1:]``).
    """
    debug = _debug_from_env()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        debug = debug or bool(args.debug)
        level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
        root = logging.getLogger()
        before = set(root.handlers)
        logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
        from heyrobot.cli._llm import WarnOnce

        once = WarnOnce()  # a warning repeated every tick is shown once
        for handler in root.handlers:
            if handler not in before:  # only the handler made here, never a host's own
                handler.addFilter(once)
        run: _Runner = args.run
        return int(run(args))
    except SystemExit as exc:  # argparse's usage errors and --help
        return _exit_status(exc)
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print("heyrobot: interrupted", file=sys.stderr, flush=True)
        return 130
    except BrokenPipeError:
        # The reader of standard output went away (``heyrobot ... | head``): say so once and
        # keep the interpreter from failing again when it flushes standard output at exit.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        _say("standard output was closed")
        return 1
    except (HeyRobotError, OSError) as exc:
        if debug:
            traceback.print_exc()
        _say(_one_line(exc))
        return 1
    except Exception as exc:  # the last resort: one line, never a raw traceback
        if debug:
            traceback.print_exc()
        _say(
            f"unexpected {type(exc).__name__}: {_one_line(exc, 500)} "
            f"(rerun with --debug or {DEBUG_ENV}=1 for the traceback)"
        )
        return 1
