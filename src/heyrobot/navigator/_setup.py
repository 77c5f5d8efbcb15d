"""What the :class:`~heyrobot.navigator.Navigator` takes from the robot and the scene at start.

The robot's :class:`~heyrobot.robots.RobotMetadata` (read with
:func:`~heyrobot.robots.robot_metadata`) says which clock it runs on, whether it paces
itself, its limits and whether it can tell that a task is over: the navigator reads the
declaration and never probes the backend's attributes or class.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.costs import Behavior, CostLimits, follow_spec
from heyrobot.robots import Observation, RobotInterface, RobotMetadata

__all__ = [
    "WORKSPACE_MARGIN_M",
    "done_flag",
    "initial_behavior",
    "scene_points",
    "success_flag",
]

WORKSPACE_MARGIN_M = 5.0
"""How far beyond the scene (start, path, goal, walls) costs are checked to be defined [m]."""


def initial_behavior(obs: Observation, limits: CostLimits) -> Behavior:
    """The behaviour a task starts with: following, the path, or the goal."""
    task = obs.task
    if task.follow_id is not None:
        return Behavior.from_spec(follow_spec(limits=limits), limits=limits)
    if len(task.path) >= 2:
        return Behavior.default("path", limits=limits)
    if task.goal is not None:
        return Behavior.default("goal", limits=limits)
    return Behavior.default("path", limits=limits)


def scene_points(
    obs: Observation, extent: tuple[float, float, float, float] | None = None
) -> FloatArray:
    """The scene's extent as points: robot start, path way-points, goal and wall ends seen
    in ``obs``, and the corners of the robot's declared ``extent`` (its whole world)."""
    parts = [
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


def done_flag(robot: RobotInterface, metadata: RobotMetadata) -> Callable[[], bool] | None:
    """``robot.done`` as a function when the robot declares it reports it, else ``None``."""
    if not metadata.reports_done:
        return None
    return lambda: bool(getattr(robot, "done"))  # noqa: B009 (declared, not probed)


def success_flag(robot: RobotInterface, metadata: RobotMetadata) -> Callable[[], bool] | None:
    """``robot.success`` as a function when the robot declares it reports it, else ``None``."""
    if not metadata.reports_done:
        return None
    return lambda: bool(getattr(robot, "success"))  # noqa: B009 (declared, not probed)
