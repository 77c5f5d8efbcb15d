"""``SimRobot``: the second-order unicycle driving through a simulated crowd."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.dynamics import UnicycleLimits, UnicycleModel
from heyrobot.errors import ConfigError, RobotError
from heyrobot.robots._types import (
    Command,
    HumanState,
    Observation,
    Robot,
    RobotMetadata,
    RobotState,
)
from heyrobot.robots.sim._camera import CameraConfig, render_view
from heyrobot.robots.sim._crowd import CrowdModel, SocialForceParams
from heyrobot.robots.sim._geometry import WallSet
from heyrobot.robots.sim._scene import Scene
from heyrobot.task import Task

__all__ = ["ObservationNoise", "SceneCheck", "SimConfig", "SimRobot"]

logger = logging.getLogger(__name__)


_WALL_COLOR = (205, 195, 175)
_FURNITURE_COLOR = (150, 95, 55)


@dataclass(frozen=True, kw_only=True)
class ObservationNoise:
    """Zero-mean Gaussian noise added to what the robot observes (not to the world)."""

    human_position_std: float = 0.0
    """Standard deviation of the observed human positions [m]."""
    human_velocity_std: float = 0.0
    """Standard deviation of the observed human velocities [m/s]."""
    robot_position_std: float = 0.0
    """Standard deviation of the observed robot position [m]."""
    robot_heading_std: float = 0.0
    """Standard deviation of the observed robot heading [rad]."""
    robot_speed_std: float = 0.0
    """Standard deviation of the observed robot speed [m/s]."""

    def __post_init__(self) -> None:
        for name in (
            "human_position_std",
            "human_velocity_std",
            "robot_position_std",
            "robot_heading_std",
            "robot_speed_std",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"ObservationNoise.{name} must be >= 0, got {value!r}")

    @property
    def enabled(self) -> bool:
        """Whether any noise is added."""
        return any(
            value > 0.0
            for value in (
                self.human_position_std,
                self.human_velocity_std,
                self.robot_position_std,
                self.robot_heading_std,
                self.robot_speed_std,
            )
        )


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """Settings of the simulated robot, its sensors and the pedestrians."""

    dt: float = 0.1
    """Control period [s]: the time one ``step`` advances."""
    limits: UnicycleLimits = field(default_factory=UnicycleLimits)
    """Actuator and speed limits of the robot."""
    robot_radius: float = 0.3
    """Radius of the robot's disc [m] (collisions are checked against it)."""
    human_radius: float = 0.3
    """Radius of every pedestrian's disc [m]."""
    max_time: float = 60.0
    """Episode time limit [s]; ``truncated`` becomes true once it is reached."""
    goal_tolerance: float = 1.0
    """Distance to the path end or goal [m] at which the task is reached."""
    follow_distance: float = 2.5
    """For following: end within this distance of the person once it stopped [m]."""
    obstacle_radius: float = 8.0
    """Wall segments closer than this to the robot are reported as obstacles [m]."""
    sensing_radius: float = math.inf
    """Only pedestrians closer than this are observed [m]."""
    noise: ObservationNoise = field(default_factory=ObservationNoise)
    """Observation noise."""
    social_force: CrowdModel = field(default_factory=SocialForceParams)
    """Pedestrian model: :class:`SocialForceParams` (Helbing & Molnar, the default) or
    :class:`~heyrobot.robots.sim.PedsimParams` (libpedsim's laws, the authors' simulator), or
    any other :class:`~heyrobot.robots.sim.CrowdModel`."""
    camera: CameraConfig = field(default_factory=CameraConfig)
    """The forward camera."""

    def __post_init__(self) -> None:
        positive = {
            "dt": self.dt,
            "robot_radius": self.robot_radius,
            "human_radius": self.human_radius,
            "max_time": self.max_time,
            "goal_tolerance": self.goal_tolerance,
            "follow_distance": self.follow_distance,
            "obstacle_radius": self.obstacle_radius,
            "sensing_radius": self.sensing_radius,
        }
        for name, value in positive.items():
            if math.isnan(value) or value <= 0.0:
                raise ConfigError(f"SimConfig.{name} must be positive, got {value!r}")
        if not math.isfinite(self.dt) or self.dt > 1.0:
            raise ConfigError(f"SimConfig.dt must be at most 1 s, got {self.dt!r}")
        if not isinstance(self.social_force, CrowdModel):
            raise ConfigError(
                "SimConfig.social_force must be a pedestrian model (a CrowdModel such as "
                f"SocialForceParams or PedsimParams), got {type(self.social_force).__name__}"
            )


