"""The heyrobot ROS 2 node: the navigator's plan, markers and status published on DDS, and
requests in natural language taken from a topic.

:class:`Ros2Node` is the :class:`~heyrobot.navigator.Recorder` the navigator drives: its
``tick`` (control thread) only hands the frame over; a publisher thread of its own builds
and writes ``/heyrobot/plan`` (``nav_msgs/Path``), ``/heyrobot/markers``
(``visualization_msgs/MarkerArray``) and ``/heyrobot/status`` (``std_msgs/String``, one
JSON object per tick). Requests arrive on ``/heyrobot/query`` (``std_msgs/String``) and go
through :meth:`Navigator.ask` (the same path as a typed request); each gets one JSON answer
on ``/heyrobot/query_result`` when it is in effect, failed or was cancelled.

The navigator is typed here only for the checker: this module imports nothing from
:mod:`heyrobot.navigator`; it is handed the navigator with :meth:`Ros2Node.bind`.
"""

from __future__ import annotations

import collections
import json
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from heyrobot.errors import CdrError, HeyRobotError
from heyrobot.robots.ros2._cdr import DecodeLimits, decode, encode
from heyrobot.robots.ros2._convert import markers_out, path_out
from heyrobot.robots.ros2._msgs import MarkerArray, Path, String
from heyrobot.robots.ros2._transport import DEFAULT_QOS

if TYPE_CHECKING:
    from heyrobot.navigator import (
        Navigator,
        QueryEvent,
        QueryRecord,
        Recorder,
        SceneInfo,
        TickFrame,
    )
    from heyrobot.robots.ros2._robot import Ros2Robot

__all__ = ["Ros2Node", "answer_json", "status_json"]

logger = logging.getLogger(__name__)

_FINAL = ("applied", "failed", "cancelled")


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def answer_json(record: QueryRecord, event: str) -> str:
    """The answer to one request on ``/heyrobot/query_result`` (a JSON object)."""
    outcome = record.outcome
    return json.dumps(
        {
            "query": record.text,
            "status": event,
            "summary": outcome.summary if outcome is not None else None,
            "route": outcome.route if outcome is not None else None,
            "behavior_version": record.version,
            "asked_at": record.issued_at,
            "applied_at": record.applied_at,
            "error": record.error,
        }
    )


def status_json(frame: TickFrame, robot: Ros2Robot, last_query: dict[str, Any] | None) -> str:
    """One tick's status on ``/heyrobot/status``: behaviour in effect, last request, faults."""
    record = frame.record
    behavior = frame.behavior
    state = record.state
    target = robot.task.target
    return json.dumps(
        {
            "time": round(record.time, 3),
            "behavior_version": record.behavior_version,
            "behavior": {
                "terms": [t.name for t in behavior.spec.terms],
                "params": {k: round(float(v), 4) for k, v in behavior.params.items()},
                "blending": record.blending,
            },
            "last_query": last_query,
            "faults": list(record.faults),
            "halted": robot.halted,
            "task": robot.task_kind,
            "goal": None if target is None else [round(target[0], 3), round(target[1], 3)],
            "pose": [round(state.x, 3), round(state.y, 3), round(state.theta, 3)],
            "speed": round(state.v, 3),
            "command": [round(v, 3) for v in robot.last_command],
            "plan": record.status,
            "solve_ms": _finite_or_none(round(1e3 * record.solve_time_s, 2)),
            "people": len(frame.observation.humans),
            "map_segments": robot.obstacle_count,
            "rejected": dict(robot.rejections),
        }
    )


