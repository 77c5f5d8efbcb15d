"""A live view and recording of the navigator in Rerun (optional extra ``viz``).

:class:`RerunRecorder` implements :class:`~heyrobot.navigator.Recorder`. The navigator's calls
only put the frame on a bounded queue (the oldest entry is dropped, and counted, when it is
full); a thread of the recorder's own turns frames into Rerun entities, with the robot's time
as the ``sim_time`` timeline. See ``docs/viz.md`` for the entity paths.
"""

from __future__ import annotations

import logging
import math
import os
import socket
import sys
import threading
import time
import urllib.parse
import uuid
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from heyrobot.errors import ConfigError, MissingExtraError

if TYPE_CHECKING:
    from heyrobot.navigator import Episode, QueryRecord, SceneInfo, TickFrame
    from heyrobot.navigator._recorder import QueryEvent
    from heyrobot.viz._terms import PlanTermEvaluator

__all__ = ["RerunRecorder", "make_recorder", "require_rerun"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

INSTALL_HINT = 'pip install "heyrobot[viz]"'

ROBOT_COLOR = (230, 85, 13)
"""The robot's colour in the view (orange)."""
PLAN_COLOR = (49, 130, 189)
CHOSEN_COLOR = (44, 160, 44)
CANDIDATE_COLOR = (150, 150, 150)
FAILED_CANDIDATE_COLOR = (214, 39, 40)
WALL_COLOR = (60, 60, 60)
PATH_COLOR = (120, 120, 120)
CORRIDOR_COLOR = (116, 196, 118)
POLL_S = 0.02
"""How often the logging thread looks at the queue [s] (the live view's added latency)."""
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


def require_rerun() -> Any:
    """Import the Rerun SDK.

    Raises:
        MissingExtraError: If ``rerun-sdk`` is not installed (names the ``viz`` extra).
    """
    try:
        import rerun
    except ImportError as exc:
        raise MissingExtraError(f"the Rerun view needs rerun-sdk: {INSTALL_HINT}") from exc
    return rerun


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def person_color(track_id: int) -> tuple[int, int, int]:
    """The colour of a person in every view (by track id)."""
    return PERSON_COLORS[int(track_id) % len(PERSON_COLORS)]


# ---- plain data the logging thread draws ---------------------------------------------------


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
    best = math.inf
    for _, px, py, pr in people:
        best = min(best, math.hypot(px - x, py - y) - pr - robot_radius)
    if len(walls):
        a, b = walls[:, 0, :], walls[:, 1, :]
        d = b - a
        p = np.array([x, y])
        length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
        t = np.clip(np.einsum("ij,ij->i", p - a, d) / length2, 0.0, 1.0)
        nearest = a + t[:, None] * d
        best = min(best, float(np.min(np.hypot(*(nearest - p).T))) - robot_radius)
    return best


def corridor_polygon(halfspaces: FloatArray, center: FloatArray, span: float = 12.0) -> FloatArray:
    """The free-space polygon ``a . p <= b`` of one stage, clipped to a square around ``center``.

    Returns the closed polygon's vertices ``(k, 2)`` (empty when the region is empty).
    """
    cx, cy = float(center[0]), float(center[1])
    poly = [
        (cx - span, cy - span),
        (cx + span, cy - span),
        (cx + span, cy + span),
        (cx - span, cy + span),
    ]
    for ax, ay, b in np.asarray(halfspaces, dtype=float):
        if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(b)):
            continue
        if abs(ax) + abs(ay) < 1e-12:
            continue
        out: list[tuple[float, float]] = []
        for i, p in enumerate(poly):
            q = poly[(i + 1) % len(poly)]
            fp = ax * p[0] + ay * p[1] - b
            fq = ax * q[0] + ay * q[1] - b
            if fp <= 0:
                out.append(p)
            if (fp <= 0) != (fq <= 0):
                s = fp / (fp - fq)
                out.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
        poly = out
        if not poly:
            return np.zeros((0, 2))
    return np.array(poly + poly[:1], dtype=float)


# ---- the recorder ---------------------------------------------------------------------------


