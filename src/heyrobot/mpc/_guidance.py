"""Homotopy classes with respect to predicted people, and a guidance trajectory per class.

Numpy only, no solver. Two trajectories from the same start are in the same homotopy class
with respect to a moving person when they wind around the person's space-time trajectory by
the same amount (the H-signature of a point obstacle in the plane, evaluated in space-time
with time as the third axis): the winding angle of the vector robot - person over the
horizon, summed stage by stage. Passing a person on the left winds clockwise (negative), on
the right counter-clockwise (positive); a winding of about ``-pi`` or ``+pi`` means the pass
is complete within the horizon.

The guidance planner works in the frame of the reference path: the robot is assumed to move
along the path with a speed profile (accelerating to the nominal speed), and each class
prescribes, per considered person, whether the robot's lateral offset stays above (passes on
the left) or below (on the right) the person's lateral offset at the stages where the two are
within a clearance of each other longitudinally. The lower and upper bounds on the lateral
offset that this gives (plus the corridor's walls) are dilated with a lateral-rate limit, so
the offset can reach them smoothly from the robot's current one; a class whose bounds cross
is infeasible and dropped.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.mpc._path import Polyline

__all__ = [
    "GuidanceCandidate",
    "class_label",
    "guidance_candidates",
    "guidance_states",
    "passing_sides",
    "winding_angles",
]

IntArray = NDArray[np.int64]

_INF = 1e9


def winding_angles(positions: FloatArray, humans: FloatArray) -> FloatArray:
    """Winding angle of a trajectory around each person's trajectory in space-time.

    Args:
        positions: Robot positions per stage, shape ``(S, 2)``.
        humans: People's positions per stage, shape ``(S, M, 2)``.

    Returns:
        Angles ``(M,)`` [rad]: the sum over stages of the change of the direction from the
        person to the robot (each change wrapped to ``[-pi, pi]``). Negative: the robot
        passes the person on its left (clockwise), positive: on its right.
    """
    d = positions[:, None, :] - humans
    angle = np.arctan2(d[..., 1], d[..., 0])
    change = np.remainder(np.diff(angle, axis=0) + math.pi, 2.0 * math.pi) - math.pi
    total: FloatArray = change.sum(axis=0)
    return total


def passing_sides(
    positions: FloatArray, humans: FloatArray, *, threshold: float = 0.5 * math.pi
) -> IntArray:
    """On which side the trajectory passes each person: ``+1`` left, ``-1`` right, ``0`` not yet.

    "Left" means the robot keeps the person on its right-hand side (it passes to the left of
    the person, seen along its motion). A side is only decided when the winding angle
    exceeds ``threshold`` in magnitude (``pi / 2``: the robot got at least level with the
    person).

    Args:
        positions: Robot positions per stage ``(S, 2)``.
        humans: People's positions per stage ``(S, M, 2)``.
        threshold: Smallest winding [rad] that decides a side.
    """
    w = winding_angles(positions, humans)
    sides: IntArray = np.where(w <= -threshold, 1, np.where(w >= threshold, -1, 0)).astype(np.int64)
    return sides


def class_label(humans: tuple[int, ...], sides: tuple[int, ...]) -> str:
    """A short name of a class: ``"0L.3R"`` passes person 0 on the left and person 3 on the
    right; ``"-"`` for the class with no person to pass."""
    if not humans:
        return "-"
    return ".".join(f"{h}{'L' if s > 0 else 'R'}" for h, s in zip(humans, sides, strict=True))


@dataclass(frozen=True, kw_only=True)
class GuidanceCandidate:
    """One homotopy class with its guidance trajectory."""

    humans: tuple[int, ...]
    """Indices (into the context's people) of the people the class is defined by, nearest
    first."""
    sides: tuple[int, ...]
    """Passing side per person of :attr:`humans`: ``+1`` left, ``-1`` right."""
    positions: FloatArray
    """Guidance positions per stage ``(N + 1, 2)``; stage 0 is the robot's position."""
    speeds: FloatArray
    """Speed profile along the guidance ``(N + 1,)`` [m/s]."""
    deviation: float
    """Sum over stages of the lateral distance from the undisturbed guidance [m] (the
    ranking: smaller detours first)."""

    @property
    def label(self) -> str:
        """The class name, see :func:`class_label`."""
        return class_label(self.humans, self.sides)

    def side_of(self, human: int) -> int:
        """The passing side prescribed for person ``human`` (0 if the class ignores it)."""
        for h, s in zip(self.humans, self.sides, strict=True):
            if h == human:
                return s
        return 0


def _wall_bounds(
    centre: FloatArray, normal: FloatArray, halfspaces: FloatArray | None, clearance: float
) -> tuple[FloatArray, FloatArray]:
    """Lateral offset interval per stage allowed by the corridor rows ``a . p <= b``.

    Row by row, ``a . (c + e n) <= b - clearance |a|`` bounds ``e`` from above where
    ``a . n > 0`` and from below where ``a . n < 0`` (rows are not assumed normalised).
    """
    if halfspaces is None or halfspaces.shape[1] == 0:
        s = centre.shape[0]
        return np.full(s, -_INF), np.full(s, _INF)
    ax = halfspaces[:, :, 0]
    ay = halfspaces[:, :, 1]
    norm = np.sqrt(ax * ax + ay * ay)
    an = ax * normal[:, 0:1] + ay * normal[:, 1:2]
    slack = halfspaces[:, :, 2] - clearance * norm - (ax * centre[:, 0:1] + ay * centre[:, 1:2])
    tiny = 1e-6 * norm
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = slack / an
    hi: FloatArray = np.where(an > tiny, bound, _INF).min(axis=1)
    lo: FloatArray = np.where(an < -tiny, bound, -_INF).max(axis=1)
    return lo, hi


@functools.lru_cache(maxsize=16)
def _combinations(m: int) -> tuple[IntArray, NDArray[np.bool_]]:
    """All ``2^m`` side combinations ``(C, m)`` and the mask of "left" ``(C, m, 1)``."""
    combos = np.array(list(itertools.product((1, -1), repeat=m)), dtype=np.int64)
    combos = combos.reshape(2**m, m)
    combos.setflags(write=False)
    left = combos[:, :, None] > 0
    left.setflags(write=False)
    return combos, left


def _dilate_max(values: FloatArray, rate: FloatArray) -> FloatArray:
    """``out[..., k] = max_i values[..., i] - rate[k, i]`` (a rate-limited upper envelope)."""
    out: FloatArray = (values[..., None, :] - rate).max(axis=-1)
    return out


def guidance_candidates(
    x0: FloatArray,
    polyline: Polyline,
    s0: float,
    humans: FloatArray,
    clearances: FloatArray,
    *,
    dt: float,
    v_nominal: float,
    a_max: float,
    halfspaces: FloatArray | None = None,
    wall_clearance: float = 0.0,
    max_humans: int = 5,
    lateral_rate: float = 0.6,
    reach: float = 2.5,
    slow_profiles: tuple[float, ...] = (0.5, 0.25),
    limit: int = 64,
) -> list[GuidanceCandidate]:
    """The feasible homotopy classes among the nearest people, each with a guidance path.

    The guidance first travels at ``v_nominal``. When that leaves no feasible class (the
    robot is too fast to get around in time), slower speed profiles (``slow_profiles``,
    fractions of ``v_nominal``, with a proportionally steeper lateral rate, up to 1.5) are
    tried in turn until one leaves a class.

    Args:
        x0: Robot state ``(x, y, theta, v)``.
        polyline: The reference path.
        s0: The robot's progress on it [m].
        humans: Predicted positions ``(N + 1, n, 2)``.
        clearances: Centre distance to keep from each person ``(n,)`` [m].
        dt: Stage length [s].
        v_nominal: Speed the guidance travels at once accelerated [m/s].
        a_max: Acceleration of the speed profile from the current speed [m/s^2].
        halfspaces: Corridor rows ``(N + 1, H, 3)`` the guidance must respect, or ``None``.
        wall_clearance: Distance kept from the corridor planes [m].
        max_humans: At most this many people (nearest first) define classes (``2^M``
            classes are examined).
        lateral_rate: Largest lateral offset change per metre travelled.
        reach: People whose lateral offset is farther than this from every stage's
            undisturbed guidance (plus their clearance) are ignored [m].
        slow_profiles: Fractions of ``v_nominal`` tried when the nominal speed leaves no
            class.
        limit: At most this many candidates are returned.

    Returns:
        The feasible candidates of the first profile that has any, smallest detour first
        (one candidate when nobody is in the way: the class with no person to pass).
    """
    profiles = [(1.0, lateral_rate)]
    profiles += [(scale, min(1.5, lateral_rate / scale)) for scale in slow_profiles]
    for scale, rate in profiles:
        out = _profile_candidates(
            x0,
            polyline,
            s0,
            humans,
            clearances,
            dt=dt,
            v_nominal=scale * v_nominal,
            a_max=a_max,
            halfspaces=halfspaces,
            wall_clearance=wall_clearance,
            max_humans=max_humans,
            lateral_rate=rate,
            reach=reach,
            limit=limit,
        )
        if out:
            return out
    return []


def _profile_candidates(
    x0: FloatArray,
    polyline: Polyline,
    s0: float,
    humans: FloatArray,
    clearances: FloatArray,
    *,
    dt: float,
    v_nominal: float,
    a_max: float,
    halfspaces: FloatArray | None = None,
    wall_clearance: float = 0.0,
    max_humans: int = 5,
    lateral_rate: float = 0.6,
    reach: float = 2.5,
    limit: int = 64,
) -> list[GuidanceCandidate]:
    """The feasible classes for one speed profile (see :func:`guidance_candidates`)."""
    n1 = humans.shape[0]
    t = dt * np.arange(n1)
    v0 = max(float(x0[3]), 0.0)
    # Speed profile: from the current speed towards the nominal one at a_max.
    if v0 <= v_nominal:
        speeds = np.minimum(v_nominal, v0 + a_max * t)
    else:
        speeds = np.maximum(v_nominal, v0 - a_max * t)
    advance = np.empty(n1)
    advance[0] = 0.0
    advance[1:] = 0.5 * dt * (speeds[1:] + speeds[:-1])
    travel = np.cumsum(advance)
    s = s0 + travel
    seg = polyline.stage_segments(s)
    tangent = seg[:, 2:4]
    centre = seg[:, 0:2] + tangent * s[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    e_robot = float(np.dot(x0[:2] - centre[0], normal[0]))
    # Largest offset change between stages i and k: rate times the distance travelled.
    cum = lateral_rate * travel
    rate = np.abs(cum[:, None] - cum[None, :])
    # The undisturbed guidance returns to the path at the lateral rate.
    target = np.sign(e_robot) * np.maximum(abs(e_robot) - cum, 0.0)
    wall_lo, wall_hi = _wall_bounds(centre, normal, halfspaces, wall_clearance)

    count = humans.shape[1]
    considered: list[int] = []
    bounds_lo: list[FloatArray] = []
    bounds_hi: list[FloatArray] = []
    if count:
        rel = humans - centre[:, None, :]
        along = np.einsum("smj,sj->sm", rel, tangent)
        lateral = np.einsum("smj,sj->sm", rel, normal)
        half = np.sqrt(np.maximum(clearances[None, :] ** 2 - along**2, 0.0))
        active = np.abs(along) < clearances[None, :]
        active[0] = False  # the current stage cannot be changed
        # How far each person's disc stays from the undisturbed guidance (negative: in the
        # way); people in the way first, then by that distance.
        gap = np.where(active, np.abs(lateral - target[:, None]) - half, np.inf).min(axis=0)
        relevant = np.flatnonzero(gap < reach)
        d0 = np.hypot(*(humans[0, relevant] - x0[None, :2]).T)
        order = np.lexsort((d0, np.maximum(gap[relevant], 0.0)))
        for j in relevant[order][:max_humans]:
            considered.append(int(j))
            bounds_lo.append(np.where(active[:, j], lateral[:, j] + half[:, j], -_INF))
            bounds_hi.append(np.where(active[:, j], lateral[:, j] - half[:, j], _INF))
    m = len(considered)
    combos, left = _combinations(m)
    if m:
        blo = np.stack(bounds_lo)  # (M, S)
        bhi = np.stack(bounds_hi)
        lo = np.maximum(wall_lo, np.where(left, blo[None], -_INF).max(axis=1))
        hi = np.minimum(wall_hi, np.where(left, _INF, bhi[None]).min(axis=1))
    else:
        lo = wall_lo[None].copy()
        hi = wall_hi[None].copy()
    lo[:, 0] = hi[:, 0] = e_robot  # the guidance starts at the robot
    lo_d = _dilate_max(lo, rate)
    hi_d = -_dilate_max(-hi, rate)
    feasible = np.all(lo_d <= hi_d + 1e-9, axis=1)
    offset = np.clip(target[None, :], lo_d, hi_d)
    deviation = np.abs(offset - target[None, :]).sum(axis=1)
    out: list[GuidanceCandidate] = []
    ranked = np.flatnonzero(feasible)[np.argsort(deviation[feasible], kind="stable")]
    for c in ranked[:limit]:
        positions = centre + offset[c][:, None] * normal
        positions[0] = x0[:2]
        out.append(
            GuidanceCandidate(
                humans=tuple(considered),
                sides=tuple(int(v) for v in combos[c]),
                positions=positions,
                speeds=speeds.copy(),
                deviation=float(deviation[c]),
            )
        )
    return out


def guidance_states(
    candidate: GuidanceCandidate,
    x0: FloatArray,
    *,
    dt: float,
    a_bounds: tuple[float, float],
    omega_max: float,
    v_bounds: tuple[float, float],
) -> FloatArray:
    """A warm start ``(N + 1, 7)`` of states ``(x, y, theta, v, s)`` and inputs ``(a, omega)``.

    Headings follow the guidance's chords, speeds its chord lengths; the progress ``s``
    integrates the speed from 0 (the solver shifts it to the current progress). Inputs are
    finite differences, clipped to the bounds.
    """
    p = candidate.positions
    n1 = p.shape[0]
    chord = np.diff(p, axis=0)
    length = np.hypot(chord[:, 0], chord[:, 1])
    heading = np.empty(n1)
    heading[0] = float(x0[2])
    raw = np.arctan2(chord[:, 1], chord[:, 0])
    # Where the guidance barely moves keep the previous heading.
    for k in range(1, n1):
        if length[k - 1] > 1e-6:
            heading[k] = heading[k - 1] + math.remainder(raw[k - 1] - heading[k - 1], 2 * math.pi)
        else:
            heading[k] = heading[k - 1]
    v = np.empty(n1)
    v[0] = float(x0[3])
    v[1:] = np.clip(length / dt, v_bounds[0], v_bounds[1])
    z = np.zeros((n1, 7))
    z[:, 0:2] = p
    z[:, 2] = heading
    z[:, 3] = v
    z[0, 0:4] = x0[:4]
    z[1:, 4] = np.cumsum(v[:-1] * dt)
    z[:-1, 5] = np.clip(np.diff(v) / dt, a_bounds[0], a_bounds[1])
    z[:-1, 6] = np.clip(np.diff(heading) / dt, -omega_max, omega_max)
    z[-1, 5:] = z[-2, 5:]
    return z
