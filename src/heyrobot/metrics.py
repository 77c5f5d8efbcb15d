"""Navigation metrics per episode and their aggregation into the paper's table.

Per episode (:func:`episode_metrics`, from arrays of times, robot states, commands and human
positions):

- ``collisions``: number of collision events (a contact that starts; a contact lasting several
  samples counts once). ``collided`` is whether there was at least one.
- ``success``: whether the task was reached (given, or computed from a target point).
- ``duration`` [s]: last time minus first time.
- ``path_length`` [m]: length of the driven polyline.
- ``min_distance`` [m]: the paper's "Min Dist.": the smallest free space to a human
  (:func:`free_space`: centre distance minus robot radius minus human radius; negative when
  the discs overlap; ``inf`` without humans).
- ``mean_speed`` [m/s]: mean of ``|v|`` over the samples.
- ``mean_abs_acceleration`` [m/s^2], ``mean_abs_angular_velocity`` [rad/s]: means of the
  commanded ``|a|`` and ``|omega|``.
- ``mean_abs_jerk`` [m/s^3]: mean of ``|da/dt|`` between consecutive commands.
- ``time_intimate`` / ``time_personal`` [s]: time during which the closest human is nearer
  than 0.45 m / 1.2 m (surface to surface; Hall's intimate and personal zones). Sample ``k``
  stands for the interval ``[t_k, t_k+1)``. ``intimate_s`` is the same time under the name the
  safety reports use.
- ``rms_lateral_offset`` / ``max_lateral_offset`` [m]: root mean square and largest distance
  of the robot from the reference path over the samples (how far it strays from the line it
  was asked to follow; ``nan`` without a path).
- ``heading_reversals``: how often the robot reverses its turn: sign changes of the commanded
  ``omega`` among the commands with ``|omega|`` above :data:`REVERSAL_OMEGA` (0.3 rad/s);
  ``reversals_per_10m`` is that count per 10 m driven (weaving, the opposite of walking a
  smooth line).
- ``at_fault_contacts`` / ``passive_contacts``: contacts with people, split by who caused
  them (see below). **A contact is one definition everywhere** (these metrics, the gym
  reward, the demo's lines, the safety bench, the Rerun view): the robot's disc and a
  person's overlap (:func:`free_space` below 0) at some point of a step, robot and person
  moving linearly between two samples (:func:`step_contacts`); it begins in a step that
  starts without overlap and counts once however long it lasts. Per-sample collision flags
  (a backend's ``Observation.collision``) never hide one: a bumper, or the flag of a backend
  that cannot see the tracked people, knows nothing of them.
- ``collisions``: contact events of any kind: a person contact, or a step the backend's
  collision flags mark (walls, furniture), counted once while they last.

Across episodes (:func:`aggregate`): the collision rate (fraction of episodes with at least one
collision), the success rate, and mean and standard deviation (sample, ``ddof=1``; 0 for a
single episode) of every other metric. :func:`format_table` renders rows the way the paper's
navigation table does: ``14.1 (0.8)``.

Contacts with people are split by who caused them (:func:`classify_contact`, and
:func:`contacts_at_fault` for arrays): a contact is the robot's fault (``"at_fault"``) when, at
the moment of contact, the robot was moving (speed above :data:`CONTACT_SPEED_THRESHOLD`,
0.1 m/s) or its own motion was closing on the person (:func:`closing_speed` above
:data:`FAULT_CLOSING_THRESHOLD`, 0.05 m/s); otherwise the person walked into a robot that
stood still or moved away (``"passive"``). The speed and closing speed are the larger of the
values at the two ends of the step in which the contact begins. The gym's reward applies the
same functions to the true world, step by step.

The metrics are computed from what an episode recorded (the robot's observations); with
observation noise they count what the robot saw.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from heyrobot._fault import (
    CONTACT_CLOSING_THRESHOLD,
    CONTACT_SPEED_THRESHOLD,
    FAULT_CLOSING_THRESHOLD,
    ContactKind,
    classify_contact,
    closing_speed,
    contacts_at_fault,
)
from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

__all__ = [
    "ALL_COLUMNS",
    "CONTACT_CLOSING_THRESHOLD",
    "CONTACT_SPEED_THRESHOLD",
    "FAULT_CLOSING_THRESHOLD",
    "INTIMATE_DISTANCE",
    "PAPER_COLUMNS",
    "PERSONAL_DISTANCE",
    "REVERSAL_OMEGA",
    "SAFETY_COLUMNS",
    "SMOOTHNESS_COLUMNS",
    "Column",
    "ContactKind",
    "EpisodeMetrics",
    "MetricsSummary",
    "Stat",
    "aggregate",
    "classify_contact",
    "closing_speed",
    "contacts_at_fault",
    "episode_metrics",
    "format_row",
    "format_table",
    "free_space",
    "heading_reversals",
    "reached_target",
    "step_contacts",
]


INTIMATE_DISTANCE = 0.45
"""Upper bound of the intimate zone [m] (surface to surface)."""
PERSONAL_DISTANCE = 1.2
"""Upper bound of the personal zone [m] (surface to surface)."""
REVERSAL_OMEGA = 0.3
"""Angular speed [rad/s] above which a commanded turn counts for :attr:`~EpisodeMetrics.
heading_reversals` (smaller corrections are not weaving)."""

Column = Literal[
    "collision_rate",
    "success_rate",
    "duration",
    "path_length",
    "min_distance",
    "mean_speed",
    "mean_abs_acceleration",
    "mean_abs_angular_velocity",
    "mean_abs_jerk",
    "time_intimate",
    "time_personal",
    "at_fault_contacts",
    "passive_contacts",
    "rms_lateral_offset",
    "reversals_per_10m",
]
"""A column of the navigation table."""

PAPER_COLUMNS: tuple[Column, ...] = (
    "collision_rate",
    "duration",
    "path_length",
    "min_distance",
    "mean_speed",
    "mean_abs_acceleration",
    "mean_abs_angular_velocity",
)
"""The columns of the paper's navigation table, in its order."""

