"""The built-in scenarios: corridor, open_crowd, crossing, follow, goal and headon."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from heyrobot.errors import ScenarioError
from heyrobot.robots.sim import (
    CrowdGroup,
    RegionFlow,
    RouteFlow,
    Scene,
    SocialForceParams,
    StreamFlow,
    box,
    polygon,
)
from heyrobot.scenarios._registry import ScenarioOptions, register
from heyrobot.task import Task

__all__ = [
    "CorridorOptions",
    "CrossingOptions",
    "FollowOptions",
    "GoalOptions",
    "HeadOnOptions",
    "OpenCrowdOptions",
]


def _straight_path(
    start: tuple[float, float], end: tuple[float, float], spacing: float = 1.0
) -> np.ndarray:
    length = float(np.hypot(end[0] - start[0], end[1] - start[1]))
    count = max(2, int(np.ceil(length / spacing)) + 1)
    return np.linspace(start, end, count)


def _rectangle(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    return polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


@dataclass(frozen=True, kw_only=True)
class CorridorOptions(ScenarioOptions):
    """Options of the ``corridor`` scenario."""

    humans: int = 10
    """People walking both ways along the corridor."""
    length: float = 40.0
    """Corridor length [m]."""
    width: float = 4.5
    """Corridor width [m]."""
    path_length: float = 35.0
    """Length of the straight reference path through the centre [m]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 2.0 <= self.width <= 20.0:
            raise ScenarioError(f"corridor width must be 2..20 m, got {self.width}")
        if not 5.0 <= self.path_length <= self.length - 2.0:
            raise ScenarioError(
                f"corridor path_length must be 5 m .. length - 2 m ({self.length - 2.0}), "
                f"got {self.path_length}"
            )


def build_corridor(opts: CorridorOptions) -> Scene:
    """The paper's corridor: a straight path through the centre, people walking both ways."""
    half = opts.width / 2.0
    margin = (opts.length - opts.path_length) / 2.0
    start, end = (margin, 0.0), (margin + opts.path_length, 0.0)
    band = (-half + opts.human_radius + 0.15, half - opts.human_radius - 0.15)
    flow = StreamFlow(axis="x", ends=(0.8, opts.length - 0.8), band=band, directions="both")
    return Scene(
        name="corridor",
        walls=_rectangle(0.0, opts.length, -half, half),
        start=(start[0], start[1], 0.0),
        task=Task(path=_straight_path(start, end), goal=end),
        crowd=(CrowdGroup(flow=flow, count=opts.humans),),
        success="path_end",
    )


@dataclass(frozen=True, kw_only=True)
class OpenCrowdOptions(ScenarioOptions):
    """Options of the ``open_crowd`` scenario."""

    humans: int = 20
    """People wandering in the middle of the hall."""
    size: float = 30.0
    """Side of the square hall [m]."""
    crowd_size: float = 18.0
    """Side of the square area the people use, centred in the hall [m]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 10.0 <= self.size <= 200.0 or not 4.0 <= self.crowd_size <= self.size - 4.0:
            raise ScenarioError(
                "open_crowd needs 10 <= size <= 200 and 4 <= crowd_size <= size - 4"
            )


def build_open_crowd(opts: OpenCrowdOptions) -> Scene:
    """A large hall; people wander between random points; a straight path across it."""
    half = opts.size / 2.0
    c = opts.crowd_size / 2.0
    start, end = (-half + 3.0, 0.0), (half - 3.0, 0.0)
    flow = RegionFlow(bounds=(-c, c, -c, c), min_leg=min(3.0, c))
    return Scene(
        name="open_crowd",
        walls=_rectangle(-half, half, -half, half),
        start=(start[0], start[1], 0.0),
        task=Task(path=_straight_path(start, end), goal=end),
        crowd=(CrowdGroup(flow=flow, count=opts.humans),),
        success="path_end",
    )


@dataclass(frozen=True, kw_only=True)
class CrossingOptions(ScenarioOptions):
    """Options of the ``crossing`` scenario."""

    humans: int = 12
    """People crossing the robot's path, both ways."""
    stream_width: float = 10.0
    """Width of the band in which people cross [m]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1.0 <= self.stream_width <= 20.0:
            raise ScenarioError(f"crossing stream_width must be 1..20 m, got {self.stream_width}")


def build_crossing(opts: CrossingOptions) -> Scene:
    """A plaza where people walk across the robot's straight path, perpendicular to it."""
    w = opts.stream_width / 2.0
    start, end = (-12.0, 0.0), (12.0, 0.0)
    flow = StreamFlow(axis="y", ends=(-10.0, 10.0), band=(-w, w), directions="both")
    return Scene(
        name="crossing",
        walls=_rectangle(-15.0, 15.0, -12.0, 12.0),
        start=(start[0], start[1], 0.0),
        task=Task(path=_straight_path(start, end), goal=end),
        crowd=(CrowdGroup(flow=flow, count=opts.humans),),
        success="path_end",
    )


