"""``heyrobot bench sim``: time one simulation step of :class:`~heyrobot.robots.sim.SimRobot`.

The robot is driven along its scenario's path by a simple pursuit controller
(:func:`pursuit_command`, no MPC) so the timing covers a moving robot among pedestrians; the
episode restarts whenever it ends. Each ``step`` is timed on its own with
``time.perf_counter``; the report gives the median (``step_ms_median``), the 95th percentile
and the minimum, the time spent in the shared unicycle model alone, and the camera's
rendering time.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from heyrobot.errors import ConfigError
from heyrobot.robots import Command, Observation
from heyrobot.scenarios import make, names
from heyrobot.task import Task

__all__ = ["add_arguments", "measure", "pursuit_command", "run"]


def pursuit_command(
    observation: Observation,
    task: Task,
    *,
    speed: float = 1.5,
    lookahead: float = 2.0,
    max_accel: float = 1.0,
    max_omega: float = 1.5,
) -> Command:
    """A pure-pursuit command towards the task: along the path, to the goal or the person.

    Args:
        observation: The current observation.
        task: What to drive to (the path, the goal or the person to follow).
        speed: Cruise speed [m/s].
        lookahead: Distance ahead on the path to aim at [m].
        max_accel: Acceleration magnitude bound [m/s^2].
        max_omega: Angular speed bound [rad/s].

    Returns:
        The command (zero if the task names nothing to drive to).
    """
    robot = observation.robot
    here = np.array([robot.x, robot.y])
    aim: np.ndarray | None = None
    target_speed = speed
    if task.follow_id is not None:
        person = next((h for h in observation.humans if h.id == task.follow_id), None)
        if person is not None:
            aim = np.array([person.x, person.y])
            gap = float(np.hypot(*(aim - here)))
            target_speed = min(speed, max(0.0, gap - 1.5))
    elif len(task.path) >= 2:
        path = task.path
        nearest = int(np.argmin(np.hypot(*(path - here).T)))
        ahead = np.hypot(*(path[nearest:] - here).T)
        beyond = np.flatnonzero(ahead >= lookahead)
        aim = path[nearest + int(beyond[0])] if beyond.size else path[-1]
    elif task.goal is not None:
        aim = np.array(task.goal)
        target_speed = min(speed, float(np.hypot(*(aim - here))))
    if aim is None:
        return Command(a=-max_accel if robot.v > 0.0 else 0.0, omega=0.0)
    heading = math.atan2(aim[1] - here[1], aim[0] - here[0])
    error = (heading - robot.theta + math.pi) % (2.0 * math.pi) - math.pi
    if abs(error) > 1.0:
        target_speed = min(target_speed, 0.3)
    a = max(-max_accel, min(max_accel, 2.0 * (target_speed - robot.v)))
    omega = max(-max_omega, min(max_omega, 2.0 * error))
    return Command(a=a, omega=omega)


def measure(
    *, scenario: str = "corridor", humans: int = 30, steps: int = 2000, seed: int = 0
) -> dict[str, Any]:
    """Time ``steps`` simulation steps and return the figures (milliseconds).

    Raises:
        ConfigError: If ``steps`` is not positive.
        ScenarioError: For an unknown scenario or an invalid human count.
    """
    if steps < 1:
        raise ConfigError(f"steps must be positive, got {steps}")
    robot = make(scenario, seed=seed, humans=humans)
    obs = robot.reset()
    for _ in range(50):  # warm-up
        obs = robot.step(pursuit_command(obs, robot.scene.task))
    samples = np.empty(steps)
    episodes = 1
    for k in range(steps):
        command = pursuit_command(obs, robot.scene.task)
        start = time.perf_counter()
        obs = robot.step(command)
        samples[k] = time.perf_counter() - start
        if robot.done:
            obs = robot.reset()
            episodes += 1

    x = obs.robot.as_array()
    u = np.array([0.5, 0.1])
    model_samples = np.empty(min(steps, 1000))
    for k in range(model_samples.size):
        start = time.perf_counter()
        robot.model.step(x, u, robot.dt)
        model_samples[k] = time.perf_counter() - start

    capture = np.empty(20)
    for k in range(capture.size):
        start = time.perf_counter()
        robot.capture_image()
        capture[k] = time.perf_counter() - start
    image = robot.capture_image()
    robot.close()

    ms = samples * 1e3
    return {
        "scenario": scenario,
        "humans": humans,
        "steps": steps,
        "episodes": episodes,
        "dt": robot.dt,
        "step_ms_median": float(np.median(ms)),
        "step_ms_p95": float(np.percentile(ms, 95)),
        "step_ms_min": float(ms.min()),
        "step_ms_mean": float(ms.mean()),
        "model_step_ms_median": float(np.median(model_samples) * 1e3),
        "capture_ms_median": float(np.median(capture) * 1e3),
        "image_shape": list(image.shape),
        "realtime_factor": float(robot.dt / np.median(samples)),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


MAX_HUMANS = 500
"""Most pedestrians ``--humans`` accepts (the scenarios' own limit)."""
MAX_STEPS = 1_000_000
"""Most timed steps ``--steps`` accepts."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``heyrobot bench sim`` to ``parser``."""
    from heyrobot.cli._args import (
        add_json_option,
        non_negative_int,
        positive_int,
        seed,
    )

    parser.add_argument(
        "--humans",
        type=non_negative_int(MAX_HUMANS),
        default=30,
        help=f"number of pedestrians, 0..{MAX_HUMANS} (30)",
    )
    parser.add_argument(
        "--scenario", default="corridor", choices=names(), help="scenario to run (corridor)"
    )
    parser.add_argument(
        "--steps",
        type=positive_int(MAX_STEPS),
        default=2000,
        help=f"timed steps, 1..{MAX_STEPS} (2000)",
    )
    parser.add_argument("--seed", type=seed, default=0, help="scenario seed (0)")
    add_json_option(parser)


def run(args: argparse.Namespace, write: Callable[[str], Any] | None = None) -> int:
    """Run the benchmark described by ``args`` and report it.

    Args:
        args: Parsed options (see :func:`add_arguments`).
        write: Where the text report goes (default: standard output).

    Returns:
        The exit status, 0.
    """
    out = write if write is not None else sys.stdout.write
    result = measure(scenario=args.scenario, humans=args.humans, steps=args.steps, seed=args.seed)
    lines = [
        f"SimRobot.step, scenario {result['scenario']}, {result['humans']} pedestrians, "
        f"{result['steps']} steps ({result['episodes']} episodes)",
        f"  step     median {result['step_ms_median']:.3f} ms   p95 {result['step_ms_p95']:.3f} ms"
        f"   min {result['step_ms_min']:.3f} ms   ({result['realtime_factor']:.0f}x real time)",
        f"  of which UnicycleModel.step  median {result['model_step_ms_median']:.3f} ms",
        f"  capture_image {result['image_shape'][1]}x{result['image_shape'][0]}"
        f"  median {result['capture_ms_median']:.2f} ms",
    ]
    out("\n".join(lines) + "\n")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        out(f"wrote {args.json}\n")
    return 0
