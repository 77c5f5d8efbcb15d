"""Plain data the Rerun recorder's logging thread draws, and the geometry it needs.

The navigator's frames and query events become the frozen records here (:class:`_Tick`,
:class:`_Scene`, :class:`_Query`) on the logging thread; :func:`people_gap`, :func:`wall_gap`,
:func:`corridor_polygon` (from :mod:`heyrobot.mpc.corridor`) and :class:`ContactWatch` are
the plain geometry of the view (the gap and the contacts by :mod:`heyrobot.metrics`' one
definition), and :func:`scene_bounds`, :func:`grid_lines`, :func:`grid_labels` and
:func:`convex_fill` what the top view is drawn with. Nothing here imports Rerun.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.mpc.corridor import corridor_polygon as corridor_polygon

if TYPE_CHECKING:
    from heyrobot.navigator import QueryRecord, TickFrame
    from heyrobot.viz._terms import PlanTermEvaluator

logger = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class _Scene:
    walls: FloatArray
    path: FloatArray
    goal: tuple[float, float] | None
    robot_radius: float
    planner: str
    cost_source: str
    time: float = 0.0


@dataclass(frozen=True, kw_only=True)
class _Tick:
    index: int
    time: float
    state: FloatArray  # x, y, theta, v
    a: float
    omega: float
    status: str
    cost: float
    solve_time_s: float
    faults: tuple[str, ...]
    people: list[tuple[int, float, float, float]]  # id, x, y, radius
    predictions: list[FloatArray] = field(default_factory=list)  # one (N + 1, 2) per person
    plan: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    candidates: list[tuple[str, str, FloatArray]] = field(default_factory=list)
    chosen: int | None = None
    weights: dict[str, float] = field(default_factory=dict)
    halfspaces: FloatArray | None = None  # stage-0 rows a_x, a_y, b
    terms: dict[str, float] = field(default_factory=dict)  # each term summed over the plan
    weighted_terms: dict[str, float] = field(default_factory=dict)  # times its weight


@dataclass(frozen=True, kw_only=True)
class _Query:
    time: float
    event: str
    text: str
    route: str | None
    summary: str | None
    version: int | None
    error: str | None
    cost_source: str | None
    round_trips: int | None


def _tick_of_frame(frame: TickFrame, terms: PlanTermEvaluator | None = None) -> _Tick:
    record = frame.record
    obs = frame.observation
    people = [(int(h.id) if isinstance(h.id, int) else -1, h.x, h.y, h.radius) for h in obs.humans]
    predictions: list[FloatArray] = []
    pred = np.asarray(frame.predictions, dtype=float)
    if pred.ndim == 3 and pred.shape[0] == len(people):
        predictions = [pred[k] for k in range(pred.shape[0])]
    candidates: list[tuple[str, str, FloatArray]] = []
    chosen = None
    choice = frame.topology
    if choice is not None:
        for cand in choice.candidates:
            candidates.append((cand.label, cand.status, np.asarray(cand.plan.states)[:, :2]))
        chosen = int(choice.chosen)
    halfspaces = None
    context = frame.context
    if context is not None and context.halfspaces is not None and len(context.halfspaces):
        halfspaces = np.asarray(context.halfspaces[0], dtype=float)
    plan_states = np.asarray(frame.plan.states, dtype=float)
    values = None
    if terms is not None:
        try:
            values = terms.evaluate(frame.plan, frame.behavior, context)
            time.sleep(0)  # hand the interpreter lock over, as after every logged entity
        except Exception:  # the term timelines are optional: the tick is still logged
            logger.debug(
                "the cost terms of tick %d could not be evaluated", record.index, exc_info=True
            )
    return _Tick(
        index=record.index,
        time=record.time,
        state=record.state.as_array(),
        a=record.command.a,
        omega=record.command.omega,
        status=record.status,
        cost=record.cost,
        solve_time_s=record.solve_time_s,
        faults=record.faults,
        people=people,
        predictions=predictions,
        plan=plan_states[:, :2] if plan_states.ndim == 2 and len(plan_states) else np.zeros((0, 2)),
        candidates=candidates,
        chosen=chosen,
        weights={str(k): float(v) for k, v in frame.weights.items()},
        halfspaces=halfspaces,
        terms={} if values is None else values.values,
        weighted_terms={} if values is None else values.weighted,
    )


def _query_of(
    time_s: float,
    record: QueryRecord,
    event: str,
    version: int | None = None,
    error: str | None = None,
) -> _Query:
    """The event as plain data (the outcome's source text is rendered here, on the logging
    thread; ``version`` and ``error`` are the values when the event happened)."""
    outcome = record.outcome if event in ("ready", "applied") else None
    return _Query(
        time=time_s,
        event=event,
        text=record.text,
        route=None if outcome is None else outcome.route,
        summary=None if outcome is None else outcome.summary,
        version=version,
        error=error,
        cost_source=None if outcome is None else outcome.cost_source,
        round_trips=None if outcome is None else outcome.round_trips,
    )


def people_gap(
    x: float, y: float, robot_radius: float, people: list[tuple[int, float, float, float]]
) -> float:
    """Free space between the robot's disc and the nearest person's [m]
    (:func:`heyrobot.metrics.free_space`, the gap every report uses); ``inf`` with nobody
    around, negative when overlapping."""
    from heyrobot.metrics import free_space

    if not people:
        return math.inf
    xy = np.array([(px, py) for _, px, py, _ in people], dtype=float)
    radii = np.array([pr for *_, pr in people], dtype=float)
    return float(np.min(free_space((x, y), xy, radii, robot_radius)))


def wall_gap(x: float, y: float, robot_radius: float, walls: FloatArray) -> float:
    """Free space between the robot's disc and the nearest wall segment [m] (``inf`` without
    walls, negative when overlapping)."""
    if not len(walls):
        return math.inf
    a, b = walls[:, 0, :], walls[:, 1, :]
    d = b - a
    p = np.array([x, y])
    length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / length2, 0.0, 1.0)
    nearest = a + t[:, None] * d
    return float(np.min(np.hypot(*(nearest - p).T))) - robot_radius


def closest_gap(
    x: float,
    y: float,
    robot_radius: float,
    people: list[tuple[int, float, float, float]],
    walls: FloatArray,
) -> float:
    """Free space between the robot's disc and the nearest person's disc or wall [m].

    ``inf`` when there is nothing around; negative when overlapping.
    """
    return min(people_gap(x, y, robot_radius, people), wall_gap(x, y, robot_radius, walls))


class ContactWatch:
    """Finds the contacts with people that begin at each logged tick, by the library's one
    definition (:func:`heyrobot.metrics.step_contacts`, classified as the metrics do), from
    the previous tick to this one."""

    def __init__(self) -> None:
        self._last: tuple[FloatArray, dict[int, tuple[float, float]]] | None = None

    def reset(self) -> None:
        """A new episode: no previous tick."""
        self._last = None

    def step(
        self, state: FloatArray, robot_radius: float, people: list[tuple[int, float, float, float]]
    ) -> list[tuple[int, str, float]]:
        """The contacts that begin here: ``(track id, "at_fault" or "passive", gap)``."""
        from heyrobot.metrics import closing_speed, contacts_at_fault, free_space, step_contacts

        last = self._last
        known = bool(np.all(np.isfinite(state[:4])))
        here = {pid: (px, py) for pid, px, py, _ in people if pid >= 0}
        self._last = (np.array(state[:4], dtype=float), here) if known else None
        if not known or not here:
            return []
        ids = [pid for pid, *_ in people if pid >= 0]
        end = np.array([here[i] for i in ids], dtype=float)
        radii = np.array([pr for pid, _, _, pr in people if pid >= 0], dtype=float)
        p1 = state[:2]
        if last is None:
            p0, start = p1, np.full_like(end, np.nan)
        else:
            p0 = last[0][:2]
            nowhere = (math.nan, math.nan)
            start = np.array([last[1].get(i, nowhere) for i in ids], dtype=float)
        _, began = step_contacts(p0, p1, start, end, radii + robot_radius)
        if not np.any(began):
            return []
        before = last[0] if last is not None else state
        speed = max(abs(float(before[3])), abs(float(state[3])))

        def velocity(s: FloatArray) -> FloatArray:
            heading, speed = float(s[2]), float(s[3])
            return np.array([speed * math.cos(heading), speed * math.sin(heading)], dtype=float)

        at = np.flatnonzero(began)
        seen = np.where(np.isfinite(start[at]), start[at], end[at])
        closing = np.maximum(
            closing_speed(before[:2], velocity(before), seen),
            closing_speed(p1, velocity(state), end[at]),
        )
        fault = contacts_at_fault(np.full(len(at), speed), closing)
        gaps = free_space(p1, end[at], radii[at], robot_radius)
        return [
            (ids[k], "at_fault" if f else "passive", float(g))
            for k, f, g in zip(at.tolist(), fault.tolist(), gaps.tolist(), strict=True)
        ]


def scene_bounds(scene: _Scene) -> tuple[float, float, float, float] | None:
    """``(x_min, x_max, y_min, y_max)`` of the walls, the path and the goal [m] (``None`` for
    a scene with none of them); at least 4 m each way."""
    parts = [np.asarray(scene.walls, dtype=float).reshape(-1, 2)]
    parts.append(np.asarray(scene.path, dtype=float).reshape(-1, 2))
    if scene.goal is not None:
        parts.append(np.asarray(scene.goal, dtype=float).reshape(1, 2))
    cloud = np.concatenate(parts)
    cloud = cloud[np.all(np.isfinite(cloud), axis=1)]
    if not len(cloud):
        return None
    low, high = cloud.min(axis=0), cloud.max(axis=0)
    centre, half = (low + high) / 2.0, np.maximum((high - low) / 2.0, 2.0)
    return (
        float(centre[0] - half[0]),
        float(centre[0] + half[0]),
        float(centre[1] - half[1]),
        float(centre[1] + half[1]),
    )


def grid_lines(
    bounds: tuple[float, float, float, float], step: float = 1.0
) -> tuple[list[FloatArray], list[FloatArray]]:
    """The lines of a metric grid over ``bounds`` (a whole metre every ``step`` metres):
    ``(minor, major)``, the major ones every 5 steps (and through 0)."""
    x_min, x_max, y_min, y_max = bounds
    minor: list[FloatArray] = []
    major: list[FloatArray] = []
    for x in np.arange(math.ceil(x_min), math.floor(x_max) + step / 2, step):
        line = np.array([[x, y_min], [x, y_max]], dtype=float)
        (major if round(x / step) % 5 == 0 else minor).append(line)
    for y in np.arange(math.ceil(y_min), math.floor(y_max) + step / 2, step):
        line = np.array([[x_min, y], [x_max, y]], dtype=float)
        (major if round(y / step) % 5 == 0 else minor).append(line)
    return minor, major


def grid_labels(
    bounds: tuple[float, float, float, float], every: float = 5.0
) -> tuple[FloatArray, list[str]]:
    """Where the grid's scale is written (below the bottom edge and left of the left edge)
    and what: ``"5 m"`` at x = 5 m, ``"y 2 m"`` at y = 2 m."""
    x_min, x_max, y_min, y_max = bounds
    x_every = every if x_max - x_min > 12.0 else 1.0
    y_every = every if y_max - y_min > 12.0 else 1.0
    points: list[tuple[float, float]] = []
    labels: list[str] = []
    for x in np.arange(math.ceil(x_min / x_every) * x_every, x_max + 1e-9, x_every):
        points.append((float(x), y_min - 0.45))
        labels.append(f"{x:g} m")
    for y in np.arange(math.ceil(y_min / y_every) * y_every, y_max + 1e-9, y_every):
        points.append((x_min - 0.6, float(y)))
        labels.append(f"y {y:g} m")
    return np.array(points, dtype=float).reshape(-1, 2), labels


def convex_fill(polygon: FloatArray, step: float = 0.2) -> list[FloatArray]:
    """Segments that fill a convex polygon ``(k, 2)`` (closed or not) when drawn ``step``
    wide: parallel to its longer side, ``step`` apart (a filled polygon in a 2D view that
    only draws lines)."""
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    if len(poly) >= 2 and np.allclose(poly[0], poly[-1]):
        poly = poly[:-1]
    if len(poly) < 3 or not np.all(np.isfinite(poly)):
        return []
    spans = np.ptp(poly, axis=0)
    axis = 1 if spans[0] >= spans[1] else 0  # scan across the shorter extent
    other = 1 - axis
    low, high = float(poly[:, axis].min()), float(poly[:, axis].max())
    edges = np.stack([poly, np.roll(poly, -1, axis=0)], axis=1)
    segments: list[FloatArray] = []
    for c in np.arange(low + step / 2, high, step):
        a, b = edges[:, 0], edges[:, 1]
        da = a[:, axis] - c
        db = b[:, axis] - c
        crossing = (da * db <= 0.0) & (np.abs(b[:, axis] - a[:, axis]) > 1e-12)
        if not np.any(crossing):
            continue
        t = da[crossing] / (a[crossing, axis] - b[crossing, axis])
        hits = a[crossing, other] + t * (b[crossing, other] - a[crossing, other])
        # The strokes' round ends reach step / 2 past their end points: keep them inside.
        lo, hi = float(hits.min()) + step / 2, float(hits.max()) - step / 2
        if hi - lo < 1e-9:
            continue
        segment = np.empty((2, 2))
        segment[:, axis] = c
        segment[:, other] = (lo, hi)
        segments.append(segment)
    return segments