class Ros2Node:
    """The navigator's ROS 2 face (see the module docs).

    Args:
        robot: The robot (its transport carries the node's topics too).
        record: Another recorder to forward every call to (an MCAP recording).
        report: Called with one line per request (asked, and its outcome) and per fault
            (when the robot starts braking on one, and when all faults clear).
    """

    def __init__(
        self,
        robot: Ros2Robot,
        *,
        record: Recorder | None = None,
        report: Callable[[str], None] | None = None,
    ) -> None:
        self._robot = robot
        self._topics = robot.settings.topics
        self._frame = robot.settings.fixed_frame
        self._record = record
        self._report = report if report is not None else (lambda line: logger.info("%s", line))
        transport = robot.transport
        self._plan = transport.writer(self._topics.plan, Path, DEFAULT_QOS)
        self._markers = transport.writer(self._topics.markers, MarkerArray, DEFAULT_QOS)
        self._status = transport.writer(self._topics.status, String, DEFAULT_QOS)
        self._answers = transport.writer(self._topics.query_result, String, DEFAULT_QOS)
        self._navigator: Navigator | None = None
        self._robot_radius = 0.3
        self._lock = threading.Lock()
        self._pending: tuple[TickFrame, int] | None = None  # and the robot's waits then
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._last_query: dict[str, Any] | None = None
        self._asked: collections.Counter[str] = collections.Counter()  # texts from the topic
        self._faulted = False
        self.publish_errors = 0
        """Frames the publisher thread failed to publish (each logged)."""
        self.tick_times_s: collections.deque[float] = collections.deque(maxlen=10_000)
        """Time of each :meth:`tick` on the control thread [s] (the last 10 000)."""
        self.publish_times_s: collections.deque[float] = collections.deque(maxlen=10_000)
        """Time the publisher thread took per frame: plan, markers, status [s]."""
        self._thread = threading.Thread(
            target=self._publisher, name="heyrobot-ros2-publisher", daemon=True
        )
        self._thread.start()
        limit = robot.settings.max_query_chars
        self._query_limits = DecodeLimits(max_bytes=4 * limit + 64, max_string=4 * limit + 1)
        transport.reader(self._topics.query, String, DEFAULT_QOS, self._on_query)

    def bind(self, navigator: Navigator) -> None:
        """Send requests, and each task the robot receives (``Navigator.set_task``), to
        ``navigator`` from now on."""
        self._navigator = navigator
        self._robot.set_task_listener(navigator.set_task)

    # ---- requests (transport thread) ------------------------------------------------------
    def _answer(self, payload: dict[str, Any]) -> None:
        self._answers.write(encode(String(data=json.dumps(payload))))

    def _on_query(self, payload: bytes) -> None:
        try:
            text = decode(String, payload, self._query_limits).data.strip()
        except CdrError as exc:
            self._answer(
                {"query": None, "status": "refused", "error": f"unreadable request: {exc}"}
            )
            return
        limit = self._robot.settings.max_query_chars
        if not text or len(text) > limit:
            self._answer(
                {
                    "query": text[:80],
                    "status": "refused",
                    "error": f"a request is 1 to {limit} characters",
                }
            )
            return
        navigator = self._navigator
        if navigator is None:
            self._answer(
                {"query": text, "status": "refused", "error": "the navigator is not running"}
            )
            return
        try:
            with self._lock:
                self._asked[text] += 1
            navigator.ask(text)
        except HeyRobotError as exc:
            with self._lock:
                self._asked[text] -= 1
            self._answer({"query": text, "status": "refused", "error": str(exc)})
            return
        self._report(f"request: {text!r}")

    # ---- Recorder ---------------------------------------------------------------------------
    def start(self, scene: SceneInfo) -> None:
        """A new episode: remember the robot's radius."""
        self._robot_radius = scene.robot_radius
        if self._record is not None:
            self._record.start(scene)

    def tick(self, frame: TickFrame) -> None:
        """Hand the frame to the publisher thread (which publishes it while the control loop
        waits for its next tick); report a fault when braking starts."""
        started = time.perf_counter()
        with self._lock:
            self._pending = (frame, self._robot.waits)
        self._wake.set()
        faults = frame.record.faults
        if faults and not self._faulted:
            self._report(f"fault at t={frame.record.time:.2f} s, braking: {faults[0]}")
        elif not faults and self._faulted:
            self._report(f"faults cleared at t={frame.record.time:.2f} s")
        self._faulted = bool(faults)
        self.tick_times_s.append(time.perf_counter() - started)
        if self._record is not None:
            self._record.tick(frame)

    def query(self, time_s: float, record: QueryRecord, event: QueryEvent) -> None:
        """Answer a request from the query topic once it is in effect, failed or cancelled
        (changes set otherwise, a new task's behaviour say, are in the status only)."""
        with self._lock:
            ours = event in _FINAL and self._asked[record.text] > 0
            if ours:
                self._asked[record.text] -= 1
                if not self._asked[record.text]:
                    del self._asked[record.text]
        if ours:
            text = answer_json(record, event)
            self._answers.write(encode(String(data=text)))
            self._last_query = json.loads(text)
            detail = (
                record.error
                if event != "applied"
                else (record.outcome.summary if record.outcome else "")
            )
            self._report(f"request {record.text!r} {event} at t={time_s:.2f} s: {detail}")
        if self._record is not None:
            self._record.query(time_s, record, event)

    def image(self, time_s: float, png: bytes) -> None:
        """Forwarded to the other recorder, if any."""
        if self._record is not None:
            self._record.image(time_s, png)

    def close(self) -> None:
        """Stop the publisher thread (and close the other recorder)."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=2.0)
        if self._record is not None:
            self._record.close()

    # ---- publisher thread -------------------------------------------------------------------
    def _publisher(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(0.5)
            self._wake.clear()
            with self._lock:
                pending, self._pending = self._pending, None
            if pending is None:
                continue
            frame, waits = pending
            # Publish once the control loop waits for its next tick (the frame's command is
            # out by then): the encoding never runs while it plans.
            self._robot.wait_for_wait(waits, timeout=self._robot.dt)
            try:
                started = time.perf_counter()
                self._publish(frame)
                self.publish_times_s.append(time.perf_counter() - started)
            except Exception:
                self.publish_errors += 1
                if self.publish_errors in (1, 10, 100):
                    logger.exception("publishing the tick failed (%d so far)", self.publish_errors)

    def _publish(self, frame: TickFrame) -> None:
        t = time.time()
        record = frame.record
        state = record.state
        if record.plan_states.size:
            self._plan.write(encode(path_out(record.plan_states, self._frame, t)))
        context = frame.context
        halfspaces = None if context is None else context.halfspaces
        markers = markers_out(
            frame=self._frame,
            t=t,
            predictions=np.asarray(frame.predictions, dtype=float),
            halfspaces=halfspaces,
            robot=(state.x, state.y),
            people=frame.observation.humans,
            robot_radius=self._robot_radius,
            goal=self._robot.task.target,
        )
        self._markers.write(encode(markers))
        self._status.write(encode(String(data=status_json(frame, self._robot, self._last_query))))
