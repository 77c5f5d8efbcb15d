"""The per-entity logging of the Rerun recorder (run on its logging thread).

:class:`_EntityLogger` turns the plain records of :mod:`heyrobot.viz._rerun_data` into Rerun
entities. The static scene (the y-up transform, the metric grid and its scale, walls, path,
goal, the styles of every entity) is logged once per episode; each tick and each event adds
rows to a :class:`~heyrobot.viz._rerun_columns.ColumnBatch`, which the recorder sends in
columns (a replay at once, a live run every few hundred milliseconds). Rerun itself is
reached through ``self._rr`` (imported lazily by the recorder); nothing here imports it.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.viz._rerun_columns import ColumnBatch
from heyrobot.viz._rerun_data import (
    ContactWatch,
    _Query,
    _Scene,
    _Tick,
    convex_fill,
    corridor_polygon,
    grid_labels,
    grid_lines,
    people_gap,
    scene_bounds,
    wall_gap,
)
from heyrobot.viz._rerun_layout import blueprint

ROBOT_COLOR = (230, 85, 13)
"""The robot's colour in the view (orange)."""
PLAN_COLOR = (49, 130, 189)
CHOSEN_COLOR = (44, 160, 44)
CANDIDATE_COLOR = (150, 150, 150)
FAILED_CANDIDATE_COLOR = (214, 39, 40)
WALL_COLOR = (60, 60, 60)
PATH_COLOR = (120, 120, 120)
CORRIDOR_COLOR = (116, 196, 118)
CORRIDOR_FILL_COLOR = (214, 238, 212)
"""The free-space polygon's fill (opaque and light: drawn under everything else)."""
GRID_COLOR = (228, 228, 228)
GRID_MAJOR_COLOR = (200, 200, 200)
SCALE_COLOR = (110, 110, 110)
"""The grid's scale labels."""
HEADING_COLOR = (30, 30, 30)
PERSON_COLORS = (
    (31, 119, 180),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
    (188, 189, 34),
    (127, 127, 127),
    (255, 187, 120),
)
"""Person colours, chosen by track id."""
FILL_STEP_M = 0.25
"""Spacing of the strokes that fill the free-space polygon [m]."""

# Draw order (larger on top), per entity and archetype: the fill and the grid under the
# walls, the people and the robot above the predictions and the plan.
_ORDER = {
    "world/grid": 2.0,
    "world/grid/major": 2.5,
    "world/path": 4.0,
    "world/walls": 10.0,
    "world/goal": 11.0,
}
_CORRIDOR_ORDER = 1.0
_PREDICTION_ORDER = 20.0
_CANDIDATE_ORDER = 21.0
_PLAN_ORDER = 23.0
_STOP_ORDER = 24.0
_PEOPLE_ORDER = 30.0
_ROBOT_ORDER = 40.0
_HEADING_ORDER = 41.0

ROBOT_SERIES = (
    ("v [m/s]", ROBOT_COLOR),
    ("a [m/s^2]", (44, 160, 44)),
    ("omega [rad/s]", (148, 103, 189)),
    ("free space to people [m]", (31, 119, 180)),
    ("free space to walls [m]", WALL_COLOR),
    ("solve time [ms]", (127, 127, 127)),
    ("plan cost", (127, 127, 127)),
)
"""The series of ``timeseries/robot``, one instance each, in this order; each plot of the
layout shows one of them (``visible_series``)."""
TERM_KINDS = ("weight", "value", "weighted")
"""The series of ``timeseries/cost`` per cost term: instance ``3 * slot + kind``, a term's
slot given when the term is first seen (kept for the whole recording)."""
_TERM_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189))


def person_color(track_id: int) -> tuple[int, int, int]:
    """The colour of a person in every view (by track id)."""
    return PERSON_COLORS[int(track_id) % len(PERSON_COLORS)]


def _markdown_source(source: str) -> str:
    return "```\n" + source.rstrip("\n") + "\n```\n"