ALL_COLUMNS: tuple[Column, ...] = (
    *PAPER_COLUMNS[:1],
    "success_rate",
    *PAPER_COLUMNS[1:],
    "mean_abs_jerk",
    "time_intimate",
    "time_personal",
    "at_fault_contacts",
    "passive_contacts",
    "rms_lateral_offset",
    "reversals_per_10m",
)
"""Every column."""

SAFETY_COLUMNS: tuple[Column, ...] = ("at_fault_contacts", "passive_contacts", "time_intimate")
"""The safety columns every report shows: contacts the robot caused, contacts it suffered
standing, and the time in anyone's intimate zone."""

SMOOTHNESS_COLUMNS: tuple[Column, ...] = ("rms_lateral_offset", "reversals_per_10m")
"""How smoothly the robot drives: how far it strays from its path (RMS) and how often it
reverses its turn per 10 m."""

_HEADERS: dict[Column, str] = {
    "collision_rate": "Col. rate",
    "success_rate": "Success",
    "duration": "Dur. [s]",
    "path_length": "Path len [m]",
    "min_distance": "Min Dist. [m]",
    "mean_speed": "v [m/s]",
    "mean_abs_acceleration": "a [m/s^2]",
    "mean_abs_angular_velocity": "omega [rad/s]",
    "mean_abs_jerk": "jerk [m/s^3]",
    "time_intimate": "Intimate [s]",
    "time_personal": "Personal [s]",
    "at_fault_contacts": "At-fault contacts",
    "passive_contacts": "Passive contacts",
    "rms_lateral_offset": "RMS offset [m]",
    "reversals_per_10m": "Reversals /10 m",
}
_DECIMALS: dict[Column, int] = {
    "collision_rate": 2,
    "success_rate": 2,
    "duration": 1,
    "path_length": 2,
    "min_distance": 2,
    "mean_speed": 2,
    "mean_abs_acceleration": 2,
    "mean_abs_angular_velocity": 2,
    "mean_abs_jerk": 2,
    "time_intimate": 1,
    "time_personal": 1,
    "at_fault_contacts": 0,
    "passive_contacts": 0,
    "rms_lateral_offset": 2,
    "reversals_per_10m": 1,
}


