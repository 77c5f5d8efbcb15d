"""``HeyRobotEnv``: a named scenario of the simulator as a Gymnasium environment."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError, MissingExtraError
from heyrobot.gym._features import ObservationLayout, PathTracker, encode_observation, task_mode
from heyrobot.gym._render import TopView, check_render_size
from heyrobot.gym._reward import RewardWeights
from heyrobot.metrics import (
    INTIMATE_DISTANCE,
    closing_speed,
    contacts_at_fault,
    free_space,
    step_contacts,
)
from heyrobot.robots import Command, HumanState, Observation, RobotState
from heyrobot.robots.sim import SimRobot

__all__ = ["HeyRobotEnv"]

logger = logging.getLogger(__name__)

ObsType = NDArray[np.float32]
ActType = NDArray[np.float32]

_RENDER_MODES = ("rgb_array", "human")
_RESET_OPTIONS: frozenset[str] = frozenset()


def _speed_bound(robot: SimRobot) -> float:
    limits = robot.config.limits
    return max(abs(limits.v_min), abs(limits.v_max)) + 10.0  # people walk below 10 m/s


def _extent(robot: SimRobot) -> float:
    """A bound of every relative position in the scene [m] (its diagonal plus a margin)."""
    scene = robot.scene
    points = [np.asarray(scene.start[:2], dtype=float).reshape(1, 2)]
    if len(scene.all_segments):
        points.append(scene.all_segments.reshape(-1, 2))
    if len(scene.task.path):
        points.append(scene.task.path)
    if scene.task.goal is not None:
        points.append(np.asarray(scene.task.goal, dtype=float).reshape(1, 2))
    cloud = np.concatenate(points)
    diagonal = float(np.hypot(*np.ptp(cloud, axis=0)))
    return max(diagonal, 10.0) + 10.0


def _wall_contact(segments: FloatArray, p0: FloatArray, p1: FloatArray, radius: float) -> bool:
    """Whether the robot's disc at ``p1`` touches a segment, or its move crossed one."""
    if len(segments) == 0:
        return False
    start = segments[:, 0]
    delta = segments[:, 1] - start
    length2 = np.maximum(np.einsum("ij,ij->i", delta, delta), 1e-18)
    t = np.clip(np.einsum("ij,ij->i", p1 - start, delta) / length2, 0.0, 1.0)
    offset = p1 - (start + t[:, None] * delta)
    if float(np.min(np.einsum("ij,ij->i", offset, offset))) < radius * radius:
        return True
    move = p1 - p0
    r0 = p0 - start
    r1 = p1 - start
    side0 = delta[:, 0] * r0[:, 1] - delta[:, 1] * r0[:, 0]
    side1 = delta[:, 0] * r1[:, 1] - delta[:, 1] * r1[:, 0]
    end0 = move[0] * -r0[:, 1] + move[1] * r0[:, 0]
    end1 = move[0] * (delta[:, 1] - r0[:, 1]) - move[1] * (delta[:, 0] - r0[:, 0])
    return bool(np.any((side0 * side1 < 0.0) & (end0 * end1 < 0.0)))


