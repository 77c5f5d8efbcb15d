"""What a controller takes from the task and the scene at start: the starting behaviour of
a task, and the workspace costs are checked over.
"""

from __future__ import annotations

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.costs import Behavior, CostLimits, follow_spec
from heyrobot.robots import Observation
from heyrobot.task import Task

__all__ = [
    "WORKSPACE_MARGIN_M",
    "carry_over",
    "initial_behavior",
    "scene_limits",
    "scene_points",
]

WORKSPACE_MARGIN_M = 5.0
"""How far beyond the scene (start, path, goal, walls) costs are checked to be defined [m]."""


def initial_behavior(task: Task, limits: CostLimits) -> Behavior:
    """The behaviour a task starts with (by :attr:`~heyrobot.task.Task.kind`): following a
    person, the path, or the goal; a task with none of them gets the goal behaviour (the
    :class:`~heyrobot.control.TickPlanner` holds the robot still until there is a task)."""
    kind = task.kind
    if kind == "follow":
        return Behavior.from_spec(follow_spec(limits=limits), limits=limits)
    if kind == "path":
        return Behavior.default("path", limits=limits)
    return Behavior.default("goal", limits=limits)


def carry_over(new: Behavior, old: Behavior) -> Behavior:
    """``new`` with what the user asked of ``old`` that still applies: the rating of every
    term of ``new`` whose template ``old`` has too (the speed and smoothness terms, say),
    and the value of every parameter both declare (``v_ref``: "drive slowly" still holds
    when a goal replaces the path)."""
    rated = {term.template: old.ratings[term.name] for term in old.spec.terms if term.template}
    ratings = {
        term.name: rated[term.template]
        for term in new.spec.terms
        if term.template is not None and term.template in rated
    }
    params = {name: value for name, value in old.params.items() if name in new.params}
    return new.with_ratings(ratings).with_params(params)


def scene_points(
    obs: Observation | None,
    extent: tuple[float, float, float, float] | None = None,
    task: Task | None = None,
) -> FloatArray:
    """The scene's extent as points: robot start and wall ends seen in ``obs`` (if given),
    the task's path way-points and goal, and the corners of the robot's declared
    ``extent`` (its whole world)."""
    parts = [np.zeros((0, 2))]
    if obs is not None:
        parts += [
            np.array([[obs.robot.x, obs.robot.y]], dtype=float),
            np.asarray(obs.obstacles, dtype=float).reshape(-1, 2),
        ]
    if task is not None:
        parts.append(np.asarray(task.path, dtype=float).reshape(-1, 2))
        if task.goal is not None:
            parts.append(np.array([task.goal], dtype=float))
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
    task: Task | None = None,
) -> CostLimits:
    """``limits`` with the workspace costs are validated over: the scene (:func:`scene_points`)
    plus :data:`WORKSPACE_MARGIN_M`, not a fixed box (a cost undefined anywhere in it is
    refused before it can reach the solver)."""
    points = scene_points(obs, extent, task)
    if not len(points):
        return limits
    return limits.with_workspace_around(points, margin=WORKSPACE_MARGIN_M)