@dataclass(frozen=True, kw_only=True)
class EpisodeMetrics:
    """Metrics of one episode (definitions in the module docstring)."""

    collisions: int
    """Number of collision events."""
    success: bool
    """Whether the task was reached."""
    duration: float
    """Episode duration [s]."""
    path_length: float
    """Driven distance [m]."""
    min_distance: float
    """Smallest surface-to-surface distance to a human [m]; ``inf`` without humans."""
    mean_speed: float
    """Mean ``|v|`` [m/s]."""
    mean_abs_acceleration: float
    """Mean commanded ``|a|`` [m/s^2]."""
    mean_abs_angular_velocity: float
    """Mean commanded ``|omega|`` [rad/s]."""
    mean_abs_jerk: float
    """Mean ``|da/dt|`` [m/s^3]."""
    time_intimate: float
    """Time with a human closer than 0.45 m [s]."""
    time_personal: float
    """Time with a human closer than 1.2 m [s]."""
    at_fault_contacts: int = 0
    """Contacts with people the robot caused (moving or closing in); 0 when built without."""
    passive_contacts: int = 0
    """Contacts with people who walked into the robot at rest; 0 when built without."""
    rms_lateral_offset: float = math.nan
    """Root mean square distance from the reference path [m]; ``nan`` without a path."""
    max_lateral_offset: float = math.nan
    """Largest distance from the reference path [m]; ``nan`` without a path."""
    heading_reversals: int = 0
    """Sign changes of the commanded turn (``|omega| >`` :data:`REVERSAL_OMEGA`)."""
    reversals_per_10m: float = 0.0
    """:attr:`heading_reversals` per 10 m driven."""

    @property
    def intimate_s(self) -> float:
        """Time inside 0.45 m of free space of anyone [s] (:attr:`time_intimate`)."""
        return self.time_intimate

    @property
    def collided(self) -> bool:
        """Whether at least one collision happened."""
        return self.collisions > 0


@dataclass(frozen=True, kw_only=True)
class Stat:
    """Mean and standard deviation of a metric over episodes."""

    mean: float
    """Mean (``nan`` when no episode has a finite value)."""
    std: float
    """Sample standard deviation (0 for one episode)."""

    def format(self, decimals: int) -> str:
        """``"mean (std)"`` with ``decimals`` digits, or ``"-"`` when undefined."""
        if not math.isfinite(self.mean):
            return "-"
        return f"{self.mean:.{decimals}f} ({self.std:.{decimals}f})"


@dataclass(frozen=True, kw_only=True)
class MetricsSummary:
    """Metrics aggregated over episodes: one row of the navigation table."""

    episodes: int
    """Number of episodes."""
    collision_rate: float
    """Fraction of episodes with at least one collision."""
    success_rate: float
    """Fraction of successful episodes."""
    duration: Stat
    """Episode duration [s]."""
    path_length: Stat
    """Driven distance [m]."""
    min_distance: Stat
    """Smallest surface distance to a human [m] (over episodes that had humans)."""
    mean_speed: Stat
    """Mean speed [m/s]."""
    mean_abs_acceleration: Stat
    """Mean ``|a|`` [m/s^2]."""
    mean_abs_angular_velocity: Stat
    """Mean ``|omega|`` [rad/s]."""
    mean_abs_jerk: Stat
    """Mean ``|jerk|`` [m/s^3]."""
    time_intimate: Stat
    """Time in the intimate zone [s]."""
    time_personal: Stat
    """Time in the personal zone [s]."""
    at_fault_contacts: int = 0
    """Contacts with people the robot caused, summed over the episodes."""
    passive_contacts: int = 0
    """Contacts with people who walked into the robot at rest, summed over the episodes."""
    rms_lateral_offset: Stat = Stat(mean=math.nan, std=math.nan)
    """RMS distance from the reference path [m] (over episodes that had a path)."""
    max_lateral_offset: Stat = Stat(mean=math.nan, std=math.nan)
    """Largest distance from the reference path [m]."""
    reversals_per_10m: Stat = Stat(mean=math.nan, std=math.nan)
    """Reversals of the turn per 10 m driven."""


