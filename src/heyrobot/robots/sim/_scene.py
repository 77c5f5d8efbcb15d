"""What a simulated world contains: walls, furniture, crowd groups, the robot's start and task."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError
from heyrobot.robots.sim._crowd import PedestrianFlow
from heyrobot.robots.sim._geometry import as_segments
from heyrobot.task import Task

__all__ = ["CrowdGroup", "Scene", "SuccessRule"]


SuccessRule = Literal["path_end", "goal", "follow", "none"]
"""How an episode succeeds: reach the path's end, reach the goal, end next to the person
being followed once it stopped, or never (run until the time limit)."""


@dataclass(frozen=True, kw_only=True)
class CrowdGroup:
    """A number of pedestrians sharing one flow."""

    flow: PedestrianFlow
    """Where these pedestrians start and walk."""
    count: int
    """How many pedestrians the group has."""

    def __post_init__(self) -> None:
        if not (isinstance(self.count, int) and 0 <= self.count <= 1000):
            raise ConfigError(f"CrowdGroup.count must be an integer in 0..1000, got {self.count!r}")


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A simulated world and the robot's task in it."""

    name: str = "custom"
    """Name shown in logs and pictures."""
    walls: FloatArray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    """Outer walls as segments ``(M, 2, 2)`` [m]."""
    furniture: FloatArray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    """Static obstacles (tables, shelves) as segments ``(K, 2, 2)`` [m]; lower than walls."""
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Robot start pose ``(x, y, theta)``; the robot starts at rest."""
    task: Task = field(default_factory=Task)
    """Reference path, goal and/or person to follow."""
    crowd: tuple[CrowdGroup, ...] = ()
    """Pedestrian groups; pedestrians get track ids 0, 1, ... in group order."""
    success: SuccessRule = "none"
    """When an episode counts as successful (and ends before the time limit)."""
    wall_height: float = 2.5
    """Height of the walls for the camera [m]."""
    furniture_height: float = 1.2
    """Height of the furniture for the camera [m]."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "walls", as_segments(self.walls))
        object.__setattr__(self, "furniture", as_segments(self.furniture))
        if not all(math.isfinite(value) for value in self.start):
            raise ConfigError(f"Scene.start must be finite, got {self.start}")
        if self.success == "path_end" and len(self.task.path) < 2:
            raise ConfigError("success='path_end' needs a task path with at least two points")
        if self.success == "goal" and self.task.goal is None:
            raise ConfigError("success='goal' needs a task goal")
        if self.success == "follow" and self.task.follow_id is None:
            raise ConfigError("success='follow' needs task.follow_id")
        if self.success not in ("path_end", "goal", "follow", "none"):
            raise ConfigError(
                f"Scene.success must be path_end, goal, follow or none, got {self.success!r}"
            )

    @property
    def human_count(self) -> int:
        """Total number of pedestrians."""
        return sum(group.count for group in self.crowd)

    @property
    def all_segments(self) -> FloatArray:
        """Walls followed by furniture, ``(M + K, 2, 2)``."""
        return np.concatenate([self.walls, self.furniture], axis=0)

    @property
    def target(self) -> tuple[float, float] | None:
        """The point whose reaching ends the episode (path end or goal), if any."""
        if self.success == "path_end":
            end = self.task.path[-1]
            return (float(end[0]), float(end[1]))
        if self.success == "goal" and self.task.goal is not None:
            return (float(self.task.goal[0]), float(self.task.goal[1]))
        return None
