"""Plot the robot's and the people's trajectories of an episode (needs heyrobot[plot])."""

import sys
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


if __name__ == "__main__":
    default = Path(tempfile.gettempdir()) / "heyrobot.png"
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else default
    main(target)