def _array(values: ArrayLike, what: str, ndim: int) -> FloatArray:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{what} must be numeric: {exc}") from exc
    if array.ndim != ndim:
        raise ConfigError(f"{what} must have {ndim} dimension(s), got shape {array.shape}")
    return array


def reached_target(
    states: ArrayLike, target: tuple[float, float], *, tolerance: float = 1.0
) -> bool:
    """Whether any position in ``states`` ``(T, >=2)`` came within ``tolerance`` of ``target``."""
    xy = _array(states, "states", 2)[:, :2]
    if xy.shape[0] == 0:
        return False
    distance = np.hypot(xy[:, 0] - target[0], xy[:, 1] - target[1])
    return bool(np.min(distance) < tolerance)


def _events(flags: NDArray[np.bool_]) -> int:
    if flags.size == 0:
        return 0
    starts = flags[1:] & ~flags[:-1]
    return int(flags[0]) + int(np.count_nonzero(starts))


def episode_metrics(
    times: ArrayLike,
    states: ArrayLike,
    commands: ArrayLike,
    humans: ArrayLike | None = None,
    *,
    human_radii: ArrayLike = 0.3,
    robot_radius: float = 0.3,
    collisions: ArrayLike | None = None,
    success: bool | None = None,
    target: tuple[float, float] | None = None,
    goal_tolerance: float = 1.0,
    path: ArrayLike | None = None,
) -> EpisodeMetrics:
    """Compute the metrics of one episode.

    Args:
        times: Sample times ``(T,)`` [s], increasing.
        states: Robot states ``(T, >=4)``: ``x, y, theta, v`` per sample.
        commands: Commands ``(K, 2)``: ``a, omega``; ``commands[k]`` is applied from
            ``times[k]`` on, so ``K`` is ``T - 1`` (or ``T``, the last one then unused).
        humans: Human positions ``(T, n, 2)``; ``nan`` where a person is absent.
        human_radii: Human radii: a scalar, ``(n,)`` or ``(T, n)`` [m].
        robot_radius: Robot radius [m].
        collisions: Per-sample collision flags ``(T,)`` (e.g. ``Observation.collision``,
            ``flags[k]`` for the step after sample ``k``): contact events besides the
            people's (walls, furniture). They never hide a contact with a person.
        success: Whether the task was reached; if ``None``, computed from ``target``
            (``False`` without a target).
        target: Point whose reaching is success [m].
        goal_tolerance: Distance to ``target`` that counts as reached [m].
        path: The reference path ``(P, 2)`` the lateral offsets are measured from (none,
            or fewer than two points: the offsets are ``nan``).

    Returns:
        The episode's metrics.

    Raises:
        ConfigError: If the shapes do not match or ``times`` is not increasing.
    """
    t = _array(times, "times", 1)
    x = _array(states, "states", 2)
    u = _array(commands, "commands", 2)
    count = t.shape[0]
    if count < 1:
        raise ConfigError("an episode needs at least one sample")
    if x.shape[0] != count or x.shape[1] < 4:
        raise ConfigError(f"states must have shape ({count}, >=4), got {x.shape}")
    if u.shape[1:] != (2,) or u.shape[0] not in (count - 1, count):
        raise ConfigError(
            f"commands must have shape ({count - 1}, 2) or ({count}, 2), got {u.shape}"
        )
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        raise ConfigError("times must be strictly increasing")
    u = u[: max(count - 1, 0)]

    surface = np.full(count, np.inf)
    h = None
    radii = np.zeros((count, 0))
    if humans is not None:
        h = _array(humans, "humans", 3)
        if h.shape[0] != count or h.shape[2] != 2:
            raise ConfigError(f"humans must have shape ({count}, n, 2), got {h.shape}")
        if h.shape[1]:
            radii = np.broadcast_to(np.asarray(human_radii, dtype=float), h.shape[:2])
            gap = free_space(x[:, :2], h, radii, robot_radius)
            gap = np.where(np.isnan(gap), np.inf, gap)
            surface = gap.min(axis=1)

    flags = np.zeros(count, dtype=bool)
    if collisions is not None:
        flags = np.asarray(collisions, dtype=bool).reshape(-1)
        if flags.shape[0] != count:
            raise ConfigError(f"collisions must have shape ({count},), got {flags.shape}")
    at_fault, passive, touching = 0, 0, np.zeros(count, dtype=bool)
    if h is not None:
        at_fault, passive, touching = _person_contacts(x, h, radii, robot_radius)
    # Other contacts (walls): flagged steps in which no person touches, once while they last.
    other = _events(flags & ~touching)
    if success is None:
        success = target is not None and reached_target(x, target, tolerance=goal_tolerance)

    step = np.hypot(np.diff(x[:, 0]), np.diff(x[:, 1]))
    a = u[:, 0]
    jerk = np.abs(np.diff(a)) / dt[: max(len(a) - 1, 0)] if len(a) > 1 else np.zeros(0)
    inside = surface[:-1]
    offsets = _path_offsets(x[:, :2], path)
    finite = offsets[np.isfinite(offsets)]
    reversals = heading_reversals(u[:, 1])
    driven = float(step.sum())
    return EpisodeMetrics(
        collisions=at_fault + passive + other,
        success=bool(success),
        duration=float(t[-1] - t[0]),
        path_length=driven,
        min_distance=float(surface.min()),
        mean_speed=float(np.mean(np.abs(x[:, 3]))),
        mean_abs_acceleration=float(np.mean(np.abs(a))) if len(a) else 0.0,
        mean_abs_angular_velocity=float(np.mean(np.abs(u[:, 1]))) if len(u) else 0.0,
        mean_abs_jerk=float(np.mean(jerk)) if len(jerk) else 0.0,
        time_intimate=float(dt[inside < INTIMATE_DISTANCE].sum()),
        time_personal=float(dt[inside < PERSONAL_DISTANCE].sum()),
        at_fault_contacts=at_fault,
        passive_contacts=passive,
        rms_lateral_offset=float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan,
        max_lateral_offset=float(np.max(finite)) if finite.size else math.nan,
        heading_reversals=reversals,
        reversals_per_10m=10.0 * reversals / max(driven, 1.0),
    )


