"""MCAP recordings that ROS tools open: episodes and live runs as files of ROS 2 messages.

The files use the ``ros2`` profile: every channel carries ``cdr`` messages with a
``ros2msg`` schema (the message definitions of :mod:`heyrobot.robots.ros2`, encoded by its
pure-Python CDR codec, so no DDS library is needed to write them), and the QoS each topic
had in rosbag2's ``offered_qos_profiles`` form. Foxglove opens them as they are;
``ros2 bag play FILE.mcap`` plays them (``ros2 bag reindex`` first on Humble).

What is recorded, per tick: ``/odom`` (``nav_msgs/Odometry``), ``/tf`` (the fixed frame to
the robot's base), ``/cmd_vel`` (``geometry_msgs/Twist``: the commanded speed, the state's
speed plus one period of the planned acceleration, and the turn rate), ``/people``
(``people_msgs/People``), ``/heyrobot/plan`` (``nav_msgs/Path``), ``/heyrobot/markers``
(``visualization_msgs/MarkerArray``: predictions, corridor, people, robot, goal) and
``/heyrobot/status`` (``std_msgs/String``, JSON); once, ``/heyrobot/walls`` (the scene's
walls, a line list); per request, ``/heyrobot/query`` (its text) and
``/heyrobot/query_result`` (its outcome, JSON).

:func:`episode_to_mcap` converts a saved :class:`~heyrobot.navigator.Episode` (``heyrobot
replay FILE.npz --mcap OUT.mcap``); :class:`McapRecorder` records a run as it happens
(``heyrobot demo --mcap``, ``heyrobot ros2 --mcap``), writing on a thread of its own.
Needs the ``mcap`` package (extra ``ros2``), not cyclonedds.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError, MissingExtraError
from heyrobot.robots import HumanState, RobotState
from heyrobot.robots.ros2._cdr import encode, schema_text
from heyrobot.robots.ros2._convert import (
    header,
    markers_out,
    odometry_out,
    path_out,
    tf_out,
    twist_out,
)
from heyrobot.robots.ros2._msgs import (
    ColorRGBA,
    Marker,
    MarkerArray,
    Message,
    People,
    Person,
    Point,
    Pose,
    PoseStamped,
    String,
    Vector3,
)
from heyrobot.robots.ros2._node import answer_json
from heyrobot.robots.ros2._transport import DEFAULT_QOS, LATCHED_QOS, QosProfile

if TYPE_CHECKING:
    from heyrobot.navigator import Episode, QueryEvent, QueryRecord, SceneInfo, TickFrame

__all__ = ["McapRecorder", "McapWriter", "check_mcap", "episode_to_mcap"]

logger = logging.getLogger(__name__)

_INFINITE = {"sec": 2147483647, "nsec": 4294967295}


def _qos_yaml(qos: QosProfile) -> str:
    """``offered_qos_profiles`` as rosbag2 (Humble) writes it: numeric enums."""
    return json.dumps(
        [
            {
                "history": 1,
                "depth": qos.depth,
                "reliability": 1 if qos.reliable else 2,
                "durability": 1 if qos.transient_local else 2,
                "deadline": _INFINITE,
                "lifespan": _INFINITE,
                "liveliness": 1,
                "liveliness_lease_duration": _INFINITE,
                "avoid_ros_namespace_conventions": False,
            }
        ]
    )  # JSON is YAML


def check_mcap() -> None:
    """Check that MCAP files can be written here (before a long run that ends with one).

    Raises:
        MissingExtraError: If the ``mcap`` package is not installed.
    """
    try:
        import mcap.writer  # noqa: F401
    except ImportError as exc:
        raise MissingExtraError('MCAP recordings need mcap: pip install "heyrobot[ros2]"') from exc


class McapWriter:
    """An MCAP file of ROS 2 messages; channels are made on first use.

    Args:
        path: The file to write (replaced if it exists).

    Raises:
        MissingExtraError: If the ``mcap`` package is not installed.
        OSError: If the file cannot be created.
    """

    def __init__(self, path: str | Path) -> None:
        try:
            from mcap.writer import Writer
        except ImportError as exc:
            raise MissingExtraError(
                'MCAP recordings need mcap: pip install "heyrobot[ros2]"'
            ) from exc
        self.path = Path(path)
        self._file: IO[bytes] = self.path.open("wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="ros2", library="heyrobot")
        self._schemas: dict[type[Message], int] = {}
        self._channels: dict[str, int] = {}
        self._closed = False
        self.messages = 0
        """Messages written so far."""

    def write(self, topic: str, msg: Message, t_s: float, *, qos: QosProfile = DEFAULT_QOS) -> None:
        """Write ``msg`` on ``topic`` at ``t_s`` seconds (log and publish time)."""
        cls = type(msg)
        schema = self._schemas.get(cls)
        if schema is None:
            schema = self._writer.register_schema(
                name=cls.ROS_TYPE, encoding="ros2msg", data=schema_text(cls).encode("utf-8")
            )
            self._schemas[cls] = schema
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._writer.register_channel(
                topic=topic,
                message_encoding="cdr",
                schema_id=schema,
                metadata={"offered_qos_profiles": _qos_yaml(qos)},
            )
            self._channels[topic] = channel
        ns = max(0, int(round(t_s * 1e9)))
        self._writer.add_message(
            channel, log_time=ns, data=encode(msg), publish_time=ns, sequence=self.messages
        )
        self.messages += 1

    def close(self) -> None:
        """Finish the file (summary and indexes). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()  # type: ignore[no-untyped-call]
        finally:
            self._file.close()


