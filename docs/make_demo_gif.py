"""Make the README's animation: ``heyrobot demo`` in the corridor, saved and replayed as a GIF.

Run from the repository root (needs the extras ``plot`` and ``viz``)::

    python docs/make_demo_gif.py                       # into a new temporary folder
    python docs/make_demo_gif.py --out docs/demo.gif   # regenerate the README's animation
    python docs/make_demo_gif.py --out /tmp/x.gif --max-time 4 --max-frames 8   # quick check

The run is the demo's: the corridor (seed 0, offline stub language model), "Drive carefully."
asked at 2 s and "Now drive quickly." at 9 s. The episode is written with
``Episode.save`` and the GIF made from the file with ``heyrobot.viz.replay``, so the picture
also shows that a saved episode replays.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

QUERIES = (("Drive carefully.", 2.0), ("Now drive quickly.", 9.0))


def make(out: Path, *, max_time: float, max_frames: int, width: int, fps: float) -> Path:
    """Run the demo, save the episode, replay it to ``out``; return ``out``."""
    from heyrobot import Navigator, scenarios
    from heyrobot.navigator import NavigatorConfig
    from heyrobot.viz import replay

    robot = scenarios.make("corridor", seed=0)
    with Navigator(robot, config=NavigatorConfig(clock="simulated"), seed=0) as nav:
        for text, at in QUERIES:
            if at < max_time:
                nav.schedule(text, at=at)
        episode = nav.run(max_time=max_time)
    with tempfile.TemporaryDirectory() as folder:
        saved = Path(folder) / "demo.episode.npz"
        episode.save(saved)
        replay(
            saved,
            gif=out,
            fps=fps,
            max_frames=max_frames,
            width_px=width,
            title="heyrobot demo: corridor, two spoken requests",
        )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="the GIF to write (docs/demo.gif to regenerate the README's); default: demo.gif "
        "in a new temporary folder",
    )
    parser.add_argument("--max-time", type=float, default=20.0, help="robot time [s]")
    parser.add_argument("--max-frames", type=int, default=70)
    parser.add_argument("--width", type=int, default=720, help="frame width [px]")
    parser.add_argument("--fps", type=float, default=8.0)
    args = parser.parse_args(argv)
    out = args.out
    if out is None:
        out = Path(tempfile.mkdtemp(prefix="heyrobot-demo-")) / "demo.gif"
    path = make(
        out, max_time=args.max_time, max_frames=args.max_frames, width=args.width, fps=args.fps
    )
    sys.stdout.write(f"wrote {path}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