def heading_reversals(omega: ArrayLike, *, threshold: float = REVERSAL_OMEGA) -> int:
    """How often a sequence of turn rates reverses: sign changes among the entries with
    ``|omega| > threshold`` (the smaller ones in between are skipped)."""
    w = np.asarray(omega, dtype=float).reshape(-1)
    turning = w[np.isfinite(w) & (np.abs(w) > threshold)]
    if turning.size < 2:
        return 0
    signs = np.sign(turning)
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def _path_offsets(xy: FloatArray, path: ArrayLike | None) -> FloatArray:
    """Distance of every position ``(T, 2)`` from the polyline ``path`` (``nan`` without)."""
    if path is None:
        return np.full(xy.shape[0], math.nan)
    points = _array(path, "path", 2) if np.size(path) else np.zeros((0, 2))
    if points.shape[0] < 2 or points.shape[1] != 2:
        return np.full(xy.shape[0], math.nan)
    a = points[:-1]
    d = points[1:] - a
    length2 = np.maximum(np.einsum("sj,sj->s", d, d), 1e-12)
    rel = xy[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum("tsj,sj->ts", rel, d) / length2, 0.0, 1.0)
    closest = rel - s[..., None] * d[None, :, :]
    distance: FloatArray = np.sqrt(np.min(np.einsum("tsj,tsj->ts", closest, closest), axis=1))
    return distance


