"""The flat observation vector: its layout and how it is computed from an Observation."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot._validate import is_int
from heyrobot.errors import ConfigError
from heyrobot.robots import Observation, RobotState
from heyrobot.task import Task

__all__ = ["ObservationLayout", "PathTracker", "TaskMode", "encode_observation"]


TaskMode = Literal["path", "goal", "follow", "none"]
"""What progress is measured against: a reference path, a goal, a person to follow, or
nothing."""

ROBOT_FEATURES = ("v", "omega", "heading_sin", "heading_cos", "lateral", "to_go", "time_fraction")
PERSON_FEATURES = ("x", "y", "vx", "vy", "radius", "present")
MAX_PEOPLE = 64
MAX_LOOKAHEAD = 16


def _slot_names(prefix: str, count: int, features: Sequence[str]) -> list[str]:
    return [f"{prefix}{i}_{feature}" for i in range(count) for feature in features]


@dataclass(frozen=True, kw_only=True)
class ObservationLayout:
    """Where each feature sits in the flat observation vector.

    Blocks, in order: ``robot`` (7 values), ``people`` (6 per person slot), ``path``
    (2 per look-ahead distance), ``goal`` (3) and ``wall`` (3). Everything is in the robot's
    frame (x forward, y to the left), in metres, m/s and radians; see ``docs/gym.md``.
    """

    n_people: int = 6
    """Number of person slots K (the K nearest people, nearest first)."""
    lookahead: tuple[float, ...] = (1.0, 2.0, 4.0, 8.0)
    """Distances ahead along the path (or towards the target) of the look-ahead points [m]."""
    names: tuple[str, ...] = field(init=False)
    """One name per entry, e.g. ``"v"``, ``"person0_x"``, ``"lookahead1_y"``, ``"goal_x"``."""
    blocks: Mapping[str, slice] = field(init=False)
    """The slice of each block: ``robot``, ``people``, ``path``, ``goal``, ``wall``."""

    def __post_init__(self) -> None:
        count = self.n_people
        if not is_int(count) or not 0 <= count <= MAX_PEOPLE:
            raise ConfigError(f"n_people must be an integer in 0..{MAX_PEOPLE}, got {count!r}")
        try:
            distances = tuple(float(d) for d in self.lookahead)
        except (TypeError, ValueError):
            raise ConfigError(
                f"lookahead must be a sequence of distances, got {self.lookahead!r}"
            ) from None
        if len(distances) > MAX_LOOKAHEAD or not all(
            math.isfinite(d) and 0.0 < d <= 100.0 for d in distances
        ):
            raise ConfigError(
                f"lookahead must be at most {MAX_LOOKAHEAD} distances in (0, 100] m, "
                f"got {self.lookahead!r}"
            )
        object.__setattr__(self, "lookahead", distances)
        names = list(ROBOT_FEATURES)
        starts = {"robot": 0, "people": len(names)}
        names += _slot_names("person", count, PERSON_FEATURES)
        starts["path"] = len(names)
        names += _slot_names("lookahead", len(distances), ("x", "y"))
        starts["goal"] = len(names)
        names += ["goal_x", "goal_y", "goal_present"]
        starts["wall"] = len(names)
        names += ["wall_x", "wall_y", "wall_present"]
        order = ("robot", "people", "path", "goal", "wall")
        ends = [starts[k] for k in order[1:]] + [len(names)]
        blocks = {k: slice(starts[k], end) for k, end in zip(order, ends, strict=True)}
        object.__setattr__(self, "names", tuple(names))
        object.__setattr__(self, "blocks", MappingProxyType(blocks))

    def __reduce__(self) -> tuple[Callable[..., ObservationLayout], tuple[int, tuple[float, ...]]]:
        # Copied and pickled by its two arguments: the derived ``blocks`` is a read-only
        # mapping, which neither copy nor pickle handles.
        return _layout_from, (self.n_people, self.lookahead)

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return len(self.names)

    def index(self, name: str) -> int:
        """Position of the feature ``name`` in the vector.

        Raises:
            ConfigError: For an unknown name.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise ConfigError(f"no observation feature named {name!r}") from None

    def bounds(
        self, *, extent: float, speed: float, v_range: tuple[float, float], omega_max: float
    ) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of every entry.

        Args:
            extent: Bound of every relative position [m].
            speed: Bound of every relative velocity component [m/s].
            v_range: The robot's speed range ``(v_min, v_max)`` [m/s].
            omega_max: The robot's largest angular speed [rad/s].
        """
        low = np.empty(self.size)
        high = np.empty(self.size)
        robot = {
            "v": v_range,
            "omega": (-omega_max, omega_max),
            "heading_sin": (-1.0, 1.0),
            "heading_cos": (-1.0, 1.0),
            "lateral": (-extent, extent),
            "to_go": (0.0, extent),
            "time_fraction": (0.0, 1.0),
        }
        for i, name in enumerate(self.names):
            if name in robot:
                low[i], high[i] = robot[name]
            elif name.endswith(("_present",)):
                low[i], high[i] = 0.0, 1.0
            elif name.endswith("_radius"):
                low[i], high[i] = 0.0, 5.0
            elif name.endswith(("_vx", "_vy")):
                low[i], high[i] = -speed, speed
            else:
                low[i], high[i] = -extent, extent
        return low, high


def _layout_from(n_people: int, lookahead: tuple[float, ...]) -> ObservationLayout:
    return ObservationLayout(n_people=n_people, lookahead=lookahead)


class PathTracker:
    """Arc-length progress of a point along a polyline, searched near the previous value.

    The first projection (after :meth:`reset`) searches the whole path; later ones only the
    stretch from ``back`` metres behind to ``ahead`` metres beyond the previous progress, so a
    path that passes close to itself does not make the progress jump.
    """

    def __init__(self, path: FloatArray, *, ahead: float = 5.0, back: float = 1.0) -> None:
        """Store the path.

        Args:
            path: Way-points ``(P, 2)`` with at least two distinct points.
            ahead: Search window beyond the previous progress [m].
            back: Search window behind the previous progress [m].

        Raises:
            ConfigError: If the path has fewer than two distinct points.
        """
        points = np.asarray(path, dtype=float).reshape(-1, 2)
        if len(points) > 1:
            keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-9])
            points = points[keep]
        if len(points) < 2:
            raise ConfigError("a path needs at least two distinct points")
        self.points = points
        self.start = points[:-1]
        self.delta = np.diff(points, axis=0)
        self.length2 = np.einsum("ij,ij->i", self.delta, self.delta)
        lengths = np.sqrt(self.length2)
        self.cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
        self.total = float(self.cumulative[-1])
        self.ahead = ahead
        self.back = back
        self.s: float | None = None

    def reset(self) -> None:
        """Forget the previous progress (the next projection searches the whole path)."""
        self.s = None

    def project(self, x: float, y: float) -> tuple[float, float, float]:
        """Progress ``s`` [m], signed lateral offset (left positive) [m] and path heading [rad].

        Also stores ``s`` as the previous progress.
        """
        if self.s is None:
            candidates = np.arange(len(self.start))
        else:
            low, high = self.s - self.back, self.s + self.ahead
            mask = (self.cumulative[1:] >= low) & (self.cumulative[:-1] <= high)
            candidates = np.flatnonzero(mask)
            if len(candidates) == 0:
                candidates = np.arange(len(self.start))
        start = self.start[candidates]
        delta = self.delta[candidates]
        rel = np.array([x, y]) - start
        t = np.clip(np.einsum("ij,ij->i", rel, delta) / self.length2[candidates], 0.0, 1.0)
        offset = rel - t[:, None] * delta
        distance2 = np.einsum("ij,ij->i", offset, offset)
        best = int(np.argmin(distance2))
        k = int(candidates[best])
        length = math.sqrt(float(self.length2[k]))
        s = float(self.cumulative[k] + t[best] * length)
        dx, dy = float(delta[best, 0]), float(delta[best, 1])
        lateral = (dx * float(offset[best, 1]) - dy * float(offset[best, 0])) / length
        self.s = s
        return s, lateral, math.atan2(dy, dx)

    def point_at(self, s: FloatArray) -> FloatArray:
        """Points ``(n, 2)`` at arc lengths ``s`` (clipped to the path)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.total)
        k = np.clip(np.searchsorted(self.cumulative, s, side="right") - 1, 0, len(self.start) - 1)
        seg = np.sqrt(self.length2[k])
        t = np.clip((s - self.cumulative[k]) / seg, 0.0, 1.0)
        result: FloatArray = self.start[k] + t[:, None] * self.delta[k]
        return result


