"""The authors' simulated worlds: ``paper_corridor`` and ``paper_follow``.

Both follow the authors' public scenario files (repository ``oscardegroot/jackal_socialsim``,
``scenarios/corridor.xml`` with ``launch/corridor.launch``, and ``scenarios/follow_scenario.xml``
with ``launch/follow_scenario.launch``) as read by their pedestrian simulator
(``oscardegroot/pedestrian_simulator``, ``src/xml_reader.cpp``, ``src/spawn_randomizer.cpp``,
``src/pedestrians/social_forces_pedestrian.cpp``):

- a ``hallway_x`` of nominal length ``L`` and width ``W`` starting at ``x`` is two walls at
  ``y = +-W/2`` from ``x + W/2`` to ``x + L - W/2`` (the reader shortens each end by half the
  width); the ends stay open;
- a ``<random>`` block is a spawn region: a pedestrian picks one region at random, starts
  uniformly in its ``range_x`` x ``range_y`` box, at least 5 m from the robot, and walks to a
  uniform point of the same box shifted by ``goal_offset``; within 2 m of its goal it is done
  and respawns the same way (``respawn: true``);
- the pedestrians are libpedsim agents (:class:`~heyrobot.robots.sim.PedsimParams`), at rest
  when they appear, with a maximal speed drawn from libpedsim's N(1.2, 0.2) m/s
  (``pedsim_original``, ``src/ped_agent.cpp`` lines 40-43); the block's ``range_v`` is read
  (``spawn_randomizer.cpp`` line 52) but not used (``social_forces_pedestrian.cpp`` lines
  132-134: the speed is the agent's ``vmax``);
- the robot starts at rest at the origin, heading +x, on a straight reference path along
  ``y = 0`` (the roadmap ``way`` from ``(-10, 0)`` to ``(50, 0)``).

``paper_corridor`` ends ``record_after`` (1 s) after the robot's centre passes ``x = 32 m``
(``exceed_value`` with ``max_x = 32``), or after 30 s; ``paper_follow`` ends when the robot is
within 3 m of ``(13, 15)`` (``close_to_point``), up the side hallway the person walks into, or
after 20 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError, ScenarioError
from heyrobot.robots import Command, Observation
from heyrobot.robots.sim import (
    CrowdGroup,
    CrowdModel,
    Leg,
    PedsimParams,
    Scene,
    SimConfig,
    SimRobot,
)
from heyrobot.scenarios._registry import ScenarioOptions, register
from heyrobot.task import Task

__all__ = [
    "PAPER_LIMITS",
    "PAPER_ROBOT_RADIUS",
    "FinishRobot",
    "PaperCorridorOptions",
    "PaperFollowOptions",
    "SpawnRegion",
    "SpawnRegionFlow",
    "build_paper_corridor",
    "build_paper_follow",
]

PAPER_LIMITS = UnicycleLimits(v_min=0.0, v_max=3.0, a_min=-2.0, a_max=2.0, omega_max=0.8)
"""The authors' input and speed bounds (``tud-amr/mpc_planner``,
``solver_generator/solver_model.py``, ``ContouringSecondOrderUnicycleModel``): ``a`` in
[-2, 2] m/s^2, ``|omega| <= 0.8`` rad/s, ``v`` in [0, 3] m/s."""

PAPER_ROBOT_RADIUS = 0.325
"""The Jackal's radius [m] (``mpc_planner_jackalsimulator/config/settings.yaml``,
``robot_radius``; the metric script's ``safe_radius = 0.3 + 0.325``)."""

MIN_SPEED = 0.1
"""Floor of a drawn pedestrian speed [m/s] (5.5 standard deviations below the mean)."""


def _paper_crowd() -> CrowdModel:
    # libpedsim's laws with the authors' settings; done (and respawned) within 2 m of the goal.
    return PedsimParams()