def _walls(walls: FloatArray, frame: str, t: float) -> MarkerArray:
    points = tuple(
        Point(x=float(x), y=float(y)) for x, y in np.asarray(walls, dtype=float).reshape(-1, 2)
    )
    marker = Marker(
        header=header(frame, t),
        ns="heyrobot_walls",
        type=Marker.LINE_LIST,
        scale=Vector3(x=0.05),
        color=ColorRGBA(r=0.3, g=0.3, b=0.3, a=1.0),
        points=points,
    )
    return MarkerArray(markers=(marker,))


def _people(humans: Sequence[HumanState], frame: str, t: float) -> People:
    return People(
        header=header(frame, t),
        people=tuple(
            Person(
                name=str(h.id),
                position=Point(x=h.x, y=h.y),
                velocity=Point(x=h.vx, y=h.vy),
                reliability=1.0,
            )
            for h in humans
        ),
    )


def _predict(humans: Sequence[HumanState], steps: int, dt: float) -> FloatArray:
    """Constant-velocity predictions ``(K, steps + 1, 2)``."""
    k = np.arange(steps + 1) * dt
    return np.array(
        [np.stack([h.x + h.vx * k, h.y + h.vy * k], axis=1) for h in humans], dtype=float
    ).reshape(len(humans), steps + 1, 2)


def _write_tick(
    out: McapWriter,
    *,
    t: float,
    frame: str,
    base: str,
    state: RobotState,
    command: tuple[float, float],
    humans: Sequence[HumanState],
    plan_states: FloatArray,
    predictions: FloatArray,
    halfspaces: FloatArray | None,
    goal: tuple[float, float] | None,
    robot_radius: float,
    status: dict[str, Any],
) -> None:
    out.write("/odom", odometry_out(state, frame, base, t), t)
    out.write("/tf", tf_out(state, frame, base, t), t)
    out.write("/cmd_vel", twist_out(*command), t)
    out.write("/people", _people(humans, frame, t), t)
    if plan_states.size:
        out.write("/heyrobot/plan", path_out(plan_states, frame, t), t)
    markers = markers_out(
        frame=frame,
        t=t,
        predictions=predictions,
        halfspaces=halfspaces,
        robot=(state.x, state.y),
        people=humans,
        robot_radius=robot_radius,
        goal=goal,
    )
    out.write("/heyrobot/markers", markers, t)
    out.write("/heyrobot/status", String(data=json.dumps(status)), t)