def task_mode(task: Task) -> TaskMode:
    """What progress is measured against for ``task``."""
    if len(task.path) >= 2 and np.ptp(task.path, axis=0).max() > 1e-9:
        return "path"
    if task.goal is not None:
        return "goal"
    if task.follow_id is not None:
        return "follow"
    return "none"


def _to_robot_frame(points: FloatArray, robot: RobotState) -> FloatArray:
    c, s = math.cos(robot.theta), math.sin(robot.theta)
    dx = points[..., 0] - robot.x
    dy = points[..., 1] - robot.y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _nearest_wall_point(segments: FloatArray, x: float, y: float) -> FloatArray | None:
    if len(segments) == 0:
        return None
    start = segments[:, 0]
    delta = segments[:, 1] - start
    length2 = np.maximum(np.einsum("ij,ij->i", delta, delta), 1e-18)
    t = np.clip(np.einsum("ij,ij->i", np.array([x, y]) - start, delta) / length2, 0.0, 1.0)
    closest = start + t[:, None] * delta
    distance2 = np.einsum("ij,ij->i", closest - [x, y], closest - [x, y])
    nearest: FloatArray = closest[int(np.argmin(distance2))]
    return nearest


def encode_observation(
    obs: Observation,
    layout: ObservationLayout,
    *,
    mode: TaskMode,
    tracker: PathTracker | None,
    target: tuple[float, float] | None,
    max_time: float,
    follow_id: int | None = None,
) -> FloatArray:
    """The feature vector (float64, unclipped) of ``obs``; see :class:`ObservationLayout`.

    Args:
        obs: The observation.
        layout: Where each feature goes.
        mode: What progress is measured against.
        tracker: The path tracker (``mode == "path"``); its progress is updated.
        target: The point the task ends at (path end or goal); ignored when following.
        max_time: The episode's time limit [s].
        follow_id: Track id of the person to follow (``mode == "follow"``).
    """
    robot = obs.robot
    out = np.zeros(layout.size)
    here = np.array([robot.x, robot.y])

    # --- where the task leads -------------------------------------------------------------
    reference = robot.theta
    lateral = 0.0
    to_go = 0.0
    lookahead = np.zeros((len(layout.lookahead), 2))
    goal: FloatArray | None = None
    if mode == "follow":
        followed = [h for h in obs.humans if h.id == follow_id]
        target = (followed[0].x, followed[0].y) if followed else None
    if mode == "path" and tracker is not None:
        s, lateral, reference = tracker.project(robot.x, robot.y)
        to_go = tracker.total - s
        if len(layout.lookahead):
            lookahead = tracker.point_at(s + np.asarray(layout.lookahead))
        goal = np.asarray(target if target is not None else tracker.points[-1], dtype=float)
    elif mode in ("goal", "follow") and target is not None:
        goal = np.asarray(target, dtype=float)
        offset = goal - here
        to_go = float(math.hypot(offset[0], offset[1]))
        if to_go > 1e-9:
            reference = math.atan2(offset[1], offset[0])
            steps = np.minimum(np.asarray(layout.lookahead), to_go) / to_go
            lookahead = here + steps[:, None] * offset
        else:
            lookahead = np.tile(here, (len(layout.lookahead), 1))
    error = _wrap(robot.theta - reference)
    out[0:7] = (
        robot.v,
        robot.omega,
        math.sin(error),
        math.cos(error),
        lateral,
        to_go,
        min(max(obs.time / max_time, 0.0), 1.0) if max_time > 0 else 0.0,
    )

    # --- the K nearest people -------------------------------------------------------------
    people = layout.blocks["people"]
    if layout.n_people and obs.humans:
        state = np.array([(h.x, h.y, h.vx, h.vy, h.radius) for h in obs.humans], dtype=float)
        distance2 = (state[:, 0] - robot.x) ** 2 + (state[:, 1] - robot.y) ** 2
        order = np.argsort(distance2, kind="stable")[: layout.n_people]
        chosen = state[order]
        rel = _to_robot_frame(chosen[:, :2], robot)
        c, s_ = math.cos(robot.theta), math.sin(robot.theta)
        wvx = chosen[:, 2] - robot.v * c
        wvy = chosen[:, 3] - robot.v * s_
        block = np.zeros((layout.n_people, len(PERSON_FEATURES)))
        block[: len(order), 0:2] = rel
        block[: len(order), 2] = c * wvx + s_ * wvy
        block[: len(order), 3] = -s_ * wvx + c * wvy
        block[: len(order), 4] = chosen[:, 4]
        block[: len(order), 5] = 1.0
        out[people] = block.reshape(-1)

    # --- path look-ahead and goal ---------------------------------------------------------
    if mode == "path" or goal is not None:
        out[layout.blocks["path"]] = _to_robot_frame(lookahead, robot).reshape(-1)
    if goal is not None:
        gx, gy = _to_robot_frame(goal, robot).tolist()
        out[layout.blocks["goal"]] = (gx, gy, 1.0)

    # --- the nearest wall -----------------------------------------------------------------
    wall = _nearest_wall_point(obs.obstacles, robot.x, robot.y)
    if wall is not None:
        wx, wy = _to_robot_frame(wall, robot).tolist()
        out[layout.blocks["wall"]] = (wx, wy, 1.0)
    return out
