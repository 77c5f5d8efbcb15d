"""Make the simulator pictures of docs/images: a top view of every scenario and camera views.

Usage (needs: pip install heyrobot[plot])::

    python docs/make_simulator_images.py                    # into a new temporary folder
    python docs/make_simulator_images.py --out docs/images  # regenerate the docs' pictures

A folder given without ``--out`` (``make_simulator_images.py DIR``) works too. The pictures
go into the folder named, never into the checkout unless asked; the folder is printed.

Each scenario runs for a few seconds with seed 0, the robot driven along its task by the
simple pursuit controller of the simulator benchmark (no MPC), so the pictures show the
pedestrians' trails and the robot's.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from heyrobot.cli._bench.sim import pursuit_command
from heyrobot.robots.sim import SimRobot, encode_png, plot_top_view
from heyrobot.scenarios import make, names

SECONDS = {"corridor": 8.0, "open_crowd": 8.0, "crossing": 8.0, "follow": 14.0, "goal": 8.0}


def run(robot: SimRobot, seconds: float) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Drive for ``seconds``; return the robot's trail and each person's trail."""
    obs = robot.reset()
    robot_trail = [(obs.robot.x, obs.robot.y)]
    trails: dict[int, list[tuple[float, float]]] = {}
    for _ in range(round(seconds / robot.dt)):
        for person in obs.humans:
            trails.setdefault(person.id, []).append((person.x, person.y))
        obs = robot.step(pursuit_command(obs, robot.scene.task))
        robot_trail.append((obs.robot.x, obs.robot.y))
    return np.array(robot_trail), {k: np.array(v) for k, v in trails.items()}


def save_camera(robot: SimRobot, path: Path, scale: int = 3) -> None:
    """Write the camera view, enlarged ``scale`` times (nearest neighbour), as PNG."""
    image = robot.capture_image()
    big = np.repeat(np.repeat(image, scale, axis=0), scale, axis=1)
    path.write_bytes(encode_png(big))


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name in names():
        robot = make(name, seed=0)
        robot_trail, trails = run(robot, SECONDS.get(name, 8.0))
        ax = plot_top_view(robot, robot_trail=robot_trail, human_trails=trails)
        ax.figure.savefig(out / f"scenario_{name}.png")
        save_camera(robot, out / f"camera_{name}.png")
        print("wrote", out / f"scenario_{name}.png", "and", out / f"camera_{name}.png")  # noqa: T201

    # The three situations of the paper's camera experiment, seen from the robot.
    empty = make("corridor", seed=0, humans=0)
    empty.reset()
    save_camera(empty, out / "camera_corridor_empty.png")
    crowded = make("corridor", seed=0, humans=16)
    crowded.reset()
    for _ in range(20):
        crowded.step(pursuit_command(crowded.observe(), crowded.scene.task, speed=0.5))
    save_camera(crowded, out / "camera_corridor_crowded.png")
    open_space = make("open_crowd", seed=0, humans=30)
    obs = open_space.reset()
    for _ in range(25):
        obs = open_space.step(pursuit_command(obs, open_space.scene.task, speed=1.0))
    save_camera(open_space, out / "camera_open_crowd_dense.png")
    print("wrote the camera views: empty corridor, crowded corridor, open crowd")  # noqa: T201


def parse_out(argv: list[str] | None = None) -> Path:
    """The output folder: ``--out DIR`` or ``DIR``; by default a new temporary folder."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", type=Path, help="the output folder (as --out)")
    parser.add_argument("--out", type=Path, help="the output folder, e.g. docs/images")
    args = parser.parse_args(argv)
    if args.folder is not None and args.out is not None:
        parser.error("give the output folder once: --out DIR or DIR")
    chosen = args.out if args.out is not None else args.folder
    return chosen if chosen is not None else Path(tempfile.mkdtemp(prefix="heyrobot-images-"))


if __name__ == "__main__":
    target = parse_out()
    main(target)
    print(f"pictures in {target}")  # noqa: T201
