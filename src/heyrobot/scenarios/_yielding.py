"""Scenarios in which people walk at the robot and do not make way: does it get out of theirs?

- ``standing``: the robot waits at its goal in an open hall and a person walks straight at
  it;
- ``overtaking``: a slow robot drives along a corridor and a faster person catches up from
  behind on the same line;
- ``crossing_groups``: two groups walking abreast cross each other on the robot's path, one
  head-on and one across it.

Nobody here makes way for the robot or for each other (no repulsion, no fluctuation): a
courteous robot steps aside, lets them pass, or waits out of their path; one that stands in
their way is walked into (a passive contact, never one it causes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ScenarioError
from heyrobot.robots.sim import CrowdGroup, RouteFlow, Scene, SocialForceParams, polygon
from heyrobot.scenarios._registry import ScenarioOptions, register
from heyrobot.task import Task

__all__ = ["CrossingGroupsOptions", "OvertakingOptions", "StandingOptions"]


def _rigid_crowd() -> SocialForceParams:
    return SocialForceParams(robot_strength=0.0, pedestrian_strength=0.0, fluctuation_std=0.0)


def _rectangle(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    return polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def _walker(start: tuple[float, float], end: tuple[float, float], speed: float) -> CrowdGroup:
    return CrowdGroup(flow=RouteFlow(waypoints=(start, end), speed=speed), count=1)


def _check_speed(name: str, speed: float) -> None:
    if not 0.2 <= speed <= 2.5:
        raise ScenarioError(f"{name} speed must be 0.2..2.5 m/s, got {speed}")


@dataclass(frozen=True, kw_only=True)
class StandingOptions(ScenarioOptions):
    """Options of the ``standing`` scenario."""

    humans: int = 1
    """People walking at the robot one after the other, 6 m apart (1..4)."""
    speed: float = 1.2
    """Their walking speed [m/s]."""
    distance: float = 8.0
    """How far in front of the robot the first one starts [m]."""
    max_time: float = 20.0
    """Episode time limit [s] (the episode has no success: it runs until then)."""
    social_force: SocialForceParams = field(default_factory=_rigid_crowd)
    """They neither make way for the robot nor react to it."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1 <= self.humans <= 4:
            raise ScenarioError(f"standing humans must be 1..4, got {self.humans}")
        _check_speed("standing", self.speed)
        if not 3.0 <= self.distance <= 20.0:
            raise ScenarioError(f"standing distance must be 3..20 m, got {self.distance}")


def build_standing(opts: StandingOptions) -> Scene:
    """A 20 m hall; the robot waits at its goal in the middle, people walk straight at it.

    Each walks along the line through the robot's centre, from ``distance`` (then 6 m more
    for each one after the first) in front of it to well behind it.
    """
    crowd = tuple(
        _walker((opts.distance + 6.0 * k, 0.0), (-9.0, 0.0), opts.speed) for k in range(opts.humans)
    )
    return Scene(
        name="standing",
        walls=_rectangle(-10.0, 30.0, -10.0, 10.0),
        start=(0.0, 0.0, 0.0),
        task=Task(goal=(0.0, 0.0)),
        crowd=crowd,
        success="none",
    )


def _slow_base() -> UnicycleLimits:
    return UnicycleLimits(v_max=0.8, a_min=-1.5, a_max=1.0, omega_max=1.5)