@dataclass(frozen=True, kw_only=True)
class SpawnRegion:
    """One ``<random>`` block of the authors' scenario files."""

    x: tuple[float, float]
    """``range_x``: where people start along x [m]."""
    y: tuple[float, float]
    """``range_y``: where people start along y [m]."""
    goal_offset: tuple[float, float]
    """``goal_offset``: the goal is a uniform point of the start box shifted by this [m]."""
    speed_mean: float = 1.2
    """Mean of the normally drawn speed [m/s]: libpedsim's ``vmax`` (ped_agent.cpp:42), not
    the file's unused ``range_v``."""
    speed_std: float = 0.2
    """Standard deviation of the drawn speed [m/s] (ped_agent.cpp:42); draws are floored at
    :data:`MIN_SPEED`."""

    def __post_init__(self) -> None:
        values = (*self.x, *self.y, *self.goal_offset, self.speed_mean, self.speed_std)
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"SpawnRegion values must be finite, got {self!r}")
        if self.x[0] > self.x[1] or self.y[0] > self.y[1]:
            raise ConfigError(f"SpawnRegion ranges must be (low, high), got {self!r}")
        if self.speed_mean <= MIN_SPEED or self.speed_std < 0.0:
            raise ConfigError(
                f"SpawnRegion speed_mean must exceed {MIN_SPEED} m/s and speed_std be >= 0, "
                f"got {self.speed_mean}, {self.speed_std}"
            )


@dataclass(frozen=True, kw_only=True)
class SpawnRegionFlow:
    """People spawning in one of several regions and walking to an offset goal, respawning
    on arrival (the authors' ``SocialForcesPedestrian::Reset``).

    The robot's start is kept ``clearance`` away from initial spawns (the authors draw up
    to 50 starts until one is at least 5 m from the robot). A respawn during an episode is
    kept away from the robot by the simulator's own spawn check (about 2 m).
    """

    regions: tuple[SpawnRegion, ...]
    """The spawn regions; each (re)spawn picks one uniformly."""
    keep_clear: tuple[float, float] = (0.0, 0.0)
    """The robot's start [m]."""
    clearance: float = 5.0
    """Shortest distance of an initial spawn from ``keep_clear`` [m]."""

    def __post_init__(self) -> None:
        if not self.regions:
            raise ConfigError("SpawnRegionFlow needs at least one region")
        if not (math.isfinite(self.clearance) and self.clearance >= 0.0):
            raise ConfigError(f"SpawnRegionFlow.clearance must be >= 0, got {self.clearance!r}")

    def _leg(self, rng: np.random.Generator, away: bool) -> Leg:
        region = self.regions[int(rng.integers(len(self.regions)))]
        start = (0.0, 0.0)
        for _ in range(50):
            start = (float(rng.uniform(*region.x)), float(rng.uniform(*region.y)))
            if not away or math.dist(start, self.keep_clear) >= self.clearance:
                break
        goal = (
            float(rng.uniform(*region.x)) + region.goal_offset[0],
            float(rng.uniform(*region.y)) + region.goal_offset[1],
        )
        speed = max(MIN_SPEED, float(rng.normal(region.speed_mean, region.speed_std)))
        return Leg(start=start, goal=goal, speed=speed)

    def initial(self, rng: np.random.Generator) -> Leg:
        """A new person in a random region, away from the robot's start."""
        return self._leg(rng, away=True)

    def arrival(
        self, rng: np.random.Generator, position: tuple[float, float], goal: tuple[float, float]
    ) -> Leg:
        """Done: respawn in a random region with a new goal and speed."""
        return self._leg(rng, away=False)


