"""Plot the robot's and the people's trajectories of an episode (needs heyrobot[plot]).

    python examples/plot_trajectories.py                 # into a new temporary folder
    python examples/plot_trajectories.py --out plots     # plots/trajectories.png
    python examples/plot_trajectories.py runs.png        # that file

Nothing is written into the checkout unless asked; the path written is printed.
"""

import argparse
import tempfile
from pathlib import Path

from heyrobot import Navigator, scenarios
from heyrobot.plotting import plot_episodes


def main(out: Path) -> None:
    episodes = []
    for seed in (0, 1, 2):
        with Navigator(scenarios.make("corridor", seed=seed), seed=seed) as nav:
            episodes.append(nav.run(max_time=30.0))
    plot_episodes(episodes, out, title="Follow the reference path: three runs")
    print(f"saved {out}")


def target(argv: list[str] | None = None) -> Path:
    """The picture to write: FILE, ``--out DIR``/trajectories.png, or one in a temporary
    folder."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?", type=Path, help="the picture to write (.png, .pdf)")
    parser.add_argument("--out", type=Path, help="a folder for trajectories.png")
    args = parser.parse_args(argv)
    if args.file is not None and args.out is not None:
        parser.error("give a file or --out DIR, not both")
    if args.file is not None:
        return Path(args.file)
    folder = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="heyrobot-"))
    folder.mkdir(parents=True, exist_ok=True)
    return folder / "trajectories.png"


if __name__ == "__main__":
    main(target())
