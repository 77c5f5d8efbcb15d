"""Pedestrian flows: where people start, where they walk and how they re-enter.

- :class:`StreamFlow`: people walk along an axis between two ends (both ways by default) and
  re-enter at the end they started from when they arrive, which keeps the density constant.
- :class:`RegionFlow`: people wander between random points of a rectangle, avoiding keep-out
  boxes (furniture).
- :class:`RouteFlow`: one person walks a fixed route of way-points and stops at the last one
  (the person to follow).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from heyrobot.errors import ConfigError
from heyrobot.robots.sim._crowd import Leg

__all__ = ["RegionFlow", "RouteFlow", "StreamFlow"]


def _speed(rng: np.random.Generator, mean: float, std: float) -> float:
    return float(np.clip(rng.normal(mean, std), 0.5 * mean, 1.5 * mean))


def _check_speed(owner: str, mean: float, std: float) -> None:
    if not (math.isfinite(mean) and mean > 0.0):
        raise ConfigError(f"{owner}.speed_mean must be a positive speed in m/s, got {mean!r}")
    if not (math.isfinite(std) and std >= 0.0):
        raise ConfigError(f"{owner}.speed_std must be >= 0, got {std!r}")


@dataclass(frozen=True, kw_only=True)
class StreamFlow:
    """People walking along ``axis`` between two ends inside a lateral band."""

    axis: Literal["x", "y"] = "x"
    """Axis along which people walk."""
    ends: tuple[float, float]
    """Coordinates along ``axis`` of the two ends, lowest first [m]."""
    band: tuple[float, float]
    """Lowest and highest lateral coordinate people use [m]."""
    directions: Literal["both", "forward", "backward"] = "both"
    """Walk towards the higher end (forward), the lower end (backward) or either."""
    entry_depth: float = 1.5
    """Re-entering people appear within this distance inside their end [m]."""
    speed_mean: float = 1.2
    """Mean desired speed [m/s]."""
    speed_std: float = 0.2
    """Standard deviation of the desired speed [m/s]."""

    def __post_init__(self) -> None:
        if not self.ends[0] < self.ends[1]:
            raise ConfigError(f"StreamFlow.ends must be increasing, got {self.ends}")
        if not self.band[0] <= self.band[1]:
            raise ConfigError(f"StreamFlow.band must be (low, high), got {self.band}")
        if not 0.0 < self.entry_depth < self.ends[1] - self.ends[0]:
            raise ConfigError("StreamFlow.entry_depth must be positive and shorter than the stream")
        _check_speed("StreamFlow", self.speed_mean, self.speed_std)

    def _point(self, along: float, lateral: float) -> tuple[float, float]:
        return (along, lateral) if self.axis == "x" else (lateral, along)

    def _direction(self, rng: np.random.Generator) -> int:
        if self.directions == "forward":
            return 1
        if self.directions == "backward":
            return -1
        return 1 if rng.random() < 0.5 else -1

    def _goal(self, rng: np.random.Generator, direction: int) -> tuple[float, float]:
        end = self.ends[1] if direction > 0 else self.ends[0]
        return self._point(end, float(rng.uniform(*self.band)))

    def initial(self, rng: np.random.Generator) -> Leg:
        """A person anywhere along the stream, heading to one end."""
        direction = self._direction(rng)
        along = float(rng.uniform(*self.ends))
        start = self._point(along, float(rng.uniform(*self.band)))
        speed = _speed(rng, self.speed_mean, self.speed_std)
        return Leg(start=start, goal=self._goal(rng, direction), speed=speed)

    def arrival(
        self, rng: np.random.Generator, position: tuple[float, float], goal: tuple[float, float]
    ) -> Leg:
        """Re-enter at the end the person came from, heading the same way again."""
        along_goal = goal[0] if self.axis == "x" else goal[1]
        direction = 1 if abs(along_goal - self.ends[1]) < abs(along_goal - self.ends[0]) else -1
        origin = self.ends[0] if direction > 0 else self.ends[1]
        along = origin + direction * float(rng.uniform(0.0, self.entry_depth))
        start = self._point(along, float(rng.uniform(*self.band)))
        speed = _speed(rng, self.speed_mean, self.speed_std)
        return Leg(start=start, goal=self._goal(rng, direction), speed=speed)


@dataclass(frozen=True, kw_only=True)
class RegionFlow:
    """People wandering between random points of a rectangle, outside keep-out boxes.

    Each next goal is chosen in plain sight: the straight walk to it does not cross a
    keep-out box, so people do not get stuck behind furniture.
    """

    bounds: tuple[float, float, float, float]
    """``(x_min, x_max, y_min, y_max)`` of the area people use [m]."""
    keep_out: tuple[tuple[float, float, float, float], ...] = ()
    """Boxes ``(x_min, x_max, y_min, y_max)`` where no start or goal is placed [m]."""
    min_leg: float = 3.0
    """Shortest distance between a person and its next goal [m]."""
    speed_mean: float = 1.1
    """Mean desired speed [m/s]."""
    speed_std: float = 0.2
    """Standard deviation of the desired speed [m/s]."""

    def __post_init__(self) -> None:
        x0, x1, y0, y1 = self.bounds
        if not (x0 < x1 and y0 < y1):
            raise ConfigError(
                f"RegionFlow.bounds must be (x_min, x_max, y_min, y_max), got {self.bounds}"
            )
        if self.min_leg < 0.0 or self.min_leg >= math.hypot(x1 - x0, y1 - y0):
            raise ConfigError(
                "RegionFlow.min_leg must be >= 0 and shorter than the region's diagonal"
            )
        _check_speed("RegionFlow", self.speed_mean, self.speed_std)

    def _free(self, x: float, y: float) -> bool:
        return not any(a <= x <= b and c <= y <= d for a, b, c, d in self.keep_out)

    def _visible(self, p: tuple[float, float], q: tuple[float, float]) -> bool:
        """Whether the straight walk from ``p`` to ``q`` stays out of the keep-out boxes."""
        if not self.keep_out:
            return True
        steps = max(2, int(math.dist(p, q) / 0.25))
        return all(
            self._free(p[0] + (q[0] - p[0]) * k / steps, p[1] + (q[1] - p[1]) * k / steps)
            for k in range(steps + 1)
        )

    def _sample(
        self, rng: np.random.Generator, away_from: tuple[float, float] | None
    ) -> tuple[float, float]:
        x0, x1, y0, y1 = self.bounds
        point = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
        for _ in range(100):
            point = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
            if not self._free(*point):
                continue
            if away_from is None:
                return point
            if math.dist(point, away_from) >= self.min_leg and self._visible(away_from, point):
                return point
        return point

    def initial(self, rng: np.random.Generator) -> Leg:
        """A person at a random free point heading to another one."""
        start = self._sample(rng, None)
        speed = _speed(rng, self.speed_mean, self.speed_std)
        return Leg(start=start, goal=self._sample(rng, start), speed=speed)

    def arrival(
        self, rng: np.random.Generator, position: tuple[float, float], goal: tuple[float, float]
    ) -> Leg:
        """Pick a new random goal; the person walks on from where it is."""
        speed = _speed(rng, self.speed_mean, self.speed_std)
        return Leg(goal=self._sample(rng, position), speed=speed)


@dataclass(frozen=True, kw_only=True)
class RouteFlow:
    """One person walking a fixed route of way-points, stopping at the last one."""

    waypoints: tuple[tuple[float, float], ...]
    """Route corners; the person starts at the first [m]."""
    speed: float = 1.0
    """Desired walking speed [m/s]."""

    def __post_init__(self) -> None:
        if len(self.waypoints) < 2:
            raise ConfigError("RouteFlow.waypoints needs at least two points")
        if not (math.isfinite(self.speed) and self.speed > 0.0):
            raise ConfigError(f"RouteFlow.speed must be positive, got {self.speed!r}")

    def _leg(self, index: int) -> Leg:
        last = index == len(self.waypoints) - 1
        return Leg(goal=self.waypoints[index], speed=self.speed, stop=last)

    def initial(self, rng: np.random.Generator) -> Leg:
        """Start at the first way-point, heading to the second."""
        leg = self._leg(1)
        return Leg(start=self.waypoints[0], goal=leg.goal, speed=leg.speed, stop=leg.stop)

    def arrival(
        self, rng: np.random.Generator, position: tuple[float, float], goal: tuple[float, float]
    ) -> Leg:
        """Head to the way-point after the one just reached."""
        reached = min(range(len(self.waypoints)), key=lambda k: math.dist(self.waypoints[k], goal))
        return self._leg(min(reached + 1, len(self.waypoints) - 1))