def _goal_pose(goal: tuple[float, float], frame: str, t: float) -> PoseStamped:
    return PoseStamped(header=header(frame, t), pose=Pose(position=Point(x=goal[0], y=goal[1])))


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def episode_to_mcap(
    episode: Episode,
    path: str | Path,
    *,
    frame: str = "odom",
    base_frame: str = "base_link",
    start_time_s: float = 0.0,
) -> int:
    """Write ``episode`` as an MCAP file of ROS 2 messages (see the module docs).

    Time stamps are the robot times plus ``start_time_s``. People's velocities are
    estimated from their positions at consecutive ticks (by track id), and their
    predictions drawn at constant velocity.

    Returns:
        The number of messages written.

    Raises:
        MissingExtraError: If ``mcap`` is not installed.
        ConfigError: If the episode has no ticks.
        OSError: If the file cannot be written.
    """
    if not episode.ticks:
        raise ConfigError("the episode has no ticks: nothing to record")
    out = McapWriter(path)
    try:
        t0 = float(start_time_s)
        if len(episode.walls):
            out.write("/heyrobot/walls", _walls(episode.walls, frame, t0), t0, qos=LATCHED_QOS)
        if episode.goal is not None:
            out.write("/goal_pose", _goal_pose(episode.goal, frame, t0), t0)
        previous: dict[int, tuple[float, float, float]] = {}
        events: list[tuple[float, str, Message]] = []
        for q in episode.queries:
            events.append((q.issued_at, "/heyrobot/query", String(data=q.text)))
            final = q.status if q.status in ("applied", "failed", "cancelled") else None
            if final is not None:
                when = q.applied_at if q.applied_at is not None else (q.ready_at or q.issued_at)
                events.append((when, "/heyrobot/query_result", String(data=answer_json(q, final))))
        events.sort(key=lambda e: e[0])
        pending = 0
        for tick in episode.ticks:
            t = t0 + tick.time
            while pending < len(events) and events[pending][0] <= tick.time:
                when, topic, msg = events[pending]
                out.write(topic, msg, t0 + when)
                pending += 1
            humans: list[HumanState] = []
            current: dict[int, tuple[float, float, float]] = {}
            ids = tick.human_ids or tuple(range(len(tick.humans)))
            for hid, (x, y), radius in zip(
                ids, tick.humans.tolist(), tick.human_radii.tolist(), strict=False
            ):
                vx = vy = 0.0
                last = previous.get(hid)
                if last is not None and tick.time - last[2] > 1e-6:
                    vx, vy = (
                        (x - last[0]) / (tick.time - last[2]),
                        (y - last[1]) / (tick.time - last[2]),
                    )
                current[hid] = (x, y, tick.time)
                humans.append(HumanState(id=hid, x=x, y=y, vx=vx, vy=vy, radius=radius))
            previous = current
            steps = max(tick.plan_states.shape[0] - 1, 1)
            state = tick.state
            _write_tick(
                out,
                t=t,
                frame=frame,
                base=base_frame,
                state=state,
                command=(state.v + tick.command.a * episode.dt, tick.command.omega),
                humans=humans,
                plan_states=tick.plan_states,
                predictions=_predict(humans, steps, episode.dt),
                halfspaces=None,
                goal=episode.goal,
                robot_radius=episode.robot_radius,
                status={
                    "time": round(tick.time, 3),
                    "behavior_version": tick.behavior_version,
                    "plan": tick.status,
                    "solve_ms": _finite(round(1e3 * tick.solve_time_s, 2)),
                    "faults": list(tick.faults),
                    "collision": tick.collision,
                },
            )
        for when, topic, msg in events[pending:]:
            out.write(topic, msg, t0 + when)
        return out.messages
    finally:
        out.close()


