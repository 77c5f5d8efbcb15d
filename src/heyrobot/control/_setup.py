"""What the :class:`~heyrobot.navigator.Navigator` takes from the robot and the scene at start.

The robot's :class:`~heyrobot.robots.RobotMetadata` (read with
:func:`~heyrobot.robots.robot_metadata`) says which clock it runs on, whether it paces
itself, its limits and whether it can tell that a task is over: the navigator reads the
declaration and never probes the backend's attributes or class.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.costs import Behavior, CostLimits, follow_spec
from heyrobot.robots import Observation, RobotInterface, RobotMetadata, TaskContext

__all__ = [
    "WORKSPACE_MARGIN_M",
    "initial_behavior",
    "scene_limits",
    "scene_points",
    "task_flag",
]

WORKSPACE_MARGIN_M = 5.0
"""How far beyond the scene (start, path, goal, walls) costs are checked to be defined [m]."""


def initial_behavior(task: TaskContext, limits: CostLimits) -> Behavior:
    """The behaviour a task starts with: following, the path, or the goal."""
    if task.follow_id is not None:
        return Behavior.from_spec(follow_spec(limits=limits), limits=limits)
    if len(task.path) >= 2:
        return Behavior.default("path", limits=limits)
    if task.goal is not None:
        return Behavior.default("goal", limits=limits)
    return Behavior.default("path", limits=limits)


def scene_points(
    obs: Observation | None, extent: tuple[float, float, float, float] | None = None
) -> FloatArray:
    """The scene's extent as points: robot start, path way-points, goal and wall ends seen
    in ``obs`` (if given), and the corners of the robot's declared ``extent`` (its whole
    world)."""
    parts = [np.zeros((0, 2))]
    if obs is not None:
        parts += [
            np.array([[obs.robot.x, obs.robot.y]], dtype=float),
            np.asarray(obs.task.path, dtype=float).reshape(-1, 2),
            np.asarray(obs.obstacles, dtype=float).reshape(-1, 2),
        ]
        if obs.task.goal is not None:
            parts.append(np.array([obs.task.goal], dtype=float))
    if extent is not None:
        x_min, y_min, x_max, y_max = extent
        parts.append(np.array([[x_min, y_min], [x_max, y_max]], dtype=float))
    points = np.vstack(parts)
    finite: FloatArray = points[np.all(np.isfinite(points), axis=1)]
    return finite


def scene_limits(
    limits: CostLimits,
    obs: Observation | None,
    extent: tuple[float, float, float, float] | None,
) -> CostLimits:
    """``limits`` with the workspace costs are validated over: the scene (:func:`scene_points`)
    plus :data:`WORKSPACE_MARGIN_M`, not a fixed box (a cost undefined anywhere in it is
    refused before it can reach the solver)."""
    points = scene_points(obs, extent)
    if not len(points):
        return limits
    return limits.with_workspace_around(points, margin=WORKSPACE_MARGIN_M)


def task_flag(
    robot: RobotInterface, metadata: RobotMetadata, name: Literal["done", "success"]
) -> Callable[[], bool] | None:
    """``robot.done`` or ``robot.success`` as a function when the robot declares it reports
    them (``RobotMetadata.reports_done``), else ``None``."""
    if not metadata.reports_done:
        return None
    return lambda: bool(getattr(robot, name))