class RerunRecorder:
    """Log what the navigator does to Rerun: a live viewer, an ``.rrd`` file, a web viewer.

    Pass it as ``Navigator(..., recorder=RerunRecorder(save="run.rrd"))``. Every call from the
    navigator only enqueues (a few microseconds); a thread of the recorder's own does the
    logging. When more than ``queue_size`` entries wait, the oldest is dropped and counted in
    :attr:`dropped`. Rerun's analytics are not enabled by heyrobot: the SDK writes files and
    serves without them; the native viewer started by ``spawn`` follows Rerun's own setting
    (``rerun analytics disable`` turns it off), and :attr:`viewer_url` asks the web viewer
    for ``analytics=off``.

    Args:
        spawn: Start the native Rerun viewer and stream to it.
        save: Write the recording to this ``.rrd`` file (its folder must exist).
        serve: Serve the recording over gRPC on 127.0.0.1 and host the web viewer; open
            :attr:`viewer_url` in a browser (the data stays on this machine's loopback).
        application_id: The Rerun application id.
        queue_size: Most entries waiting for the logging thread.
        grpc_port: Port of the gRPC server (``serve``) or of the spawned viewer (``spawn``);
            0 picks a free one (``spawn`` uses 9876 by default).
        web_port: Port of the web viewer (``serve``); 0 picks a free one.
        open_browser: With ``serve``, open the web viewer in the default browser.
        recording_id: The Rerun recording id (a fresh UUID by default).

    Raises:
        MissingExtraError: If ``rerun-sdk`` is not installed.
        ConfigError: If no output is chosen, the ``save`` folder does not exist, ``spawn`` is
            asked without a display (Linux), or Rerun cannot open a sink (for example a port
            in use).
    """

    def __init__(
        self,
        *,
        spawn: bool = False,
        save: str | os.PathLike[str] | None = None,
        serve: bool = False,
        application_id: str = "heyrobot",
        queue_size: int = 4096,
        grpc_port: int = 0,
        web_port: int = 0,
        open_browser: bool = False,
        recording_id: str | None = None,
    ) -> None:
        rr = require_rerun()
        if not (spawn or save is not None or serve):
            raise ConfigError("RerunRecorder needs an output: spawn=True, save=PATH or serve=True")
        if isinstance(queue_size, bool) or not isinstance(queue_size, int) or queue_size < 1:
            raise ConfigError(f"queue_size must be a positive integer, got {queue_size!r}")
        for name, port in (("grpc_port", grpc_port), ("web_port", web_port)):
            if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port < 65536:
                raise ConfigError(f"{name} must be a port number 0..65535, got {port!r}")
        self._rr = rr
        self._save = None if save is None else Path(save)
        if self._save is not None and not self._save.parent.is_dir():
            raise ConfigError(f"the folder of {self._save} does not exist")
        self._serving = bool(serve)
        self.viewer_url: str | None = None
        """With ``serve``: the web viewer's address, connected to the recording."""
        self.grpc_url: str | None = None
        """With ``serve`` or ``spawn``: the gRPC address a Rerun viewer can connect to."""
        self.dropped = 0
        """Entries dropped because the queue was full."""
        self.errors = 0
        """Entries the logging thread could not log (each logged at debug level)."""
        self.logged_ticks = 0
        """Ticks logged so far."""
        self._stream = rr.RecordingStream(
            application_id, recording_id=recording_id or str(uuid.uuid4())
        )
        try:
            self._open_sinks(
                spawn=spawn,
                serve=serve,
                grpc_port=grpc_port,
                web_port=web_port,
                open_browser=open_browser,
            )
        except (RuntimeError, ValueError, OSError) as exc:
            raise ConfigError(f"Rerun could not open its output: {exc}") from exc
        self._queue: deque[tuple[str, Any]] = deque()
        self._maxlen = queue_size
        self._cond = threading.Condition()
        self._closing = False
        self._closed = False
        self._shut = False
        self._scene: _Scene | None = None
        self._people: set[str] = set()
        self._styled: set[str] = set()
        self._tick_seq = 0
        from heyrobot.viz._terms import PlanTermEvaluator

        self._terms = PlanTermEvaluator()  # used by the logging thread only
        self._thread = threading.Thread(target=self._run, name="heyrobot-rerun", daemon=True)
        self._thread.start()

    def _open_sinks(
        self, *, spawn: bool, serve: bool, grpc_port: int, web_port: int, open_browser: bool
    ) -> None:
        rr = self._rr
        sinks: list[Any] = []
        if self._save is not None:
            sinks.append(rr.FileSink(os.fspath(self._save)))
        server = None
        if serve:
            server = rr.GrpcServerSink(bind_ip="127.0.0.1", port=grpc_port or _free_port())
            sinks.append(server)
            self.grpc_url = str(server.uri)
        if spawn:
            if sys.platform.startswith("linux") and not any(
                os.environ.get(name) for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")
            ):
                raise ConfigError(
                    "the native Rerun viewer needs a display (DISPLAY or WAYLAND_DISPLAY is not "
                    "set): serve the web viewer instead (serve=True, --rerun-serve) or write a "
                    "recording (save=PATH, --rerun-save)"
                )
            port = grpc_port or 9876
            rr.spawn(port=port, connect=False, recording=self._stream)
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy"))
            self.grpc_url = self.grpc_url or f"rerun+http://127.0.0.1:{port}/proxy"
        self._stream.set_sinks(*sinks, default_blueprint=_blueprint(rr))
        if server is not None:
            port = web_port or _free_port()
            rr.serve_web_viewer(web_port=port, open_browser=open_browser, connect_to=server.uri)
            query = urllib.parse.urlencode({"url": str(server.uri), "analytics": "off"})
            self.viewer_url = f"http://127.0.0.1:{port}/?{query}"

    # ---- Recorder protocol (any thread; only enqueues) ----------------------------------
    def start(self, scene: SceneInfo) -> None:
        """A new episode: log the static scene (walls, path, goal)."""
        self._put("scene", scene)

    def tick(self, frame: TickFrame) -> None:
        """One tick: enqueue the frame (the logging thread draws it)."""
        self._put("tick", frame)

    def query(self, time: float, record: QueryRecord, event: QueryEvent) -> None:
        """A query changed state: logged as a text event at ``time``."""
        self._put("query", (time, record, event, record.version, record.error))

    def image(self, time: float, png: bytes) -> None:
        """A camera image the camera assistant captured."""
        self._put("image", (time, bytes(png)))

    def close(self) -> None:
        """Log everything queued, flush, and (unless serving) close the outputs.

        With ``serve`` the gRPC and web servers stay up until :meth:`shutdown` (or the
        process ends), so a browser can keep looking at the finished run. Safe to call twice.
        """
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._closing = True
            self._cond.notify()
        self._thread.join(timeout=60.0)
        if self._thread.is_alive():
            logger.warning("the Rerun logging thread did not finish within 60 s")
        try:
            self._stream.flush(timeout_sec=30.0)
        except Exception:  # a viewer that went away must not fail the caller
            logger.debug("flushing the Rerun stream failed", exc_info=True)
        if self.dropped:
            logger.warning("the Rerun recorder dropped %d entries (queue full)", self.dropped)
        if not self._serving:
            self.shutdown()

    def shutdown(self) -> None:
        """Close every output (stops the servers of ``serve``). Safe to call twice."""
        if not self._closed:
            self.close()
            if not self._serving:
                return
        if self._shut:
            return
        self._shut = True
        try:
            self._stream.disconnect()
        except Exception:
            logger.debug("disconnecting the Rerun stream failed", exc_info=True)

    def __enter__(self) -> RerunRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    def __repr__(self) -> str:
        outputs = [
            name
            for name, on in (
                (f"save={self._save}", self._save is not None),
                ("serve", self._serving),
                ("grpc", self.grpc_url is not None and not self._serving),
            )
            if on
        ]
        return f"RerunRecorder({', '.join(outputs)})"

    # ---- replay ---------------------------------------------------------------------------
    def log_episode(self, episode: Episode) -> None:
        """Log a finished (for example a loaded) episode: scene, ticks and query events.

        Without the live-only parts (predictions, T-MPC candidates, weights, cost terms,
        images).
        """
        self._put(
            "scene",
            _Scene(
                walls=np.asarray(episode.walls, dtype=float).reshape(-1, 2, 2),
                path=np.asarray(episode.path, dtype=float).reshape(-1, 2),
                goal=episode.goal,
                robot_radius=episode.robot_radius,
                planner="",
                cost_source="",
            ),
        )
        events: list[tuple[float, int, str, Any]] = []
        for record in episode.queries:
            events.append((record.issued_at, 0, "asked", record))
            if record.ready_at is not None:
                events.append((record.ready_at, 1, "ready", record))
            if record.applied_at is not None:
                events.append((record.applied_at, 2, "applied", record))
            if record.status in ("failed", "cancelled"):
                last = episode.ticks[-1].time if episode.ticks else record.issued_at
                events.append((last, 3, record.status, record))
        events.sort(key=lambda e: (e[0], e[1]))
        for t, _, event, record in events:
            self._put("query", (t, record, event, record.version, record.error))
        for tick in episode.ticks:
            ids = list(tick.human_ids) + [-1] * (len(tick.humans) - len(tick.human_ids))
            plan = np.asarray(tick.plan_states, dtype=float)
            self._put(
                "data",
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
                        for j, p in enumerate(np.asarray(tick.humans, dtype=float))
                    ],
                    plan=plan[:, :2] if plan.ndim == 2 and len(plan) else np.zeros((0, 2)),
                ),
            )

    # ---- the queue ------------------------------------------------------------------------
    def _put(self, kind: str, payload: Any) -> None:
        with self._cond:
            if self._closed:
                return
            if len(self._queue) >= self._maxlen:
                self._queue.popleft()
                self.dropped += 1
            self._queue.append((kind, payload))
            # No notify: waking the logging thread here would hand it the interpreter lock
            # in the middle of the control tick. It polls instead (POLL_S).

    def _run(self) -> None:
        reported = False
        while True:
            with self._cond:
                while not self._queue and not self._closing:
                    self._cond.wait(POLL_S)
                if not self._queue and self._closing:
                    return
                batch = list(self._queue)
                self._queue.clear()
            for kind, payload in batch:
                try:
                    self._handle(kind, payload)
                except Exception:  # one bad frame must not stop the view
                    self.errors += 1
                    if not reported:
                        reported = True
                        logger.warning("the Rerun recorder could not log a %s", kind, exc_info=True)

    def _handle(self, kind: str, payload: Any) -> None:
        if kind == "tick":
            self._log_tick(_tick_of_frame(payload, self._terms))
        elif kind == "data":
            self._log_tick(payload)
        elif kind == "scene":
            self._log_scene(payload)
        elif kind == "query":
            self._log_query(_query_of(*payload))
        elif kind == "image":
            self._log_image(*payload)

    # ---- logging (the recorder's thread) --------------------------------------------------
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
        gap = closest_gap(x, y, radius, tick.people, walls)
        if "timeseries/motion" not in self._styled:
            self._styled.add("timeseries/motion")
            self._log(
                "timeseries/motion",
                rr.SeriesLines(names=["v [m/s]", "a [m/s^2]", "omega [rad/s]"]),
                static=True,
            )
        self._log("timeseries/motion", rr.Scalars([v, float(tick.a), float(tick.omega)]))
        if math.isfinite(gap):
            self._log("timeseries/gap", rr.Scalars(gap))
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