class McapRecorder:
    """Record a run as it happens (a :class:`~heyrobot.navigator.Recorder`): the frames are
    queued by the control thread and written by a thread of the recorder's own; if the disk
    falls behind, frames are dropped (and counted in :attr:`dropped`), never the loop.

    Args:
        path: The MCAP file.
        frame: The fixed frame of the messages.
        base_frame: The robot's body frame (``/tf`` child).
        clock: ``"robot"``: stamps are robot time (simulations; deterministic);
            ``"wall"``: the wall-clock time of each tick (a real robot, to line up with other
            recordings).
        max_queue: Frames waiting to be written before new ones are dropped.
        target: Where the task in effect ends, asked at each tick (the ROS 2 node passes the
            robot's latest goal); by default the scene's goal.

    Raises:
        MissingExtraError: If ``mcap`` is not installed.
        OSError: If the file cannot be created.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        frame: str = "odom",
        base_frame: str = "base_link",
        clock: Literal["robot", "wall"] = "robot",
        max_queue: int = 1000,
        target: Callable[[], tuple[float, float] | None] | None = None,
    ) -> None:
        if clock not in ("robot", "wall"):
            raise ConfigError(f"clock must be 'robot' or 'wall', got {clock!r}")
        self._out = McapWriter(path)
        self._frame = frame
        self._base = base_frame
        self._wall = clock == "wall"
        self._target = target
        self._goal: tuple[float, float] | None = None
        self._offset = 0.0
        self._dt = 0.1
        self._radius = 0.3
        self._queue: queue.Queue[tuple[str, Any] | None] = queue.Queue(maxsize=max_queue)
        self.dropped = 0
        """Frames dropped because the writer thread fell behind."""
        self.errors = 0
        """Frames that failed to be written (each logged)."""
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="heyrobot-mcap", daemon=True)
        self._thread.start()

    @property
    def path(self) -> Path:
        """The file being written."""
        return self._out.path

    def _stamp(self, robot_time: float) -> float:
        if self._wall:
            return time.time()
        return robot_time

    def _put(self, item: tuple[str, Any]) -> None:
        if self._closed:
            return
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self.dropped += 1

    def start(self, scene: SceneInfo) -> None:
        """Write the scene's walls and goal."""
        self._dt, self._radius, self._goal = scene.dt, scene.robot_radius, scene.goal
        self._put(("scene", (self._stamp(0.0), scene)))

    def tick(self, frame: TickFrame) -> None:
        """Queue the tick."""
        self._put(("tick", (self._stamp(frame.record.time), frame)))

    def query(self, time_s: float, record: QueryRecord, event: QueryEvent) -> None:
        """Queue the request (when asked) and its outcome (when final)."""
        if event == "asked":
            self._put(("msg", (self._stamp(time_s), "/heyrobot/query", String(data=record.text))))
        elif event in ("applied", "failed", "cancelled"):
            answer = String(data=answer_json(record, event))
            self._put(("msg", (self._stamp(time_s), "/heyrobot/query_result", answer)))

    def image(self, time_s: float, png: bytes) -> None:
        """Camera images are not recorded."""

    def close(self) -> None:
        """Write what is queued and finish the file. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._queue.put(None)
        self._thread.join(timeout=30.0)
        self._out.close()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            try:
                self._write(*item)
            except Exception:
                self.errors += 1
                if self.errors in (1, 10, 100):
                    logger.exception("writing %s to %s failed", item[0], self._out.path)

    def _write(self, kind: str, payload: Any) -> None:
        out = self._out
        if kind == "msg":
            t, topic, msg = payload
            out.write(topic, msg, t)
            return
        if kind == "scene":
            t, scene = payload
            if len(scene.walls):
                out.write(
                    "/heyrobot/walls", _walls(scene.walls, self._frame, t), t, qos=LATCHED_QOS
                )
            if scene.goal is not None:
                out.write("/goal_pose", _goal_pose(scene.goal, self._frame, t), t)
            return
        t, frame = payload
        record = frame.record
        state = record.state
        context = frame.context
        _write_tick(
            out,
            t=t,
            frame=self._frame,
            base=self._base,
            state=state,
            command=(state.v + record.command.a * self._dt, record.command.omega),
            humans=frame.observation.humans,
            plan_states=record.plan_states,
            predictions=np.asarray(frame.predictions, dtype=float),
            halfspaces=None if context is None else context.halfspaces,
            goal=self._target() if self._target is not None else self._goal,
            robot_radius=self._radius,
            status={
                "time": round(record.time, 3),
                "behavior_version": record.behavior_version,
                "terms": [term.name for term in frame.behavior.spec.terms],
                "plan": record.status,
                "solve_ms": _finite(round(1e3 * record.solve_time_s, 2)),
                "faults": list(record.faults),
            },
        )