@dataclass(frozen=True, kw_only=True)
class OvertakingOptions(ScenarioOptions):
    """Options of the ``overtaking`` scenario."""

    humans: int = 1
    """People catching up one after the other, 5 m apart (1..3)."""
    speed: float = 1.6
    """Their walking speed [m/s] (faster than the robot's 0.8 m/s)."""
    behind: float = 5.0
    """How far behind the robot the first one starts [m]."""
    width: float = 3.0
    """Corridor width [m]."""
    limits: UnicycleLimits = field(default_factory=_slow_base)
    """A slow base (0.8 m/s at most, like a Kobuki)."""
    max_time: float = 40.0
    """Episode time limit [s]."""
    social_force: SocialForceParams = field(default_factory=_rigid_crowd)
    """They walk the centre line and do not go round the robot."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1 <= self.humans <= 3:
            raise ScenarioError(f"overtaking humans must be 1..3, got {self.humans}")
        _check_speed("overtaking", self.speed)
        if not 2.0 <= self.behind <= 15.0:
            raise ScenarioError(f"overtaking behind must be 2..15 m, got {self.behind}")
        if not 2.0 <= self.width <= 8.0:
            raise ScenarioError(f"overtaking width must be 2..8 m, got {self.width}")


def build_overtaking(opts: OvertakingOptions) -> Scene:
    """A corridor; the robot follows its centre line for 20 m, people catch up on it."""
    half = opts.width / 2.0
    crowd = tuple(
        _walker((-opts.behind - 5.0 * k, 0.0), (34.0, 0.0), opts.speed) for k in range(opts.humans)
    )
    path = np.linspace((0.0, 0.0), (20.0, 0.0), 21)
    return Scene(
        name="overtaking",
        walls=_rectangle(-20.0, 35.0, -half, half),
        start=(0.0, 0.0, 0.0),
        task=Task(path=path, goal=(20.0, 0.0)),
        crowd=crowd,
        success="path_end",
    )


@dataclass(frozen=True, kw_only=True)
class CrossingGroupsOptions(ScenarioOptions):
    """Options of the ``crossing_groups`` scenario."""

    humans: int = 3
    """People in each group, walking abreast 0.6 m apart (1..5)."""
    speed: float = 1.2
    """Their walking speed [m/s]."""
    max_time: float = 30.0
    """Episode time limit [s]."""
    social_force: SocialForceParams = field(default_factory=_rigid_crowd)
    """The groups keep their formation and do not make way."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1 <= self.humans <= 5:
            raise ScenarioError(f"crossing_groups humans must be 1..5, got {self.humans}")
        _check_speed("crossing_groups", self.speed)


def build_crossing_groups(opts: CrossingGroupsOptions) -> Scene:
    """An open plaza; two groups cross each other's lines on the robot's straight path.

    One group walks across the path, reaching the crossing point 8 m in front of the
    robot's start after 5 s, when the robot (starting from rest) would be about there; the
    other walks head-on along the path and reaches the point just after the first cleared
    it.
    """
    crowd = []
    # The group walking across reaches the crossing point after 5 s, the head-on one when
    # the other has just cleared it (they do not walk through each other).
    width = 0.6 * (opts.humans - 1) + 2.0 * opts.human_radius
    across_at, head_on_at = 5.0, 5.0 + (width + 0.3) / opts.speed
    for k in range(opts.humans):
        offset = 0.6 * (k - (opts.humans - 1) / 2.0)
        crowd.append(_walker((head_on_at * opts.speed, offset), (-20.0, offset), opts.speed))
        crowd.append(_walker((offset, -across_at * opts.speed), (offset, 14.0), opts.speed))
    path = np.linspace((-8.0, 0.0), (12.0, 0.0), 21)
    return Scene(
        name="crossing_groups",
        walls=_rectangle(-14.0, 16.0, -12.0, 15.0),
        start=(-8.0, 0.0, 0.0),
        task=Task(path=path, goal=(12.0, 0.0)),
        crowd=tuple(crowd),
        success="path_end",
    )


register(
    "standing",
    build_standing,
    options=StandingOptions,
    description=(
        "the robot waits at its goal in an open hall; a person walks straight at it without "
        "making way (does it step aside?)"
    ),
)
register(
    "overtaking",
    build_overtaking,
    options=OvertakingOptions,
    description=(
        "a slow robot on a corridor's centre line; a faster person catches up from behind on "
        "the same line without going round it"
    ),
)
register(
    "crossing_groups",
    build_crossing_groups,
    options=CrossingGroupsOptions,
    description=(
        "two groups walking abreast cross each other on the robot's path, one head-on, one "
        "across it, without making way"
    ),
)