class _EntityLogger:
    """The logging methods of :class:`~heyrobot.viz.RerunRecorder` (its logging thread only).

    The recorder sets every attribute declared here in its ``__init__``.
    """

    _rr: Any
    _stream: Any
    _scene: _Scene | None
    _styled: set[str]
    _tick_seq: int
    _contacts: ContactWatch
    _batch: ColumnBatch
    _labels: bool
    _terms_shown: tuple[str, ...]
    _bounds: tuple[float, float, float, float] | None
    logged_ticks: int

    def _log(self, path: str, item: Any, *, static: bool = False) -> None:
        self._stream.log(path, item, static=static)
        # Hand the interpreter lock over between entities: the control thread never waits
        # for more than one entity's logging (instead of the interpreter's 5 ms switch).
        time.sleep(0)

    def _set_time(self, t: float) -> None:
        self._stream.set_time("sim_time", duration=float(t))
        self._stream.set_time("tick", sequence=max(self._tick_seq - 1, 0))

    # ---- the scene ------------------------------------------------------------------------
    def _log_scene(self, scene: Any) -> None:
        rr = self._rr
        data = (
            scene
            if isinstance(scene, _Scene)
            else _Scene(
                walls=np.asarray(scene.walls, dtype=float).reshape(-1, 2, 2),
                path=np.asarray(scene.path, dtype=float).reshape(-1, 2),
                goal=scene.goal,
                robot_radius=float(scene.robot_radius),
                planner=str(scene.planner),
                cost_source=str(scene.cost_source),
            )
        )
        self._scene = data
        self._contacts.reset()
        self._log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)  # y up
        bounds = scene_bounds(data)
        if bounds is not None and bounds != self._bounds:
            self._bounds = bounds
            self._log_grid(bounds)
            self._styled.add("layout due")  # sent with the first tick, with its cost terms
        self._log(
            "world/walls",
            rr.LineStrips2D(
                [w for w in data.walls],
                colors=[WALL_COLOR],
                radii=[0.05],
                draw_order=_ORDER["world/walls"],
            ),
            static=True,
        )
        if len(data.path) >= 2:
            self._log(
                "world/path",
                rr.LineStrips2D(
                    [data.path], colors=[PATH_COLOR], radii=[0.02], draw_order=_ORDER["world/path"]
                ),
                static=True,
            )
        if data.goal is not None:
            self._log(
                "world/goal",
                rr.Points2D(
                    [data.goal],
                    radii=[0.25],
                    colors=[(255, 200, 0)],
                    labels=["goal"],
                    show_labels=self._labels,
                    draw_order=_ORDER["world/goal"],
                ),
                static=True,
            )
        self._log_styles()
        if data.cost_source:
            self._set_time(data.time)
            self._log(
                "behavior/cost",
                rr.TextDocument(_markdown_source(data.cost_source), media_type="text/markdown"),
            )
            self._event(
                "events/queries",
                data.time,
                f"episode starts ({data.planner or 'replay'} planner); cost in effect:\n"
                + data.cost_source,
                "INFO",
            )

    def _log_grid(self, bounds: tuple[float, float, float, float]) -> None:
        rr = self._rr
        minor, major = grid_lines(bounds)
        for path, lines, color, width in (
            ("world/grid", minor, GRID_COLOR, 0.01),
            ("world/grid/major", major, GRID_MAJOR_COLOR, 0.02),
        ):
            self._log(
                path,
                rr.LineStrips2D(lines, colors=[color], radii=[width], draw_order=_ORDER[path]),
                static=True,
            )
        points, labels = grid_labels(bounds)
        self._log(
            "world/grid/scale",
            rr.Points2D(
                points, radii=[0.01], colors=[SCALE_COLOR], labels=labels, show_labels=True
            ),
            static=True,
        )

    def _log_styles(self) -> None:
        """What every row of an entity shares, logged once (static)."""
        rr = self._rr
        if "styles" in self._styled:
            return
        self._styled.add("styles")
        names, colors = zip(*ROBOT_SERIES, strict=True)
        self._log(
            "timeseries/robot",
            rr.SeriesLines(names=list(names), colors=list(colors)),
            static=True,
        )
        labels = self._labels
        points = rr.Points2D.from_fields
        strips = rr.LineStrips2D.from_fields
        for path, parts in (
            (
                "world/robot",
                [
                    points(draw_order=_ROBOT_ORDER),
                    rr.Arrows2D.from_fields(draw_order=_HEADING_ORDER),
                ],
            ),
            (
                "world/people",
                [
                    points(show_labels=labels, draw_order=_PEOPLE_ORDER),
                    strips(draw_order=_PREDICTION_ORDER),
                ],
            ),
            ("world/plan", [strips(draw_order=_PLAN_ORDER), points(draw_order=_STOP_ORDER)]),
            ("world/tmpc/candidates", [strips(show_labels=labels, draw_order=_CANDIDATE_ORDER)]),
            ("world/corridor", [strips(show_labels=True, draw_order=_CORRIDOR_ORDER)]),
        ):
            for part in parts:
                self._log(path, part, static=True)

    # ---- a tick ---------------------------------------------------------------------------
    def _row(self, path: str, archetype: Any, t: float, **values: Any) -> None:
        self._batch.add(path, archetype, t, self._tick_seq, **values)

    def _event(self, path: str, t: float, text: str, level: str, tick: int | None = None) -> None:
        """A text event at robot time ``t`` (on the tick timeline: ``tick``, by default the
        latest tick logged)."""
        seq = max(self._tick_seq - 1, 0) if tick is None else tick
        self._batch.add(path, self._rr.TextLog, t, seq, text=[text], level=[level])

    def _log_tick(self, tick: _Tick) -> None:
        rr = self._rr
        scene = self._scene
        radius = scene.robot_radius if scene is not None else 0.3
        t = tick.time
        x, y, theta, v = (float(c) for c in tick.state[:4])
        placed = math.isfinite(x) and math.isfinite(y)
        robot = [[x, y]] if placed else []
        reach = radius + 0.35
        heading = (
            [[math.cos(theta) * reach, math.sin(theta) * reach]]
            if placed and math.isfinite(theta)
            else []
        )
        # The disc and the heading arrow: two archetypes of one entity, one chunk.
        self._row(
            "world/robot",
            rr.Points2D,
            t,
            positions=robot,
            radii=[radius] * len(robot),
            colors=[ROBOT_COLOR] * len(robot),
        )
        self._row(
            "world/robot",
            rr.Arrows2D,
            t,
            vectors=heading,
            origins=robot[: len(heading)],
            colors=[HEADING_COLOR] * len(heading),
            radii=[0.05] * len(heading),
        )
        self._log_people(tick)
        self._log_plans(tick)
        time.sleep(0)
        self._log_corridor(tick, x, y, placed)
        self._log_series(tick, radius, v)
        if tick.status != "optimal" or tick.faults:
            detail = f": {'; '.join(tick.faults)}" if tick.faults else ""
            self._event("events/plan", t, f"plan {tick.status}{detail}", "WARN", self._tick_seq)
        self._tick_seq += 1
        self.logged_ticks += 1
        self._send_layout()
        time.sleep(0)  # hand the interpreter lock over after each tick's rows

    def _send_layout(self) -> None:
        """Send the layout if the scene's bounds or the cost terms changed (once per run,
        mostly: every layout sent costs a viewer dozens of small messages)."""
        if "layout due" not in self._styled:
            return
        self._styled.discard("layout due")
        rr = self._rr
        rr.send_blueprint(
            blueprint(rr, self._bounds, self._terms_shown),
            make_active=True,
            make_default=True,
            recording=self._stream,
        )

    def _log_people(self, tick: _Tick) -> None:
        rr = self._rr
        people = tick.people
        keys = [pid if pid >= 0 else j for j, (pid, *_) in enumerate(people)]
        labels: dict[str, list[str]] = {}
        if self._labels:
            labels["labels"] = [str(pid) if pid >= 0 else "?" for pid, *_ in people]
        self._row(
            "world/people",
            rr.Points2D,
            tick.time,
            positions=[[px, py] for _, px, py, _ in people],
            radii=[pr for *_, pr in people],
            colors=[person_color(k) for k in keys],
            class_ids=[max(pid, 0) for pid, *_ in people],
            **labels,
        )
        predictions = [
            tick.predictions[j][np.all(np.isfinite(tick.predictions[j]), axis=1)]
            for j in range(min(len(people), len(tick.predictions)))
        ]
        self._row(  # the predicted paths: the same entity, one chunk with the discs
            "world/people",
            rr.LineStrips2D,
            tick.time,
            strips=predictions,
            colors=[person_color(k) for k in keys[: len(predictions)]],
            radii=[0.02] * len(predictions),
        )

    def _log_plans(self, tick: _Tick) -> None:
        rr = self._rr
        plan = tick.plan[np.all(np.isfinite(tick.plan), axis=1)] if len(tick.plan) else tick.plan
        strips = [plan] if len(plan) >= 2 else []
        self._row(
            "world/plan",
            rr.LineStrips2D,
            tick.time,
            strips=strips,
            colors=[PLAN_COLOR] * len(strips),
            radii=[0.06] * len(strips),
        )
        stop = [plan[-1].tolist()] if strips else []  # where the plan ends
        self._row(
            "world/plan",
            rr.Points2D,
            tick.time,
            positions=stop,
            radii=[0.12] * len(stop),
            colors=[PLAN_COLOR] * len(stop),
        )
        if not tick.candidates and "world/tmpc/candidates" not in self._styled:
            return
        self._styled.add("world/tmpc/candidates")
        candidates, colors, labels, widths = [], [], [], []
        for k, (label, status, states) in enumerate(tick.candidates):
            ok = np.all(np.isfinite(states), axis=1)
            candidates.append(states[ok])
            chosen = k == tick.chosen
            colors.append(
                CHOSEN_COLOR
                if chosen
                else CANDIDATE_COLOR
                if status == "optimal"
                else FAILED_CANDIDATE_COLOR
            )
            labels.append(f"{label} ({status}{', chosen' if chosen else ''})")
            widths.append(0.05 if chosen else 0.02)
        self._row(
            "world/tmpc/candidates",
            rr.LineStrips2D,
            tick.time,
            strips=candidates,
            colors=colors,
            labels=labels,
            radii=widths,
        )

    def _log_corridor(self, tick: _Tick, x: float, y: float, placed: bool) -> None:
        rr = self._rr
        polygon: FloatArray = np.zeros((0, 2))
        if tick.halfspaces is not None and placed:
            polygon = corridor_polygon(tick.halfspaces, np.array([x, y]))
        if not len(polygon) and "world/corridor" not in self._styled:
            return
        self._styled.add("world/corridor")
        outline = [polygon] if len(polygon) >= 3 else []
        fill = convex_fill(polygon, FILL_STEP_M) if outline else []
        # The outline (labelled) and the strokes that fill it: one entity, one chunk.
        self._row(
            "world/corridor",
            rr.LineStrips2D,
            tick.time,
            strips=outline + fill,
            colors=[CORRIDOR_COLOR] * len(outline) + [CORRIDOR_FILL_COLOR] * len(fill),
            labels=["free space"] * len(outline) + [""] * len(fill),
            radii=[0.03] * len(outline) + [0.6 * FILL_STEP_M] * len(fill),  # no seams
        )

    def _log_series(self, tick: _Tick, radius: float, v: float) -> None:
        rr = self._rr
        t = tick.time
        x, y = float(tick.state[0]), float(tick.state[1])
        walls = self._scene.walls if self._scene is not None else np.zeros((0, 2, 2))
        robot = [
            v,
            float(tick.a),
            float(tick.omega),
            people_gap(x, y, radius, tick.people),
            wall_gap(x, y, radius, walls),
            1e3 * tick.solve_time_s,
            float(tick.cost),
        ]
        rows = {"timeseries/robot": robot}
        terms = tuple(tick.weights)
        if terms and not set(terms) <= set(self._terms_shown):
            self._terms_shown = tuple(dict.fromkeys((*self._terms_shown, *terms)))
            names, colors = [], []
            for slot, term in enumerate(self._terms_shown):
                for kind in TERM_KINDS:
                    names.append(f"{term} {kind}")
                    colors.append(_TERM_COLORS[slot % len(_TERM_COLORS)])
            self._log("timeseries/cost", rr.SeriesLines(names=names, colors=colors), static=True)
            self._styled.add("layout due")  # one small plot per cost term
        if terms or tick.terms:
            rows["timeseries/cost"] = [
                float(series.get(term, math.nan))
                for term in self._terms_shown
                for series in (tick.weights, tick.terms, tick.weighted_terms)
            ]
        for path, values in rows.items():
            # A value that is not finite (nobody around: an infinite gap) is a gap in its line.
            finite = [value if math.isfinite(value) else math.nan for value in values]
            self._row(path, rr.Scalars, t, scalars=finite)
        for pid, kind, overlap in self._contacts.step(tick.state, radius, tick.people):
            who = "the robot's fault" if kind == "at_fault" else "passive"
            text = f"contact with #{pid} ({who}; free space {overlap:.2f} m)"
            self._event("events/contacts", t, text, "WARN", self._tick_seq)

    # ---- a saved episode ------------------------------------------------------------------
    def _log_saved(self, episode: Any) -> None:
        """A finished episode: its scene, its query events and every tick (in columns)."""
        from heyrobot.viz._rerun_data import _query_of

        self._log_scene(
            _Scene(
                walls=np.asarray(episode.walls, dtype=float).reshape(-1, 2, 2),
                path=np.asarray(episode.path, dtype=float).reshape(-1, 2),
                goal=episode.goal,
                robot_radius=episode.robot_radius,
                planner="",
                cost_source="",
            )
        )
        events: list[tuple[float, int, str, Any]] = []
        last = float(episode.ticks[-1].time) if len(episode.ticks) else 0.0
        for record in episode.queries:
            events.append((record.issued_at, 0, "asked", record))
            if record.ready_at is not None:
                events.append((record.ready_at, 1, "ready", record))
            if record.applied_at is not None:
                events.append((record.applied_at, 2, "applied", record))
            if record.status in ("failed", "cancelled"):
                events.append(
                    (last if len(episode.ticks) else record.issued_at, 3, record.status, record)
                )
        events.sort(key=lambda e: (e[0], e[1]))
        for t, _, event, record in events:
            self._log_query(_query_of(t, record, event, record.version, record.error))
        for tick in episode.ticks:
            ids = list(tick.human_ids) + [-1] * (len(tick.humans) - len(tick.human_ids))
            plan = np.asarray(tick.plan_states, dtype=float)
            humans = np.asarray(tick.humans, dtype=float).reshape(-1, 2)
            self._log_tick(
                _Tick(
                    index=tick.index,
                    time=tick.time,
                    state=tick.state.as_array(),
                    a=tick.command.a,
                    omega=tick.command.omega,
                    status=tick.status,
                    cost=tick.cost,
                    solve_time_s=tick.solve_time_s,
                    faults=tick.faults,
                    people=[
                        (int(ids[j]), float(p[0]), float(p[1]), float(tick.human_radii[j]))
                        for j, p in enumerate(humans)
                    ],
                    plan=plan[:, :2] if plan.ndim == 2 and len(plan) else np.zeros((0, 2)),
                )
            )

    # ---- events ---------------------------------------------------------------------------
    def _log_query(self, q: _Query) -> None:
        rr = self._rr
        if q.event == "asked":
            text, level = f"asked: {q.text!r}", "INFO"
        elif q.event == "ready":
            text = f"ready: {q.text!r} -> route {q.route} ({q.round_trips} round trip(s))"
            level = "INFO"
        elif q.event == "applied":
            text = (
                f"applied (behaviour v{q.version}): {q.text!r} -> route {q.route}: {q.summary}"
                + (f"\nnew cost:\n{q.cost_source}" if q.cost_source else "")
            )
            level = "INFO"
            if q.cost_source:
                self._set_time(q.time)
                self._log(
                    "behavior/cost",
                    rr.TextDocument(_markdown_source(q.cost_source), media_type="text/markdown"),
                )
        elif q.event == "failed":
            text, level = f"failed: {q.text!r}: {q.error}", "ERROR"
        else:
            text, level = f"{q.event}: {q.text!r}" + (f": {q.error}" if q.error else ""), "WARN"
        self._event("events/queries", q.time, text, level)

    def _log_image(self, t: float, png: bytes) -> None:
        rr = self._rr
        self._set_time(t)
        self._log("camera/image", rr.EncodedImage(contents=png, media_type="image/png"))