_JUMP_M = 1.5
"""A person moving further than this between two samples was re-assigned (a track that
re-entered elsewhere under the same index): no contact is swept across the jump [m]."""


def _person_contacts(
    x: FloatArray,
    h: FloatArray,
    radii: NDArray[np.float64],
    robot_radius: float,
) -> tuple[int, int, NDArray[np.bool_]]:
    """Contacts with people that begin: (at fault, passive), and the steps anyone touches.

    Step ``k`` runs from sample ``k`` to ``k + 1`` (:func:`step_contacts`); a person already
    overlapping at sample 0 begins a contact there. A person moving further than
    :data:`_JUMP_M` between samples (a track re-entering elsewhere) is not swept across the
    jump: the step counts from where it arrived (:func:`step_contacts`). A contact is the
    robot's fault when the larger of the robot's speeds at the step's two ends exceeds
    :data:`CONTACT_SPEED_THRESHOLD` or the larger closing speed exceeds
    :data:`FAULT_CLOSING_THRESHOLD`. The third value says, per step (like collision flags),
    whether anyone touches the robot during it.
    """
    count, n = h.shape[0], h.shape[1]
    touching_steps = np.zeros(count, dtype=bool)
    if n == 0 or count == 0:
        return 0, 0, touching_steps
    limit = robot_radius + np.asarray(radii, dtype=float)
    known = np.all(np.isfinite(x[:, :4]), axis=1)
    p = np.where(known[:, None], x[:, :2], np.nan)
    present = np.all(np.isfinite(h), axis=2) & known[:, None]
    hp = np.where(present[..., None], h, np.nan)
    with np.errstate(invalid="ignore"):
        overlap = free_space(p, hp, radii, robot_radius) < 0.0  # (T, n), False where unknown
    began = np.zeros((count, n), dtype=bool)
    began[0] = overlap[0]
    touching_steps |= np.any(overlap, axis=1)  # a step that starts in contact is one
    if count > 1:
        touching, began[1:] = step_contacts(p[:-1], p[1:], hp[:-1], hp[1:], limit[1:])
        touching_steps[:-1] |= np.any(touching, axis=1)
    events = np.argwhere(began)
    if events.size == 0:
        return 0, 0, touching_steps
    speed_all = np.where(known, np.abs(np.where(known, x[:, 3], 0.0)), 0.0)
    heading = np.where(known, x[:, 2], 0.0)
    velocity = np.where(known, x[:, 3], 0.0)[:, None] * np.stack(
        [np.cos(heading), np.sin(heading)], axis=1
    )
    position = np.where(known[:, None], x[:, :2], 0.0)
    at_fault = 0
    for k, i in events:
        # began[k] is the step ending at sample k (k = 0: at sample 0 itself).
        ends = [j for j in ((k - 1, k) if k > 0 else (k,)) if known[j]]
        speed = max((float(speed_all[j]) for j in ends), default=math.inf)
        closing = max(
            (
                float(closing_speed(position[j], velocity[j], h[j, i]))
                for j in ends
                if present[j, i]
            ),
            default=-math.inf,
        )
        fault = speed > CONTACT_SPEED_THRESHOLD or closing > FAULT_CLOSING_THRESHOLD
        at_fault += int(fault)
    return at_fault, int(len(events)) - at_fault, touching_steps