@dataclass(frozen=True, kw_only=True)
class FollowOptions(ScenarioOptions):
    """Options of the ``follow`` scenario."""

    humans: int = 8
    """People walking around, besides the person to follow."""
    leader_speed: float = 1.0
    """Walking speed of the person to follow [m/s]."""
    max_time: float = 90.0
    """Episode time limit [s]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.2 <= self.leader_speed <= 2.5:
            raise ScenarioError(
                f"follow leader_speed must be 0.2..2.5 m/s, got {self.leader_speed}"
            )


def build_follow(opts: FollowOptions) -> Scene:
    """A hall where a person (track id 0) walks a route; the robot is to follow it."""
    route = ((3.0, 0.0), (9.0, 0.0), (13.0, 4.0), (19.0, 4.0), (21.0, -3.0))
    leader = RouteFlow(waypoints=route, speed=opts.leader_speed)
    others = RegionFlow(bounds=(1.0, 23.0, -7.0, 7.0))
    return Scene(
        name="follow",
        walls=_rectangle(0.0, 24.0, -8.0, 8.0),
        start=(1.0, 0.0, 0.0),
        task=Task(follow_id=0),
        crowd=(CrowdGroup(flow=leader, count=1), CrowdGroup(flow=others, count=opts.humans)),
        success="follow",
    )


_TABLES = (
    (4.0, 3.0, 1.6, 1.0),
    (7.5, 7.0, 1.2, 1.2),
    (10.0, 3.5, 1.0, 2.0),
    (4.5, 7.0, 0.8, 0.8),
)


@dataclass(frozen=True, kw_only=True)
class GoalOptions(ScenarioOptions):
    """Options of the ``goal`` scenario."""

    humans: int = 6
    """People walking between random points of the room."""
    goal: tuple[float, float] = (13.0, 9.0)
    """Goal position in the 14 m x 10 m room [m]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        gx, gy = self.goal
        if not (0.5 <= gx <= 13.5 and 0.5 <= gy <= 9.5):
            raise ScenarioError(
                f"goal must lie inside the room (0.5..13.5, 0.5..9.5), got {self.goal}"
            )


def build_goal(opts: GoalOptions) -> Scene:
    """A 14 m x 10 m room with four tables; the robot drives from a corner to a goal."""
    furniture = np.concatenate([box((cx, cy), (w, h)) for cx, cy, w, h in _TABLES])
    pad = opts.human_radius + 0.3
    keep_out = tuple(
        (cx - w / 2 - pad, cx + w / 2 + pad, cy - h / 2 - pad, cy + h / 2 + pad)
        for cx, cy, w, h in _TABLES
    )
    flow = RegionFlow(bounds=(0.8, 13.2, 0.8, 9.2), keep_out=keep_out)
    return Scene(
        name="goal",
        walls=_rectangle(0.0, 14.0, 0.0, 10.0),
        furniture=furniture,
        start=(1.0, 1.0, 0.0),
        task=Task(goal=opts.goal),
        crowd=(CrowdGroup(flow=flow, count=opts.humans),),
        success="goal",
    )


def _rigid_crowd() -> SocialForceParams:
    return SocialForceParams(robot_strength=0.0, pedestrian_strength=0.0, fluctuation_std=0.0)


@dataclass(frozen=True, kw_only=True)
class HeadOnOptions(ScenarioOptions):
    """Options of the ``headon`` scenario."""

    humans: int = 5
    """People in the first row, walking abreast 0.6 m apart; a second row of ``humans - 2``
    follows 6 m behind."""
    speed: float = 1.0
    """Walking speed of the group [m/s]."""
    width: float = 6.0
    """Corridor width [m]."""
    max_time: float = 40.0
    """Episode time limit [s]."""
    social_force: SocialForceParams = field(default_factory=_rigid_crowd)
    """The group neither makes way for the robot nor spreads out (no robot or pedestrian
    repulsion, no fluctuation): a test of local minima, not of people's courtesy."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1 <= self.humans <= 7:
            raise ScenarioError(f"headon humans (first row) must be 1..7, got {self.humans}")
        if not 0.2 <= self.speed <= 2.5:
            raise ScenarioError(f"headon speed must be 0.2..2.5 m/s, got {self.speed}")
        if not 4.0 <= self.width <= 12.0:
            raise ScenarioError(f"headon width must be 4..12 m, got {self.width}")


def build_headon(opts: HeadOnOptions) -> Scene:
    """A group walking abreast straight at the robot along a 6 m wide corridor.

    A local MPC whose warm start runs into the group brakes in front of it and is walked
    into; getting past needs leaving the centre line early (the topology-guided planner's
    case). The corridor runs on 40 m behind the robot's start, so within the 40 s the
    group walks on instead of piling up at an end wall.
    """
    length = 30.0
    half = opts.width / 2.0
    crowd = []
    for x, count in ((12.0, opts.humans), (18.0, opts.humans - 2)):
        for k in range(count):
            y = 0.6 * (k - (count - 1) / 2.0)
            flow = RouteFlow(waypoints=((x, y), (x - 45.0, y)), speed=opts.speed)
            crowd.append(CrowdGroup(flow=flow, count=1))
    return Scene(
        name="headon",
        walls=_rectangle(-40.0, length + 5.0, -half, half),
        start=(0.0, 0.0, 0.0),
        task=Task(path=_straight_path((0.0, 0.0), (length, 0.0)), goal=(length, 0.0)),
        crowd=tuple(crowd),
        success="path_end",
    )


register(
    "corridor",
    build_corridor,
    options=CorridorOptions,
    description=(
        "the paper's corridor: 35 m of straight path through its centre, people walking both ways"
    ),
)
register(
    "open_crowd",
    build_open_crowd,
    options=OpenCrowdOptions,
    description="a large hall with people wandering in its middle; a straight path across it",
)
register(
    "crossing",
    build_crossing,
    options=CrossingOptions,
    description="people crossing the robot's straight path perpendicularly, both ways",
)
register(
    "follow",
    build_follow,
    options=FollowOptions,
    description="follow a person (track id 0) walking a route through a hall with others around",
)
register(
    "goal",
    build_goal,
    options=GoalOptions,
    description="reach a goal in a room with tables and people walking around",
)
register(
    "headon",
    build_headon,
    options=HeadOnOptions,
    description=(
        "a group walking abreast straight at the robot, neither making way nor spreading out "
        "(local minima: the single MPC brakes in front of it)"
    ),
)
