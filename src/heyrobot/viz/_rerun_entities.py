"""The per-entity logging of the Rerun recorder (run on its logging thread).

:class:`_EntityLogger` turns the plain records of :mod:`heyrobot.viz._rerun_data` into Rerun
entities: the static scene, one tick's robot, people, plans and time series, the query events
and camera images. Rerun itself is reached through ``self._rr`` (imported lazily by the
recorder); nothing here imports it.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.viz._rerun_data import (
    ContactWatch,
    _Query,
    _Scene,
    _Tick,
    corridor_polygon,
    people_gap,
    wall_gap,
)

ROBOT_COLOR = (230, 85, 13)
"""The robot's colour in the view (orange)."""
PLAN_COLOR = (49, 130, 189)
CHOSEN_COLOR = (44, 160, 44)
CANDIDATE_COLOR = (150, 150, 150)
FAILED_CANDIDATE_COLOR = (214, 39, 40)
WALL_COLOR = (60, 60, 60)
PATH_COLOR = (120, 120, 120)
CORRIDOR_COLOR = (116, 196, 118)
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
    _people: set[str]
    _styled: set[str]
    _tick_seq: int
    _contacts: ContactWatch
    logged_ticks: int

    def _log(self, path: str, item: Any, *, static: bool = False) -> None:
        self._stream.log(path, item, static=static)
        # Hand the interpreter lock over between entities: the control thread never waits
        # for more than one entity's logging (instead of the interpreter's 5 ms switch).
        time.sleep(0)

    def _set_time(self, t: float) -> None:
        self._stream.set_time("sim_time", duration=float(t))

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
        self._log(
            "world/walls",
            rr.LineStrips2D([w for w in data.walls], colors=[WALL_COLOR], radii=[0.05]),
            static=True,
        )
        if len(data.path) >= 2:
            self._log(
                "world/path",
                rr.LineStrips2D([data.path], colors=[PATH_COLOR], radii=[0.02]),
                static=True,
            )
        if data.goal is not None:
            self._log(
                "world/goal",
                rr.Points2D([data.goal], radii=[0.25], colors=[(255, 200, 0)], labels=["goal"]),
                static=True,
            )
        for path in self._people:
            self._log(path, rr.Clear(recursive=False))
            self._log(path + "/prediction", rr.Clear(recursive=False))
        self._people = set()
        self._styled = set()
        if data.cost_source:
            self._set_time(data.time)
            self._log(
                "behavior/cost",
                rr.TextDocument(_markdown_source(data.cost_source), media_type="text/markdown"),
            )
            self._log(
                "events/queries",
                rr.TextLog(
                    f"episode starts ({data.planner or 'replay'} planner); cost in effect:\n"
                    + data.cost_source,
                    level="INFO",
                ),
            )

    def _log_tick(self, tick: _Tick) -> None:
        rr, s = self._rr, self._stream
        scene = self._scene
        radius = scene.robot_radius if scene is not None else 0.3
        self._set_time(tick.time)
        s.set_time("tick", sequence=self._tick_seq)
        self._tick_seq += 1
        x, y, theta, v = (float(c) for c in tick.state[:4])
        if math.isfinite(x) and math.isfinite(y):
            self._points("world/robot", [x, y], radius, ROBOT_COLOR, "robot")
            if math.isfinite(theta):
                heading = [math.cos(theta) * (radius + 0.5), math.sin(theta) * (radius + 0.5)]
                if "world/robot/heading" in self._styled:
                    self._log(
                        "world/robot/heading",
                        rr.Arrows2D.from_fields(vectors=[heading], origins=[[x, y]]),
                    )
                else:
                    self._styled.add("world/robot/heading")
                    self._log(
                        "world/robot/heading",
                        rr.Arrows2D(vectors=[heading], origins=[[x, y]], colors=[ROBOT_COLOR]),
                    )
        seen: set[str] = set()
        for j, (pid, px, py, pr) in enumerate(tick.people):
            path = f"world/people/{pid}" if pid >= 0 else f"world/people/unknown_{j}"
            seen.add(path)
            color = person_color(pid if pid >= 0 else j)
            self._points(path, [px, py], pr, color, f"#{pid}" if pid >= 0 else "?")
            if j < len(tick.predictions):
                self._strip(path + "/prediction", tick.predictions[j], color, 0.02)
        for path in self._people - seen:
            for entity in (path, path + "/prediction"):
                self._log(entity, rr.Clear(recursive=False))
                self._styled.discard(entity)
        self._people = seen
        plan = tick.plan[np.all(np.isfinite(tick.plan), axis=1)] if len(tick.plan) else tick.plan
        if len(plan) >= 2:
            self._strip("world/plan", plan, PLAN_COLOR, 0.04)
        else:
            self._log("world/plan", rr.Clear(recursive=False))
        if tick.candidates:
            strips, colors, labels = [], [], []
            for label, status, states in tick.candidates:
                ok = np.all(np.isfinite(states), axis=1)
                strips.append(states[ok])
                colors.append(CANDIDATE_COLOR if status == "optimal" else FAILED_CANDIDATE_COLOR)
                labels.append(f"{label} ({status})")
            self._log(
                "world/tmpc/candidates",
                rr.LineStrips2D(strips, colors=colors, labels=labels, radii=[0.02]),
            )
            if tick.chosen is not None and 0 <= tick.chosen < len(strips):
                self._log(
                    "world/tmpc/chosen",
                    rr.LineStrips2D(
                        [strips[tick.chosen]],
                        colors=[CHOSEN_COLOR],
                        radii=[0.05],
                        labels=[labels[tick.chosen]],
                    ),
                )
        if tick.halfspaces is not None and math.isfinite(x) and math.isfinite(y):
            polygon = corridor_polygon(tick.halfspaces, np.array([x, y]))
            if len(polygon):
                self._log(
                    "world/corridor",
                    rr.LineStrips2D([polygon], colors=[CORRIDOR_COLOR], radii=[0.02]),
                )
        walls = scene.walls if scene is not None else np.zeros((0, 2, 2))
        gap = people_gap(x, y, radius, tick.people)
        clearance = wall_gap(x, y, radius, walls)
        if "timeseries/motion" not in self._styled:
            self._styled.add("timeseries/motion")
            self._log(
                "timeseries/motion",
                rr.SeriesLines(names=["v [m/s]", "a [m/s^2]", "omega [rad/s]"]),
                static=True,
            )
        self._log("timeseries/motion", rr.Scalars([v, float(tick.a), float(tick.omega)]))
        if math.isfinite(gap):
            self._log("timeseries/gap/people", rr.Scalars(gap))
        if math.isfinite(clearance):
            self._log("timeseries/gap/walls", rr.Scalars(clearance))
        for pid, kind, overlap in self._contacts.step(tick.state, radius, tick.people):
            who = "the robot's fault" if kind == "at_fault" else "passive"
            self._log(
                "events/contacts",
                rr.TextLog(
                    f"contact with #{pid} ({who}; free space {overlap:.2f} m)", level="WARN"
                ),
            )
        self._log("timeseries/solver/solve_ms", rr.Scalars(1e3 * tick.solve_time_s))
        if math.isfinite(tick.cost):
            self._log("timeseries/solver/cost", rr.Scalars(float(tick.cost)))
        for name, value in tick.weights.items():
            self._log(f"timeseries/weights/{name}", rr.Scalars(value))
        for name, value in tick.terms.items():
            self._log(f"timeseries/terms/{name}", rr.Scalars(value))
        for name, value in tick.weighted_terms.items():
            self._log(f"timeseries/weighted_terms/{name}", rr.Scalars(value))
        if tick.status != "optimal" or tick.faults:
            detail = "; ".join(tick.faults) if tick.faults else ""
            self._log(
                "events/plan",
                rr.TextLog(f"plan {tick.status}" + (f": {detail}" if detail else ""), level="WARN"),
            )
        self.logged_ticks += 1

    def _points(
        self, path: str, xy: list[float], radius: float, color: tuple[int, int, int], label: str
    ) -> None:
        """A disc; its style is logged once, later ticks log the position only."""
        rr = self._rr
        if path in self._styled:
            self._log(path, rr.Points2D.from_fields(positions=[xy]))
        else:
            self._styled.add(path)
            self._log(path, rr.Points2D([xy], radii=[radius], colors=[color], labels=[label]))

    def _strip(
        self, path: str, points: FloatArray, color: tuple[int, int, int], width: float
    ) -> None:
        rr = self._rr
        if path in self._styled:
            self._log(path, rr.LineStrips2D.from_fields(strips=[points]))
        else:
            self._styled.add(path)
            self._log(path, rr.LineStrips2D([points], colors=[color], radii=[width]))

    def _log_query(self, q: _Query) -> None:
        rr = self._rr
        self._set_time(q.time)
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
                self._log(
                    "behavior/cost",
                    rr.TextDocument(_markdown_source(q.cost_source), media_type="text/markdown"),
                )
        elif q.event == "failed":
            text, level = f"failed: {q.text!r}: {q.error}", "ERROR"
        else:
            text, level = f"{q.event}: {q.text!r}" + (f": {q.error}" if q.error else ""), "WARN"
        self._log("events/queries", rr.TextLog(text, level=level))

    def _log_image(self, t: float, png: bytes) -> None:
        rr = self._rr
        self._set_time(t)
        self._log("camera/image", rr.EncodedImage(contents=png, media_type="image/png"))