def free_space(
    robot_xy: ArrayLike, people_xy: ArrayLike, people_radii: ArrayLike, robot_radius: float
) -> FloatArray:
    """Free space between the robot's disc and each person's [m]; negative when they overlap.

    The centre distance minus the robot's radius minus the person's: the one gap every
    report uses (these metrics, the demo's status lines, the gym's reward and ``info``, the
    safety bench, the Rerun view). A contact with a person is this gap below 0.

    Args:
        robot_xy: The robot's centre(s) ``(..., 2)`` [m].
        people_xy: The people's centres ``(..., n, 2)`` [m], broadcast against the robot's.
        people_radii: Their radii, ``(..., n)`` or one value [m].
        robot_radius: The robot's radius [m].

    Returns:
        The gaps, shape ``(..., n)`` (NaN where a position is unknown).

    Raises:
        ConfigError: For shapes that do not broadcast.
    """
    robot = np.asarray(robot_xy, dtype=float)
    people = np.asarray(people_xy, dtype=float)
    try:
        offset = people - robot[..., None, :]
        gap: FloatArray = (
            np.hypot(offset[..., 0], offset[..., 1])
            - np.asarray(people_radii, dtype=float)
            - float(robot_radius)
        )
    except (ValueError, IndexError) as exc:
        raise ConfigError(f"robot and people positions do not broadcast: {exc}") from exc
    return gap