def _markdown_source(source: str) -> str:
    return "```\n" + source.rstrip("\n") + "\n```\n"


def _blueprint(rr: Any) -> Any:
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="world", name="world (top view)"),
                rrb.TextLogView(origin="events", name="queries and plan events"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="timeseries/motion", name="v, a, omega"),
                rrb.TimeSeriesView(origin="timeseries/gap", name="closest gap [m]"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="timeseries/weights", name="weights"),
                    rrb.TimeSeriesView(
                        origin="timeseries/weighted_terms", name="cost terms (weighted)"
                    ),
                    rrb.TimeSeriesView(origin="timeseries/terms", name="cost terms"),
                ),
                rrb.Tabs(
                    rrb.TextDocumentView(origin="behavior", name="cost in effect"),
                    rrb.Spatial2DView(origin="camera", name="camera"),
                ),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )


def make_recorder(
    *,
    rerun: bool = False,
    save: str | os.PathLike[str] | None = None,
    serve: bool = False,
    application_id: str = "heyrobot",
) -> RerunRecorder | None:
    """The recorder the command-line options ask for, or ``None`` when none is asked.

    ``rerun`` spawns the native viewer, ``save`` writes an ``.rrd``, ``serve`` hosts the web
    viewer on localhost (see :class:`RerunRecorder`). Everything is checked here, before a
    run starts.

    Raises:
        MissingExtraError: If an option is given and ``rerun-sdk`` is not installed.
        ConfigError: As :class:`RerunRecorder`.
    """
    if not (rerun or save is not None or serve):
        return None
    return RerunRecorder(spawn=rerun, save=save, serve=serve, application_id=application_id)