class SimRobot(Robot):
    """A simulated robot in a world with walls and social-force pedestrians.

    The robot is the second-order unicycle of :mod:`heyrobot.dynamics`, with its actuator
    limits. Collisions with people and walls are detected and recorded, not prevented.
    Given a seed, every episode is deterministic.

    Example:
        >>> from heyrobot.robots import Command
        >>> from heyrobot.scenarios import make
        >>> with make("corridor", seed=1) as robot:
        ...     obs = robot.reset()
        ...     obs = robot.step(Command(a=1.0, omega=0.0))
    """

    def __init__(
        self, scene: Scene, *, config: SimConfig | None = None, seed: int | None = None
    ) -> None:
        """Create the robot; call :meth:`reset` before stepping.

        Args:
            scene: The world and the task.
            config: Simulator settings (defaults: :class:`SimConfig`).
            seed: Seed of the first episode when ``reset`` is called without one.
        """
        if not isinstance(scene, Scene):
            raise ConfigError(f"SimRobot needs a Scene, got {type(scene).__name__}")
        self._scene = scene
        self._config = config if config is not None else SimConfig()
        self._model = UnicycleModel(limits=self._config.limits)
        self._walls = WallSet(scene.all_segments)
        segment_count = len(self._walls)
        n_walls = scene.walls.shape[0]
        self._seg_heights = np.where(
            np.arange(segment_count) < n_walls, scene.wall_height, scene.furniture_height
        ).astype(float)
        self._seg_colors = np.where(
            (np.arange(segment_count) < n_walls)[:, None], _WALL_COLOR, _FURNITURE_COLOR
        ).astype(float)
        self._seed = seed
        self._target = scene.target
        self._rng: np.random.Generator | None = None
        self._world_rng = np.random.default_rng(0)
        self._noise_rng = np.random.default_rng(0)
        self._crowd = self._config.social_force.new_crowd()
        self._state = np.zeros(4)
        self._omega = 0.0
        self._time = 0.0
        self._steps = 0
        self._collision = False
        self._collisions = 0
        self._arrivals = 0
        self._next_id = 0
        self._terminated = False
        self._ready = False
        self._check = SceneCheck(self)
        self._last: Observation | None = None
        self._wall_dist: FloatArray = np.zeros(0)

    # --- properties -----------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self._config.dt

    @property
    def metadata(self) -> RobotMetadata:
        """Simulated clock, not self-paced, the model's limits, a rendered camera, the
        scene's extent (walls, path, goal, start), its task and its success rule (a
        :class:`SceneCheck`: :attr:`done` and :attr:`success`)."""
        scene = self._scene
        parts = [np.asarray(scene.start[:2], dtype=float).reshape(1, 2)]
        parts.append(scene.all_segments.reshape(-1, 2))
        parts.append(np.asarray(scene.task.path, dtype=float).reshape(-1, 2))
        if scene.task.goal is not None:
            parts.append(np.asarray(scene.task.goal, dtype=float).reshape(1, 2))
        points = np.vstack(parts)
        low, high = points.min(axis=0), points.max(axis=0)
        return RobotMetadata(
            clock="simulated",
            self_paced=False,
            limits=self._model.limits,
            camera=True,
            task=scene.task,
            check=self._check,
            extent=(float(low[0]), float(low[1]), float(high[0]), float(high[1])),
        )

    @property
    def scene(self) -> Scene:
        """The simulated world."""
        return self._scene

    @property
    def config(self) -> SimConfig:
        """Simulator settings."""
        return self._config

    @property
    def model(self) -> UnicycleModel:
        """The robot's dynamics model (shared with the MPC)."""
        return self._model

    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return self._time

    @property
    def state(self) -> RobotState:
        """The true robot state (without observation noise)."""
        x, y, theta, v = self._state.tolist()
        return RobotState(x=x, y=y, theta=theta, v=v, omega=self._omega)

    @property
    def humans(self) -> tuple[HumanState, ...]:
        """The true state of every pedestrian."""
        return self._human_states(self._crowd.pos, self._crowd.vel, None)

    @property
    def human_goals(self) -> FloatArray:
        """Where each pedestrian is walking to, ``(n, 2)``, in the order of :attr:`humans`."""
        goals: FloatArray = self._crowd.goal.copy()
        return goals

    @property
    def arrivals(self) -> int:
        """How many times a pedestrian reached its goal in this episode."""
        return self._arrivals

    @property
    def collisions(self) -> int:
        """Number of collision events (contacts started) in this episode."""
        return self._collisions

    @property
    def terminated(self) -> bool:
        """Whether the task was reached (see :attr:`Scene.success`)."""
        return self._terminated

    @property
    def truncated(self) -> bool:
        """Whether the time limit was reached before the task."""
        return not self._terminated and self._time >= self._config.max_time - 1e-9

    @property
    def done(self) -> bool:
        """Whether the episode is over (task reached or time limit)."""
        return self._terminated or self.truncated

    @property
    def success(self) -> bool:
        """Whether the task was reached; collisions are counted separately."""
        return self._terminated

    # --- lifecycle ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None) -> Observation:
        """Start a new episode: robot at the scene's start at rest, a fresh crowd.

        Args:
            seed: Seed for this and following episodes. Without one, the first episode uses
                the constructor's seed and later ones continue its random stream.

        Returns:
            The first observation.
        """
        self._check_open()
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        elif self._rng is None:
            self._rng = np.random.default_rng(self._seed)
        world_seed, noise_seed = self._rng.integers(0, 2**63 - 1, size=2).tolist()
        self._world_rng = np.random.default_rng(world_seed)
        self._noise_rng = np.random.default_rng(noise_seed)
        sx, sy, stheta = self._scene.start
        self._state = np.array([sx, sy, stheta, 0.0])
        self._omega = 0.0
        self._time = 0.0
        self._steps = 0
        self._collision = False
        self._collisions = 0
        self._arrivals = 0
        self._terminated = False
        self._spawn_crowd()
        self._wall_dist = self._walls.point_distances(sx, sy)
        self._ready = True
        self._last = self._observe()
        return self._last

    def step(self, command: Command) -> Observation:
        """Apply ``command`` for one period ``dt`` and return the next observation.

        Inputs are clipped to the actuator limits. Stepping past the end of an episode is
        allowed (the world keeps running); check :attr:`done`.

        Raises:
            RobotError: Before :meth:`reset`, after :meth:`close`, or for a non-finite command.
        """
        self._check_open()
        if not self._ready:
            raise RobotError("call reset() before step()")
        if not isinstance(command, Command):
            raise RobotError(f"step() needs a Command, got {type(command).__name__}")
        if not (math.isfinite(command.a) and math.isfinite(command.omega)):
            raise RobotError(f"command must be finite, got {command!r}")
        dt = self._config.dt
        omega_max = self._config.limits.omega_max
        old_xy = self._state[:2]
        old_humans = self._crowd.pos  # the crowd step replaces this array, never mutates it
        self._state = self._model.step(self._state, np.array([command.a, command.omega]), dt)
        self._omega = max(-omega_max, min(omega_max, command.omega))

        crowd = self._crowd
        arrived = crowd.step(
            dt,
            self._walls,
            old_xy,
            self._config.robot_radius,
            self._world_rng,
            robot_next=complex(self._state[0], self._state[1]),
        )
        self._arrivals += len(arrived)
        entered = [i for i in arrived.tolist() if self._arrive(i)]
        if entered:  # a re-entered person did not sweep across the world
            old_humans = old_humans.copy()
            old_humans[entered] = self._crowd.pos[entered]
        self._steps += 1
        self._time = self._steps * dt

        measured = crowd.robot_wall_dist
        if measured is not None:  # measured along with the people's
            self._wall_dist = measured
        else:
            self._wall_dist = self._walls.point_distances(
                float(self._state[0]), float(self._state[1])
            )
        contact = self._contact(old_xy, old_humans, self._wall_dist)
        if contact and not self._collision:
            self._collisions += 1
            logger.debug("collision at t=%.2f s", self._time)
        self._collision = contact
        if not self._terminated and self._task_reached():
            self._terminated = True
        self._last = self._observe()
        return self._last

    def observe(self) -> Observation:
        """The most recent observation (the one ``reset`` or ``step`` returned)."""
        if self._last is None:
            raise RobotError("call reset() before observe()")
        return self._last

    def capture_image(self) -> NDArray[np.uint8]:
        """Render the forward camera view as an RGB ``uint8`` image ``(H, W, 3)``."""
        self._check_open()
        if not self._ready:
            raise RobotError("call reset() before capture_image()")
        x, y, theta, _ = self._state.tolist()
        return render_view(
            self._config.camera,
            (x, y, theta),
            self._walls.segments,
            self._seg_heights,
            self._seg_colors,
            self._crowd.pos,
            self._crowd.radius,
            self._crowd.ids,
        )

    def _release(self) -> None:
        self._ready = False

    def __repr__(self) -> str:
        return (
            f"SimRobot(scene={self._scene.name!r}, humans={self._scene.human_count}, "
            f"dt={self._config.dt}, t={self._time:.2f})"
        )

    # --- internals ------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RobotError("this SimRobot is closed; create a new one")

    def _spawn_crowd(self) -> None:
        crowd = self._crowd
        n = self._scene.human_count
        crowd.pos = np.zeros((n, 2))
        crowd.vel = np.zeros((n, 2))
        crowd.goal = np.zeros((n, 2))
        crowd.speed = np.zeros(n)
        crowd.radius = np.full(n, self._config.human_radius)
        crowd.stop = np.zeros(n, dtype=bool)
        crowd.parked = np.zeros(n, dtype=bool)
        crowd.ids = np.arange(n, dtype=np.int64)
        crowd.group = np.concatenate(
            [np.full(g.count, k, dtype=np.int64) for k, g in enumerate(self._scene.crowd)]
            or [np.zeros(0, dtype=np.int64)]
        )
        self._next_id = n
        rng = self._world_rng
        for i in range(n):
            flow = self._scene.crowd[int(crowd.group[i])].flow
            leg = flow.initial(rng)
            for _ in range(50):
                if leg.start is not None and self._clear(leg.start, i, others=i):
                    break
                leg = flow.initial(rng)
            if leg.start is None:
                raise ConfigError("a pedestrian flow's initial leg must set start")
            crowd.set_leg(i, leg)
        crowd.invalidate()

    def _clear(self, point: tuple[float, float], index: int, *, others: int) -> bool:
        """Whether ``point`` is free: away from the robot, walls and the first ``others`` people."""
        r = self._config.human_radius
        p = np.asarray(point, dtype=float)
        if math.dist(point, self._state[:2].tolist()) < self._config.robot_radius + r + 1.5:
            return False
        if len(self._walls) and float(self._walls.point_distances(p[0], p[1]).min()) < r + 0.05:
            return False
        pos = (
            np.delete(self._crowd.pos[:others], index, axis=0)
            if others > index
            else self._crowd.pos[:others]
        )
        if len(pos):
            gap = np.hypot(*(pos - p).T) - 2 * r
            if float(gap.min()) < 0.1:
                return False
        return True

    def _arrive(self, i: int) -> bool:
        """Give pedestrian ``i`` its next leg; return whether it re-entered elsewhere."""
        crowd = self._crowd
        flow = self._scene.crowd[int(crowd.group[i])].flow
        position = (float(crowd.pos[i, 0]), float(crowd.pos[i, 1]))
        goal = (float(crowd.goal[i, 0]), float(crowd.goal[i, 1]))
        leg = flow.arrival(self._world_rng, position, goal)
        if leg.start is None:
            crowd.set_leg(i, leg)
            return False
        for _ in range(10):
            if leg.start is not None and self._clear(leg.start, i, others=len(crowd)):
                break
            leg = flow.arrival(self._world_rng, position, goal)
        else:
            return False  # no free entry point now: try again at the next step
        crowd.ids[i] = self._next_id  # a person re-entering is a new track
        self._next_id += 1
        crowd.set_leg(i, leg)
        return True

    def _contact(self, old_xy: FloatArray, old_humans: FloatArray, wall_dist: FloatArray) -> bool:
        """Whether the robot touched a person or a wall during the last step (swept check)."""
        rr = self._config.robot_radius
        new_xy = self._state[:2]
        if wall_dist.size:
            nearest = float(wall_dist.min())
            if nearest < rr:
                return True
            step = math.hypot(new_xy[0] - old_xy[0], new_xy[1] - old_xy[1])
            if step >= nearest and bool(self._walls.crossed(old_xy[None, :], new_xy[None, :])[0]):
                return True
        n = len(self._crowd)
        if n == 0 or old_humans.shape[0] != n:
            return False
        # Nobody can have reached the robot if the gap exceeded both moves together.
        robot_move = math.hypot(new_xy[0] - old_xy[0], new_xy[1] - old_xy[1])
        if self._crowd.robot_gap > robot_move + self._crowd.max_move:
            return False
        # Relative motion is linear within a step: minimum distance over the segment.
        d0 = old_humans - old_xy
        dd = (self._crowd.pos - new_xy) - d0
        denom = np.einsum("ni,ni->n", dd, dd)
        s = -np.einsum("ni,ni->n", d0, dd) / np.maximum(denom, 1e-12)
        np.maximum(s, 0.0, out=s)
        np.minimum(s, 1.0, out=s)
        closest = d0 + s[:, None] * dd
        dist2 = np.einsum("ni,ni->n", closest, closest)
        limit = self._crowd.radius + rr
        return bool((dist2 < limit * limit).any())

    def _task_reached(self) -> bool:
        scene = self._scene
        xy = self._state[:2]
        target = self._target
        if target is not None:
            return math.hypot(target[0] - xy[0], target[1] - xy[1]) < self._config.goal_tolerance
        if scene.success == "follow" and scene.task.follow_id is not None:
            hits = np.flatnonzero(self._crowd.ids == scene.task.follow_id)
            if len(hits) == 0:
                return False
            k = int(hits[0])
            if not self._crowd.parked[k]:
                return False
            return float(np.hypot(*(self._crowd.pos[k] - xy))) < self._config.follow_distance
        return False

    def _human_states(
        self, pos: FloatArray, vel: FloatArray, mask: NDArray[np.bool_] | None
    ) -> tuple[HumanState, ...]:
        ids, radii = self._crowd.ids, self._crowd.radius
        if mask is not None:
            ids, radii, pos, vel = ids[mask], radii[mask], pos[mask], vel[mask]
        p = pos.tolist()
        v = vel.tolist()
        return tuple(
            HumanState(id=i, x=pp[0], y=pp[1], vx=vv[0], vy=vv[1], radius=r)
            for i, pp, vv, r in zip(ids.tolist(), p, v, radii.tolist(), strict=True)
        )

    def _observe(self) -> Observation:
        cfg = self._config
        noise = cfg.noise
        x, y, theta, v = self._state.tolist()
        pos, vel = self._crowd.pos, self._crowd.vel
        n = len(self._crowd)
        if noise.enabled:
            rng = self._noise_rng
            x += (
                float(rng.normal(0.0, noise.robot_position_std))
                if noise.robot_position_std
                else 0.0
            )
            y += (
                float(rng.normal(0.0, noise.robot_position_std))
                if noise.robot_position_std
                else 0.0
            )
            theta += (
                float(rng.normal(0.0, noise.robot_heading_std)) if noise.robot_heading_std else 0.0
            )
            v += float(rng.normal(0.0, noise.robot_speed_std)) if noise.robot_speed_std else 0.0
            if n and noise.human_position_std:
                pos = pos + rng.normal(0.0, noise.human_position_std, size=pos.shape)
            if n and noise.human_velocity_std:
                vel = vel + rng.normal(0.0, noise.human_velocity_std, size=vel.shape)
        mask: NDArray[np.bool_] | None = None
        if not math.isinf(cfg.sensing_radius):
            rel = self._crowd.pos - self._state[:2]
            mask = np.einsum("ni,ni->n", rel, rel) < cfg.sensing_radius**2
        humans = self._human_states(pos, vel, mask)
        obstacles = self._walls.segments[self._wall_dist < cfg.obstacle_radius]
        return Observation(
            time=self._time,
            robot=RobotState(x=x, y=y, theta=theta, v=v, omega=self._omega),
            humans=humans,
            obstacles=obstacles,
            collision=self._collision,
        )


class SceneCheck:
    """A scenario's success rule (:attr:`Scene.success`) as a
    :class:`~heyrobot.task.TaskCheck`: done when the simulator says the episode is over
    (the task reached or the time limit), succeeded when the task was reached.

    It reads the simulator's own state (the person being followed has stopped for good,
    which an observation cannot tell); the task argument is not used.
    """

    def __init__(self, robot: SimRobot) -> None:
        self._robot = robot

    def done(self, observation: Observation, task: Task) -> bool:
        """:attr:`SimRobot.done`."""
        return self._robot.done

    def succeeded(self, observation: Observation, task: Task) -> bool:
        """:attr:`SimRobot.success`."""
        return self._robot.success