def step_contacts(
    robot_start: ArrayLike,
    robot_end: ArrayLike,
    people_start: ArrayLike,
    people_end: ArrayLike,
    limit: ArrayLike,
    *,
    max_move: float = _JUMP_M,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Who touches the robot during a step, and whose contact begins in it.

    Robot and people move linearly from their start to their end positions. A person touches
    when the distance between the centres comes below ``limit`` (robot radius plus person
    radius: :func:`free_space` below 0) at some point of the step; the contact *begins* in
    the step when they did not overlap at its start. A person with an unknown start
    (NaN: not there before) or who moved further than ``max_move`` (a track re-assigned to
    someone elsewhere) is taken at their end position for the whole step.

    Args:
        robot_start: The robot's centre(s) at the start ``(..., 2)`` [m].
        robot_end: ... and at the end ``(..., 2)`` [m].
        people_start: The people's centres at the start ``(..., n, 2)`` [m].
        people_end: ... and at the end ``(..., n, 2)`` [m].
        limit: Robot radius plus each person's radius ``(..., n)`` or one value [m].
        max_move: A person moving further than this in one step is not swept [m] (1.5).

    Returns:
        ``(touching, began)``, boolean arrays of shape ``(..., n)``.
    """
    r0 = np.asarray(robot_start, dtype=float)[..., None, :]
    r1 = np.asarray(robot_end, dtype=float)[..., None, :]
    lim = np.asarray(limit, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        start = np.asarray(people_start, dtype=float)
        end = np.asarray(people_end, dtype=float)
        moved = np.hypot(end[..., 0] - start[..., 0], end[..., 1] - start[..., 1])
        d0 = start - r0
        d1 = end - r1
        start_known = np.all(np.isfinite(d0), axis=-1) & ~(moved > max_move)
        d0 = np.where(start_known[..., None], d0, d1)
        dd = d1 - d0
        denom = np.maximum(np.einsum("...i,...i->...", dd, dd), 1e-12)
        s = np.clip(-np.einsum("...i,...i->...", d0, dd) / denom, 0.0, 1.0)
        closest = d0 + s[..., None] * dd
        touching: NDArray[np.bool_] = np.einsum("...i,...i->...", closest, closest) < lim * lim
        overlapping = start_known & (np.einsum("...i,...i->...", d0, d0) < lim * lim)
    began: NDArray[np.bool_] = touching & ~overlapping
    return touching, began


def _stat(values: Sequence[float]) -> Stat:
    finite = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if finite.size == 0:
        return Stat(mean=math.nan, std=math.nan)
    std = float(np.std(finite, ddof=1)) if finite.size > 1 else 0.0
    return Stat(mean=float(np.mean(finite)), std=std)


def aggregate(episodes: Sequence[EpisodeMetrics]) -> MetricsSummary:
    """Aggregate episodes into one table row.

    Raises:
        ConfigError: If ``episodes`` is empty.
    """
    if not episodes:
        raise ConfigError("aggregate needs at least one episode")
    n = len(episodes)
    return MetricsSummary(
        episodes=n,
        collision_rate=sum(e.collided for e in episodes) / n,
        success_rate=sum(e.success for e in episodes) / n,
        duration=_stat([e.duration for e in episodes]),
        path_length=_stat([e.path_length for e in episodes]),
        min_distance=_stat([e.min_distance for e in episodes]),
        mean_speed=_stat([e.mean_speed for e in episodes]),
        mean_abs_acceleration=_stat([e.mean_abs_acceleration for e in episodes]),
        mean_abs_angular_velocity=_stat([e.mean_abs_angular_velocity for e in episodes]),
        mean_abs_jerk=_stat([e.mean_abs_jerk for e in episodes]),
        time_intimate=_stat([e.time_intimate for e in episodes]),
        time_personal=_stat([e.time_personal for e in episodes]),
        at_fault_contacts=sum(int(e.at_fault_contacts) for e in episodes),
        passive_contacts=sum(int(e.passive_contacts) for e in episodes),
        rms_lateral_offset=_stat([e.rms_lateral_offset for e in episodes]),
        max_lateral_offset=_stat([e.max_lateral_offset for e in episodes]),
        reversals_per_10m=_stat([e.reversals_per_10m for e in episodes]),
    )


def _check_columns(columns: Sequence[Column]) -> None:
    unknown = [c for c in columns if c not in _HEADERS]
    if unknown:
        raise ConfigError(f"unknown column(s) {unknown}; choose from {', '.join(ALL_COLUMNS)}")


def format_row(summary: MetricsSummary, columns: Sequence[Column] = PAPER_COLUMNS) -> list[str]:
    """The cells of one table row: rates as ``0.00``, contact counts as totals over the
    episodes, the rest as ``mean (std)``.

    Raises:
        ConfigError: For an unknown column.
    """
    _check_columns(columns)
    cells = []
    for column in columns:
        decimals = _DECIMALS[column]
        if column in ("at_fault_contacts", "passive_contacts"):
            cells.append(str(int(getattr(summary, column))))
        elif column == "collision_rate":
            cells.append(f"{summary.collision_rate:.{decimals}f}")
        elif column == "success_rate":
            cells.append(f"{summary.success_rate:.{decimals}f}")
        else:
            stat: Stat = getattr(summary, column)
            cells.append(stat.format(decimals))
    return cells


def format_table(
    rows: Mapping[str, MetricsSummary] | Sequence[tuple[str, MetricsSummary]],
    columns: Sequence[Column] = PAPER_COLUMNS,
    *,
    label: str = "Instructions",
) -> str:
    """A Markdown table with one row per labelled summary, like the paper's navigation table.

    Args:
        rows: Labels mapped to summaries (or ``(label, summary)`` pairs), in display order.
        columns: Columns to show (default: the paper's).
        label: Header of the first column.

    Returns:
        The Markdown table, ending with a newline.

    Raises:
        ConfigError: For an unknown column.
    """
    _check_columns(columns)
    items = list(rows.items()) if isinstance(rows, Mapping) else list(rows)
    header = [label, *(_HEADERS[c] for c in columns)]
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join([":---"] + [" ---: "] * len(columns)) + "|",
    ]
    for name, summary in items:
        cells = [name.replace("|", "\\|"), *format_row(summary, columns)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