class HeyRobotEnv(gymnasium.Env[ObsType, ActType]):
    """A named scenario of the simulator (:func:`heyrobot.scenarios.make`) as a Gymnasium env.

    The action is the robot's command ``(a, omega)`` (linear acceleration [m/s^2], angular
    speed [rad/s]) within its actuator limits; actions outside are clipped. The observation is
    a flat ``float32`` vector laid out by :attr:`layout` (:class:`ObservationLayout`): the
    robot's state relative to its task, the K nearest people, look-ahead points of the path,
    the goal and the nearest wall, all in the robot's frame (computed from the simulator's
    :class:`~heyrobot.robots.Observation`, noise included when the scenario adds some). The
    reward (:class:`RewardWeights`) and the metrics in ``info`` use the true state.

    An episode terminates when the task is reached (and, with ``terminate_on_contact``, at the
    first contact that is the robot's fault, with a person or a wall); it is truncated at the
    scenario's time limit (``max_time``). ``reset(seed=s)`` gives the same world as
    ``heyrobot.scenarios.make(name, seed=s).reset()``.

    The full simulator observation, which a model-based controller needs, is
    :attr:`observation` (``env.unwrapped.observation``); the simulator itself is
    :attr:`robot`.

    Args:
        scenario: A registered scenario name (:func:`heyrobot.scenarios.names`).
        render_mode: ``None``, ``"rgb_array"`` (a top view, ``(H, W, 3)`` ``uint8``, numpy
            only) or ``"human"`` (that view in a matplotlib window; needs the ``plot`` extra).
        scenario_options: Options of the scenario (:func:`heyrobot.scenarios.options_of`),
            e.g. ``{"humans": 20}``.
        n_people: Number K of person slots in the observation (the K nearest people).
        lookahead: Distances [m] ahead along the path (or towards the goal) of the look-ahead
            points in the observation.
        reward: Weights of the reward terms (default :class:`RewardWeights`).
        terminate_on_contact: End the episode at the first contact that is the robot's fault.
        render_size: The size of rendered images: an integer, the pixels along the scene's
            longer side (the shorter side padded so that the picture is at most 16:9 and
            both sides are multiples of 16), or ``(width, height)``, each a multiple of 16
            (the scene fitted and centred in it).
        normalize_actions: Take actions in ``[-1, 1]`` (mapped linearly onto the actuator
            limits) instead of physical units.

    Raises:
        ScenarioError: For an unknown scenario or option.
        ConfigError: For an invalid argument.
        MissingExtraError: For ``render_mode="human"`` without matplotlib.
    """

    metadata: dict[str, Any] = {"render_modes": list(_RENDER_MODES), "render_fps": 10}

    def __init__(
        self,
        scenario: str = "corridor",
        *,
        render_mode: str | None = None,
        scenario_options: Mapping[str, Any] | None = None,
        n_people: int = 6,
        lookahead: Sequence[float] = (1.0, 2.0, 4.0, 8.0),
        reward: RewardWeights | None = None,
        terminate_on_contact: bool = False,
        render_size: int | tuple[int, int] = 480,
        normalize_actions: bool = False,
    ) -> None:
        from heyrobot import scenarios

        if render_mode is not None and render_mode not in _RENDER_MODES:
            raise ConfigError(
                f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}"
            )
        if scenario_options is not None and not isinstance(scenario_options, Mapping):
            raise ConfigError("scenario_options must be a mapping of option names to values")
        if reward is None:
            reward = RewardWeights()
        if not isinstance(reward, RewardWeights):
            raise ConfigError(f"reward must be a RewardWeights, got {type(reward).__name__}")
        if not isinstance(terminate_on_contact, bool):
            raise ConfigError("terminate_on_contact must be True or False")
        if not isinstance(normalize_actions, bool):
            raise ConfigError("normalize_actions must be True or False")
        check_render_size(render_size)
        if not isinstance(scenario, str):
            raise ConfigError(f"scenario must be a scenario name, got {scenario!r}")
        self._layout = ObservationLayout(n_people=n_people, lookahead=tuple(lookahead))
        self._pyplot: Any = _pyplot() if render_mode == "human" else None
        self._robot = scenarios.make(scenario, **dict(scenario_options or {}))
        self._scenario = scenario
        self._weights = reward
        self._terminate_on_contact = terminate_on_contact
        self.render_mode = render_mode
        config = self._robot.config
        self._dt = config.dt
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / config.dt))}
        limits = config.limits
        self._a_scale = max(abs(limits.a_min), abs(limits.a_max))
        self._omega_max = limits.omega_max
        self._action_low = np.array([limits.a_min, -limits.omega_max], dtype=np.float32)
        self._action_high = np.array([limits.a_max, limits.omega_max], dtype=np.float32)
        self._normalized = normalize_actions
        if normalize_actions:
            self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(2,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(
                low=self._action_low, high=self._action_high, dtype=np.float32
            )
        low, high = self._layout.bounds(
            extent=_extent(self._robot),
            speed=_speed_bound(self._robot),
            v_range=(limits.v_min, limits.v_max),
            omega_max=limits.omega_max,
        )
        self._low, self._high = low, high
        self.observation_space = spaces.Box(
            low=low.astype(np.float32), high=high.astype(np.float32), dtype=np.float32
        )
        scene = self._robot.scene
        self._mode = task_mode(scene.task)
        self._target = scene.target
        if self._target is None and self._mode == "goal" and scene.task.goal is not None:
            self._target = (float(scene.task.goal[0]), float(scene.task.goal[1]))
        if self._target is None and self._mode == "path":
            end = scene.task.path[-1]
            self._target = (float(end[0]), float(end[1]))
        ahead = max(5.0, 5.0 * limits.v_max * config.dt)
        path = scene.task.path
        self._obs_tracker = PathTracker(path, ahead=ahead) if self._mode == "path" else None
        self._true_tracker = PathTracker(path, ahead=ahead) if self._mode == "path" else None
        self._segments = np.asarray(scene.all_segments, dtype=float)
        self._view: TopView | None = None
        self._render_size = render_size
        if render_mode is not None:
            self._view = TopView(scene, robot_radius=config.robot_radius, size=render_size)
        self._figure: Any = None
        self._image: Any = None
        self._seeded = False
        self._observation: Observation | None = None
        self._vector: ObsType | None = None
        self._contacts_at_fault = 0
        self._contacts_passive = 0
        self._wall_contacts = 0
        self._wall_in_contact = False
        self._success_paid = False
        self._episode_progress = 0.0
        self._episode_min_gap = math.inf
        self._progress_state = 0.0
        self._last_humans: dict[int, tuple[float, float]] = {}

    # --- properties -----------------------------------------------------------------------
    @property
    def robot(self) -> SimRobot:
        """The simulator (true state: ``robot.state``, ``robot.humans``; camera:
        ``robot.capture_image()``)."""
        return self._robot

    @property
    def observation(self) -> Observation:
        """The latest simulator observation (what ``reset`` or ``step`` encoded).

        Raises:
            ConfigError: Before the first :meth:`reset`.
        """
        if self._observation is None:
            raise ConfigError("call reset() before reading the observation")
        return self._observation

    @property
    def action_bounds(self) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Lowest and highest command ``(a, omega)`` in physical units: the robot's actuator
        limits (the action space itself is ``[-1, 1]`` with ``normalize_actions``)."""
        return self._action_low.copy(), self._action_high.copy()

    @property
    def normalized_actions(self) -> bool:
        """Whether actions are in ``[-1, 1]`` (``normalize_actions=True``)."""
        return self._normalized

    def observation_for(self, vector: object) -> Observation:
        """The simulator observation behind a flat observation this environment returned.

        A model-based controller (:class:`MPCPolicy`) plans from the full observation (every
        person, the walls, the task), which the flat vector only summarises. The environment
        keeps the one behind its latest vector.

        Args:
            vector: A flat observation.

        Raises:
            ConfigError: Before the first :meth:`reset`, or if ``vector`` is not the latest
                observation of this environment (a stored one, another environment's, or one
                changed by an observation wrapper).
        """
        latest = self._vector
        if latest is None or self._observation is None:
            raise ConfigError("call reset() before asking for the observation behind a vector")
        try:
            given = np.asarray(vector, dtype=np.float32)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"the observation must be a vector of numbers: {exc}") from None
        if given.shape != latest.shape:
            raise ConfigError(f"the observation must have shape {latest.shape}, got {given.shape}")
        if not np.array_equal(given, latest):
            raise ConfigError(
                "this observation is not the latest of its environment (a stored one, another "
                "environment's, or changed by an observation wrapper): the simulator "
                "observation behind it is not kept; plan from a heyrobot.robots.Observation "
                "instead"
            )
        return self._observation

    @property
    def layout(self) -> ObservationLayout:
        """Where each feature sits in the observation vector."""
        return self._layout

    @property
    def scenario(self) -> str:
        """The scenario's name."""
        return self._scenario

    @property
    def reward_weights(self) -> RewardWeights:
        """The weights of the reward terms."""
        return self._weights

    @property
    def task_mode(self) -> str:
        """What progress is measured against: ``"path"``, ``"goal"``, ``"follow"`` or
        ``"none"``."""
        return self._mode

    # --- gymnasium API --------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsType, dict[str, Any]]:
        """Start a new episode.

        Args:
            seed: Seed of this episode's world; without one, the first reset draws a seed from
                the environment's generator and later ones continue the simulator's stream.
            options: Takes no keys (``None`` and ``{}`` are accepted; the world is chosen by
                the scenario and its options, set when the environment is made).

        Returns:
            The first observation and the ``info`` dictionary (see ``docs/gym.md``).

        Raises:
            ConfigError: For an unknown option.
        """
        super().reset(seed=seed)
        if options:
            unknown = sorted(str(key) for key in options if key not in _RESET_OPTIONS)
            if unknown:
                raise ConfigError(f"unknown reset option(s): {', '.join(unknown)}")
        if seed is not None:
            sim_seed: int | None = int(seed)
        elif not self._seeded:
            sim_seed = int(self.np_random.integers(0, 2**63 - 1))
        else:
            sim_seed = None
        self._seeded = True
        obs = self._robot.reset(seed=sim_seed)
        self._reset_state()
        self._observation = obs
        if self._obs_tracker is not None and self._true_tracker is not None:
            self._obs_tracker.reset()
            self._true_tracker.reset()
        state = self._robot.state
        humans = self._robot.humans
        self._progress_state = self._progress_measure(state, humans)
        self._last_humans = {h.id: (h.x, h.y) for h in humans}
        gap = self._min_gap(state, humans)
        self._episode_min_gap = gap
        info = self._info(obs, progress=0.0, gap=gap, terms=dict.fromkeys(self._TERMS, 0.0))
        if self.render_mode == "human":
            self._render_human()
        return self._remember(obs), info

    def step(self, action: ActType) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply ``(a, omega)`` for one control period.

        Returns:
            ``(observation, reward, terminated, truncated, info)``.

        Raises:
            ConfigError: For an action that is not two finite numbers.
            RobotError: Before :meth:`reset` or after :meth:`close`.
        """
        a, omega = self._action(action)
        robot = self._robot
        before = robot.state
        old_humans = self._last_humans
        obs = robot.step(Command(a=a, omega=omega))
        self._observation = obs
        after = robot.state
        humans = robot.humans

        at_fault, passive = self._person_contacts(before, after, old_humans, humans)
        wall_now = _wall_contact(
            self._segments,
            np.array([before.x, before.y]),
            np.array([after.x, after.y]),
            robot.config.robot_radius,
        )
        wall_new = wall_now and not self._wall_in_contact
        self._wall_in_contact = wall_now
        self._contacts_at_fault += at_fault
        self._contacts_passive += passive
        self._wall_contacts += int(wall_new)

        progress = self._progress(before, after, humans)
        gap = self._min_gap(after, humans)
        self._episode_min_gap = min(self._episode_min_gap, gap)
        succeeded = robot.success and not self._success_paid
        self._success_paid = self._success_paid or robot.success

        w = self._weights
        intrusion = min(max((INTIMATE_DISTANCE - gap) / INTIMATE_DISTANCE, 0.0), 1.0)
        effort = (a / self._a_scale) ** 2 + (omega / self._omega_max) ** 2
        terms = {
            "progress": w.progress * progress,
            "success": w.success * float(succeeded),
            "contact_at_fault": -w.contact_at_fault * at_fault,
            "contact_passive": -w.contact_passive * passive,
            "wall_contact": -w.wall_contact * float(wall_new),
            "discomfort": -w.discomfort * self._dt * intrusion,
            "effort": -w.effort * self._dt * effort,
        }
        reward = float(sum(terms.values()))
        fault = at_fault > 0 or wall_new
        terminated = bool(robot.terminated or (self._terminate_on_contact and fault))
        truncated = bool(robot.truncated and not terminated)
        self._last_humans = {h.id: (h.x, h.y) for h in humans}
        info = self._info(obs, progress=progress, gap=gap, terms=terms)
        if self.render_mode == "human":
            self._render_human()
        return self._remember(obs), reward, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """The top view (``"rgb_array"``), or ``None`` (``"human"`` draws in its window at
        every step; no render mode: nothing).

        Raises:
            ConfigError: Before the first :meth:`reset`.
        """
        if self.render_mode is None:
            return None
        if self._observation is None:
            raise ConfigError("call reset() before render()")
        if self.render_mode == "human":
            self._render_human()
            return None
        return self._frame()

    def close(self) -> None:
        """Close the window (``"human"``) and the simulator. Safe to call twice."""
        if self._figure is not None and self._pyplot is not None:
            self._pyplot.close(self._figure)
        self._figure = None
        self._image = None
        self._robot.close()

    # --- internals ------------------------------------------------------------------------
    _TERMS = (
        "progress",
        "success",
        "contact_at_fault",
        "contact_passive",
        "wall_contact",
        "discomfort",
        "effort",
    )

    def _reset_state(self) -> None:
        self._contacts_at_fault = 0
        self._contacts_passive = 0
        self._wall_contacts = 0
        self._wall_in_contact = False
        self._success_paid = False
        self._episode_progress = 0.0
        self._episode_min_gap = math.inf
        self._progress_state = 0.0
        self._last_humans = {}

    def _action(self, action: ActType) -> tuple[float, float]:
        try:
            values = np.asarray(action, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"the action must be two numbers (a, omega): {exc}") from None
        if values.shape != (2,):
            raise ConfigError(
                f"the action must be two numbers (a, omega), got shape {np.shape(action)}"
            )
        if not np.all(np.isfinite(values)):
            raise ConfigError(f"the action must be finite, got {values.tolist()}")
        if self._normalized:
            unit = np.clip(values, -1.0, 1.0)
            values = self._action_low + (unit + 1.0) / 2.0 * (self._action_high - self._action_low)
        a, omega = np.clip(values, self._action_low, self._action_high).tolist()
        return float(a), float(omega)

    def _remember(self, obs: Observation) -> ObsType:
        vector = self._encode(obs)
        self._vector = vector.copy()
        return vector

    def _encode(self, obs: Observation) -> ObsType:
        features = encode_observation(
            obs,
            self._layout,
            mode=self._mode,
            tracker=self._obs_tracker,
            target=self._target,
            max_time=self._robot.config.max_time,
            follow_id=self._robot.scene.task.follow_id,
        )
        features = np.nan_to_num(features, nan=0.0)
        clipped: ObsType = np.clip(features, self._low, self._high).astype(np.float32)
        return clipped

    def _followed(self, humans: Sequence[HumanState]) -> HumanState | None:
        follow_id = self._robot.scene.task.follow_id
        for person in humans:
            if person.id == follow_id:
                return person
        return None

    def _progress_measure(self, state: RobotState, humans: Sequence[HumanState]) -> float:
        """The quantity whose change is progress: arc length, or minus the distance to go."""
        if self._mode == "path" and self._true_tracker is not None:
            return self._true_tracker.project(state.x, state.y)[0]
        if self._mode == "goal" and self._target is not None:
            return -math.hypot(self._target[0] - state.x, self._target[1] - state.y)
        return 0.0

    def _progress(
        self, before: RobotState, after: RobotState, humans: Sequence[HumanState]
    ) -> float:
        if self._mode == "follow":
            # How much the robot's own move brought it towards where the person is now
            # (within the follow distance there is nothing more to gain).
            person = self._followed(humans)
            if person is None:
                return 0.0
            near = self._robot.config.follow_distance
            d0 = max(math.hypot(person.x - before.x, person.y - before.y) - near, 0.0)
            d1 = max(math.hypot(person.x - after.x, person.y - after.y) - near, 0.0)
            progress = d0 - d1
        else:
            measure = self._progress_measure(after, humans)
            progress = measure - self._progress_state
            self._progress_state = measure
        self._episode_progress += progress
        return progress

    def _min_gap(self, state: RobotState, humans: Sequence[HumanState]) -> float:
        """The free space to the closest person (:func:`heyrobot.metrics.free_space`)."""
        if not humans:
            return math.inf
        people = np.array([(h.x, h.y) for h in humans], dtype=float)
        radii = np.array([h.radius for h in humans], dtype=float)
        gaps = free_space((state.x, state.y), people, radii, self._robot.config.robot_radius)
        return float(np.min(gaps))

    def _person_contacts(
        self,
        before: RobotState,
        after: RobotState,
        old: Mapping[int, tuple[float, float]],
        humans: Sequence[HumanState],
    ) -> tuple[int, int]:
        """Contacts with people that began during the last step: (at fault, passive).

        The library's one definition (:func:`heyrobot.metrics.step_contacts`, classified by
        :func:`heyrobot.metrics.contacts_at_fault` with its default thresholds), applied to
        the true world.
        """
        if not humans:
            return 0, 0
        new = np.array([(h.x, h.y) for h in humans], dtype=float)
        nowhere = (math.nan, math.nan)  # not there before: the step counts from where it is
        start = np.array([old.get(h.id, nowhere) for h in humans], dtype=float)
        radii = np.array([h.radius for h in humans], dtype=float)
        p0 = np.array([before.x, before.y])
        p1 = np.array([after.x, after.y])
        _, began_mask = step_contacts(p0, p1, start, new, radii + self._robot.config.robot_radius)
        began = np.flatnonzero(began_mask)
        if not len(began):
            return 0, 0
        v0 = np.array([math.cos(before.theta), math.sin(before.theta)]) * before.v
        v1 = np.array([math.cos(after.theta), math.sin(after.theta)]) * after.v
        known = np.where(np.isfinite(start[began]), start[began], new[began])
        closing = np.maximum(closing_speed(p0, v0, known), closing_speed(p1, v1, new[began]))
        speed = max(abs(before.v), abs(after.v))
        fault = contacts_at_fault(np.full(len(began), speed), closing)
        at_fault = int(np.count_nonzero(fault))
        return at_fault, len(began) - at_fault

    def _info(
        self, obs: Observation, *, progress: float, gap: float, terms: Mapping[str, float]
    ) -> dict[str, Any]:
        state = self._robot.state
        return {
            "time": float(obs.time),
            "progress": float(progress),
            "episode_progress": float(self._episode_progress),
            "min_gap": float(gap),
            "episode_min_gap": float(self._episode_min_gap),
            "contacts_at_fault": int(self._contacts_at_fault),
            "contacts_passive": int(self._contacts_passive),
            "wall_contacts": int(self._wall_contacts),
            "collision": bool(obs.collision),
            "speed": abs(float(state.v)),
            "success": bool(self._robot.success),
            # + 0.0 turns a weight times no event (-10 * 0 = -0.0) into a plain 0.0.
            "reward_terms": {name: float(terms[name]) + 0.0 for name in self._TERMS},
        }

    def _frame(self) -> NDArray[np.uint8]:
        if self._view is None:
            self._view = TopView(
                self._robot.scene,
                robot_radius=self._robot.config.robot_radius,
                size=self._render_size,
            )
        return self._view.frame(self._robot.state, self._robot.humans)

    def _render_human(self) -> None:
        plt = self._pyplot
        frame = self._frame()
        if self._figure is None:
            height, width = frame.shape[:2]
            self._figure = plt.figure(figsize=(width / 100.0, height / 100.0), dpi=100)
            axes = self._figure.add_axes((0.0, 0.0, 1.0, 1.0))
            axes.set_axis_off()
            self._image = axes.imshow(frame, interpolation="nearest")
            if _interactive(self._figure):
                plt.show(block=False)
        else:
            self._image.set_data(frame)
        if _interactive(self._figure):
            plt.pause(1.0 / float(self.metadata["render_fps"]))
        else:
            self._figure.canvas.draw()


def _interactive(figure: Any) -> bool:
    """Whether the figure's canvas belongs to a GUI backend (not Agg, PDF, ...)."""
    return getattr(type(figure.canvas), "required_interactive_framework", None) is not None


def _pyplot() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise MissingExtraError(
            'render_mode="human" draws in a matplotlib window: pip install "heyrobot[plot]" '
            '(or use render_mode="rgb_array")'
        ) from exc
    return plt
