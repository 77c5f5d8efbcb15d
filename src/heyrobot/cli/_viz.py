"""Live view and recordings on the command line: ``--rerun*`` options and ``heyrobot replay``."""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from heyrobot.cli._args import (
    float_in,
    input_file,
    int_in,
    output_file,
    plot_file,
    usage_errors,
)

__all__ = [
    "add_recorder_options",
    "finish_recording",
    "recorder_from",
    "register",
    "serve_until_interrupted",
]


def add_recorder_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--rerun``, ``--rerun-save FILE`` and ``--rerun-serve`` (extra ``viz``)."""
    group = parser.add_argument_group("live view and recording (needs heyrobot[viz])")
    group.add_argument("--rerun", action="store_true", help="open the Rerun viewer live")
    group.add_argument(
        "--rerun-save",
        type=output_file,
        metavar="FILE.rrd",
        help="write a Rerun recording (checked before the run)",
    )
    group.add_argument(
        "--rerun-serve",
        action="store_true",
        help="serve the web viewer on localhost (for headless machines); Ctrl-C ends it",
    )


def recorder_from(args: argparse.Namespace) -> Any:
    """The recorder the options ask for (``None`` if none), built before any work.

    A missing extra or a bad option is a usage error (one line, exit status 2).
    """
    if not (args.rerun or args.rerun_save is not None or args.rerun_serve):
        return None
    with usage_errors(args):
        from heyrobot.viz import make_recorder

        return make_recorder(rerun=args.rerun, save=args.rerun_save, serve=args.rerun_serve)


def finish_recording(recorder: Any, *, every_s: float = 0.5) -> None:
    """Close ``recorder`` (drain its queue, write its outputs), showing the progress on
    standard error while that takes more than a moment, then say where the file went."""
    if recorder is None:
        return
    closing = threading.Thread(target=recorder.close, name="heyrobot-rerun-close", daemon=True)
    started = time.monotonic()
    closing.start()
    tty = sys.stderr.isatty()
    shown = False
    while closing.is_alive():
        closing.join(every_s)
        if closing.is_alive():
            waited = time.monotonic() - started
            text = (
                f"  writing the Rerun recording: {recorder.backlog} entries left ({waited:.0f} s)"
            )
            print(
                f"\r{text}" if tty else text, end="" if tty else "\n", file=sys.stderr, flush=True
            )
            shown = True
    if shown and tty:
        print(file=sys.stderr, flush=True)
    path = getattr(recorder, "save_path", None)
    if path is not None:
        print(f"wrote {path} (open with: rerun {path})", flush=True)


@contextmanager
def serve_until_interrupted(recorder: Any) -> Iterator[None]:
    """After the body, keep a served web viewer up until Ctrl-C, then shut it down."""
    try:
        yield
    finally:
        if recorder is not None and getattr(recorder, "viewer_url", None):
            print(f"the web viewer stays up at {recorder.viewer_url}; Ctrl-C ends it", flush=True)
            try:
                while True:
                    time.sleep(1.0)
            except KeyboardInterrupt:
                pass
            finally:
                recorder.shutdown()


def register(commands: Any) -> None:
    """Add the ``replay`` subcommand."""
    from heyrobot.cli._ros2 import add_mcap_option

    parser: argparse.ArgumentParser = commands.add_parser(
        "replay",
        help="replay a saved episode in the Rerun viewer or as an animation",
        description=(
            "Replay an episode saved with Episode.save (or demo --episode FILE): in the Rerun "
            "viewer, as a Rerun recording, as an animated GIF / MP4, or as a trajectory plot."
        ),
    )
    parser.add_argument(
        "file", type=input_file, metavar="FILE", help="the episode file (.npz, a regular file)"
    )
    add_recorder_options(parser)
    out = parser.add_mutually_exclusive_group()
    out.add_argument("--gif", type=output_file, metavar="OUT.gif", help="write an animated GIF")
    out.add_argument(
        "--mp4", type=output_file, metavar="OUT.mp4", help="write an MP4 (needs ffmpeg)"
    )
    parser.add_argument(
        "--plot",
        type=plot_file,
        metavar="OUT.png",
        help="draw the trajectories (robot, people, queries) into an image (needs [plot])",
    )
    add_mcap_option(parser, "the episode")
    parser.add_argument(
        "--fps", type=float_in(0.5, 60.0), default=10.0, help="animation frames per second (10)"
    )
    parser.add_argument(
        "--max-frames", type=int_in(1, 5000), default=150, help="at most this many frames (150)"
    )
    parser.add_argument(
        "--width", type=int_in(64, 4096), default=800, help="frame width in pixels (800)"
    )
    parser.set_defaults(run=run_replay, parser=parser)


def run_replay(args: argparse.Namespace) -> int:
    """Replay ``args.file``."""
    from heyrobot.cli._ros2 import replay_to_mcap

    viewers = args.rerun or args.rerun_save or args.rerun_serve
    files = args.gif or args.mp4 or args.plot
    if not (viewers or files or getattr(args, "mcap", None)):
        with usage_errors(args):
            from heyrobot.errors import ConfigError

            raise ConfigError(
                "say where to replay: --rerun, --rerun-save, --rerun-serve, --gif, --mp4, "
                "--plot or --mcap"
            )
    wrote_mcap = replay_to_mcap(args)
    if wrote_mcap and not (viewers or files):
        return 0
    from heyrobot.viz import replay

    recorder = recorder_from(args)
    with serve_until_interrupted(recorder):
        replay(
            args.file,
            rerun=recorder if recorder is not None else False,
            gif=args.gif,
            mp4=args.mp4,
            plot=args.plot,
            fps=args.fps,
            max_frames=args.max_frames,
            width_px=args.width,
        )
        for path in (args.gif, args.mp4, args.plot):
            if path is not None:
                print(f"wrote {path}")
        finish_recording(recorder)  # closed by replay already: says where the file went
    return 0