class FinishRobot(SimRobot):
    """A :class:`~heyrobot.robots.sim.SimRobot` whose task is reached at a finish line or
    within a radius of a point, as the authors' ``condition_check`` decides.

    Args:
        scene: The world (its own ``success`` rule should be ``"none"``).
        config: Simulator settings.
        seed: Seed of the first episode.
        finish_x: The task is reached once the robot's centre has ``x >= finish_x``.
        finish_point: ... or once it is within ``finish_radius`` of this point.
        finish_radius: Radius around ``finish_point`` [m].
        record_after: The episode goes on this long after the task is reached [s] (what the
            authors' recorder keeps past the finish; see ``PaperCorridorOptions``).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        config: SimConfig,
        seed: int | None = None,
        finish_x: float | None = None,
        finish_point: tuple[float, float] | None = None,
        finish_radius: float = 3.0,
        record_after: float = 0.0,
    ) -> None:
        if (finish_x is None) == (finish_point is None):
            raise ConfigError("give exactly one of finish_x and finish_point")
        if not (math.isfinite(record_after) and 0.0 <= record_after <= 10.0):
            raise ConfigError(f"record_after must be 0..10 s, got {record_after!r}")
        super().__init__(scene, config=config, seed=seed)
        self._finish_x = finish_x
        self._finish_point = finish_point
        self._finish_radius = float(finish_radius)
        self._record_after = float(record_after)
        self._finished = False
        self._finished_at = math.inf

    def _crossed(self) -> bool:
        s = self.state
        if self._finish_x is not None:
            return s.x >= self._finish_x
        if self._finish_point is None:  # pragma: no cover - excluded by the constructor
            return False
        return math.hypot(s.x - self._finish_point[0], s.y - self._finish_point[1]) < (
            self._finish_radius
        )

    def reset(self, *, seed: int | None = None) -> Observation:
        """Start a new episode (see :meth:`SimRobot.reset`)."""
        obs = super().reset(seed=seed)
        self._finished = False
        self._finished_at = math.inf
        return obs

    def step(self, command: Command) -> Observation:
        """Apply ``command`` for one period (see :meth:`SimRobot.step`); the task is reached
        the first time the finish condition holds before the time limit."""
        obs = super().step(command)
        if not self._finished and not super().truncated and self._crossed():
            self._finished = True
            self._finished_at = self.time
        return obs

    @property
    def terminated(self) -> bool:
        """Whether the finish condition was reached ``record_after`` ago (or more)."""
        return self._finished and self.time >= self._finished_at + self._record_after - 1e-9

    @property
    def truncated(self) -> bool:
        """Whether the time limit was reached before the episode terminated."""
        return not self.terminated and super().truncated

    @property
    def done(self) -> bool:
        """Whether the episode is over (terminated or time limit)."""
        return self.terminated or self.truncated

    @property
    def success(self) -> bool:
        """Whether the finish condition was reached."""
        return self._finished


def _hallway_x(x: float, y: float, length: float, width: float) -> list[list[list[float]]]:
    c = width / 2.0 if length > 0 else -width / 2.0
    return [
        [[x + c, y - width / 2.0], [x + length - c, y - width / 2.0]],
        [[x + c, y + width / 2.0], [x + length - c, y + width / 2.0]],
    ]


def _hallway_y(x: float, y: float, length: float, width: float) -> list[list[list[float]]]:
    c = width / 2.0 if length > 0 else -width / 2.0
    return [
        [[x - width / 2.0, y + c], [x - width / 2.0, y + length - c]],
        [[x + width / 2.0, y + c], [x + width / 2.0, y + length - c]],
    ]


def _intersection(x: float, y: float, length: float, width: float) -> list[list[list[float]]]:
    h = width / 2.0
    out = []
    for sx in (1.0, -1.0):
        for sy in (1.0, -1.0):
            corner = [x + sx * h, y + sy * h]
            out.append([corner, [x + sx * (h + length), y + sy * h]])
            out.append([corner, [x + sx * h, y + sy * (h + length)]])
    return out


_ROADMAP = np.array([[-10.0, 0.0], [50.0, 0.0]])


def _roadmap() -> np.ndarray:
    return np.linspace(_ROADMAP[0], _ROADMAP[1], 61)


def _paper_limits() -> UnicycleLimits:
    return PAPER_LIMITS


@dataclass(frozen=True, kw_only=True)
class PaperCorridorOptions(ScenarioOptions):
    """Options of the ``paper_corridor`` scenario (see the module docstring)."""

    humans: int = 8
    """``random_pedestrians``: people in the corridor at any time."""
    limits: UnicycleLimits = field(default_factory=_paper_limits)
    """Robot actuator and speed limits (the authors' planner bounds)."""
    max_time: float = 30.0
    """Episode time limit [s] (``timeout``)."""
    robot_radius: float = PAPER_ROBOT_RADIUS
    """Robot radius [m]."""
    social_force: CrowdModel = field(default_factory=_paper_crowd)
    """Pedestrian model: libpedsim's laws with the authors' settings
    (:class:`~heyrobot.robots.sim.PedsimParams`)."""
    length: float = 46.0
    """Nominal hallway length [m]: walls from ``x = 0`` to ``length - 6`` (``hallway_x`` at
    ``x = -3``, shortened by half the width at each end)."""
    width: float = 6.0
    """Hallway width [m]."""
    finish_x: float = 32.0
    """The task is reached when the robot's centre passes this x [m] (``max_x``)."""
    record_after: float = 1.0
    """The run is recorded this long past the finish [s]. The authors' recorder counts its
    20 Hz ticks from one reset to the next (``jackal_socialsim``,
    ``scripts/data_recorder.py`` lines 60-63, 90, 193-203); the paper's path lengths, 32 m
    plus 2.8-3.0 m at about 2.5 m/s and plus 1.3 m at about 1.4 m/s, put the end of its
    recording about one second past the crossing (the condition checker holds for 1 s after
    publishing a reset: ``scripts/condition_check.py`` lines 101-111). 0 ends the run at the
    crossing."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 4.0 <= self.width <= 20.0:
            raise ScenarioError(f"paper_corridor width must be 4..20 m, got {self.width}")
        if not 25.0 <= self.length <= 200.0:
            raise ScenarioError(f"paper_corridor length must be 25..200 m, got {self.length}")
        if not 5.0 <= self.finish_x <= self.length - 6.0:
            raise ScenarioError(
                f"paper_corridor finish_x must be 5 m .. length - 6 m, got {self.finish_x}"
            )
        if not 0.0 <= self.record_after <= 10.0:
            raise ScenarioError(
                f"paper_corridor record_after must be 0..10 s, got {self.record_after}"
            )


def build_paper_corridor(opts: PaperCorridorOptions) -> Scene:
    """The authors' ``corridor``: 6 m wide, people in two direction lanes, open ends."""
    walls = np.array(_hallway_x(-3.0, 0.0, opts.length, opts.width), dtype=float)
    far = opts.length - 11.0  # 35 m for the authors' 46 m hallway
    lanes = (
        SpawnRegion(x=(3.0, 15.0), y=(-1.0, 0.0), goal_offset=(far, 0.0)),
        SpawnRegion(x=(20.0, far), y=(0.0, 1.0), goal_offset=(-far, 0.0)),
    )
    return Scene(
        name="paper_corridor",
        walls=walls,
        start=(0.0, 0.0, 0.0),
        task=Task(path=_roadmap()),
        crowd=(CrowdGroup(flow=SpawnRegionFlow(regions=lanes), count=opts.humans),),
        success="none",
    )


@dataclass(frozen=True, kw_only=True)
class PaperFollowOptions(ScenarioOptions):
    """Options of the ``paper_follow`` scenario (see the module docstring)."""

    humans: int = 0
    """People walking along the main hallway besides the one to follow (0 in the authors'
    scenario; the crowded variant uses 8)."""
    limits: UnicycleLimits = field(default_factory=_paper_limits)
    """Robot actuator and speed limits."""
    max_time: float = 20.0
    """Episode time limit [s] (``timeout``)."""
    robot_radius: float = PAPER_ROBOT_RADIUS
    """Robot radius [m]."""
    social_force: CrowdModel = field(default_factory=_paper_crowd)
    """Pedestrian model: libpedsim's laws (:class:`~heyrobot.robots.sim.PedsimParams`)."""
    finish_point: tuple[float, float] = (13.0, 15.0)
    """The task is reached within ``finish_radius`` of this point (``target_x/y``) [m]."""
    finish_radius: float = 3.0
    """``threshold_distance`` [m]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.finish_point) != 2 or not all(math.isfinite(v) for v in self.finish_point):
            raise ScenarioError(f"finish_point must be two finite numbers, got {self.finish_point}")
        if not 0.5 <= self.finish_radius <= 20.0:
            raise ScenarioError(f"finish_radius must be 0.5..20 m, got {self.finish_radius}")


def build_paper_follow(opts: PaperFollowOptions) -> Scene:
    """The authors' ``follow_scenario``: a junction; one person walks into the side hallway."""
    walls = np.array(
        _hallway_x(0.0, 0.0, 10.0, 6.0)
        + _intersection(13.0, 0.0, 3.0, 6.0)
        + _hallway_x(16.0, 0.0, 20.0, 6.0)
        + _hallway_y(13.0, 3.0, 20.0, 6.0)
        + _hallway_y(13.0, -3.0, -20.0, 6.0),
        dtype=float,
    )
    leader = SpawnRegionFlow(
        regions=(SpawnRegion(x=(12.0, 14.0), y=(-5.0, -2.0), goal_offset=(0.0, 50.0)),)
    )
    crowd = [CrowdGroup(flow=leader, count=1)]
    if opts.humans:
        lanes = (
            SpawnRegion(x=(3.0, 9.0), y=(-1.0, 0.0), goal_offset=(25.0, 0.0)),
            SpawnRegion(x=(20.0, 30.0), y=(0.0, 1.0), goal_offset=(-25.0, 0.0)),
        )
        crowd.append(CrowdGroup(flow=SpawnRegionFlow(regions=lanes), count=opts.humans))
    return Scene(
        name="paper_follow",
        walls=walls,
        start=(0.0, 0.0, 0.0),
        task=Task(path=_roadmap(), follow_id=0),
        crowd=tuple(crowd),
        success="none",
    )


def _corridor_robot(scene: Scene, config: SimConfig, seed: int | None, opts: object) -> SimRobot:
    if not isinstance(opts, PaperCorridorOptions):  # pragma: no cover - registry contract
        raise ScenarioError("paper_corridor needs PaperCorridorOptions")
    return FinishRobot(
        scene, config=config, seed=seed, finish_x=opts.finish_x, record_after=opts.record_after
    )


def _follow_robot(scene: Scene, config: SimConfig, seed: int | None, opts: object) -> SimRobot:
    if not isinstance(opts, PaperFollowOptions):  # pragma: no cover - registry contract
        raise ScenarioError("paper_follow needs PaperFollowOptions")
    return FinishRobot(
        scene,
        config=config,
        seed=seed,
        finish_point=(float(opts.finish_point[0]), float(opts.finish_point[1])),
        finish_radius=opts.finish_radius,
    )


register(
    "paper_corridor",
    build_paper_corridor,
    options=PaperCorridorOptions,
    robot=_corridor_robot,
    description=(
        "the authors' corridor: 6 m wide, 8 libpedsim people in two direction lanes, ends 1 s "
        "after x = 32 m or after 30 s"
    ),
)
register(
    "paper_follow",
    build_paper_follow,
    options=PaperFollowOptions,
    robot=_follow_robot,
    description=(
        "the authors' follow scenario: one libpedsim person walks from a junction into a side "
        "hallway; ends within 3 m of (13, 15) or after 20 s"
    ),
)
