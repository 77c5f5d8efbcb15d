"""Ros2Robot: a robot that speaks ROS 2 (odometry, people, goal, path and map in; velocity
commands out), behind :class:`~heyrobot.robots.RobotInterface`."""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.errors import CdrError, ConfigError, HeyRobotError, RobotError, RobotLinkError
from heyrobot.robots._types import (
    Command,
    HumanState,
    Observation,
    Robot,
    RobotMetadata,
    RobotState,
)
from heyrobot.robots.ros2._cdr import DecodeLimits, decode, encode
from heyrobot.robots.ros2._convert import (
    InputRejected,
    NameIds,
    PoseArrayTracker,
    goal_in,
    header,
    odometry_in,
    path_in,
    people_in,
    twist_out,
)
from heyrobot.robots.ros2._map import SegmentIndex, grid_segments
from heyrobot.robots.ros2._msgs import (
    Message,
    OccupancyGrid,
    Odometry,
    Path,
    People,
    PoseArray,
    PoseStamped,
    Twist,
    TwistStamped,
)
from heyrobot.robots.ros2._settings import Ros2Settings
from heyrobot.robots.ros2._transport import (
    DEFAULT_QOS,
    LATCHED_QOS,
    SENSOR_QOS,
    Transport,
    Writer,
)
from heyrobot.task import Task

__all__ = ["IMAGE_SHAPE", "Ros2Robot"]

logger = logging.getLogger(__name__)

M = TypeVar("M", bound=Message)

IMAGE_SHAPE = (240, 320, 3)
"""Shape of the placeholder image :meth:`Ros2Robot.capture_image` returns."""
WINDUP_M_S = 0.25
"""The commanded speed stays within this of the measured one [m/s] (a blocked base does not
wind the command up)."""
REQUERY_M = 0.25
"""The map is queried again once the robot has moved this far [m]."""
EARLY_DT = 0.9
"""A tick starts no sooner than this many periods after the previous one."""
LATE_DT = 1.25
"""A tick starts at the latest this many periods after the previous one, odometry or not
(the odometry-silence fault then tells whether it is stale)."""
_ZERO_REPEATS = 3
"""Zero-velocity messages sent on close (reliable, but a late joiner may miss one)."""


@dataclass(frozen=True)
class _Stamped:
    value: Any
    received: float  # monotonic [s]


class Ros2Robot(Robot):
    """A ROS 2 robot driven over DDS (``RobotInterface``; see docs/ros2.md).

    Subscribes to odometry (pose and speed), tracked people, a goal and/or a path (the
    task), and an occupancy-grid map (turned into the wall segments of the MPC's free-space
    corridor); publishes the velocity command at the control rate. Incoming messages are
    parsed on the transport's thread into latest-value slots (bounded:
    :class:`~heyrobot.robots.ros2.Ros2Settings` caps sizes; a bad message is one counted
    rejection, :attr:`rejections`); :meth:`step` only reads the slots and writes one
    command, so the control loop never waits on a peer. Maps are converted on a thread of
    their own.

    ``step`` is paced: it publishes the command at once (:meth:`send`), then waits for the
    next odometry message (:meth:`next_observation`): a tick starts when an odometry message
    it has not answered yet is there, from ``0.9 dt`` after the previous tick on (a message
    that arrived sooner is answered at ``0.9 dt``), at ``1.25 dt`` at the latest; with
    odometry more than twice as fast as the control rate, on the first message after
    ``0.9 dt``. So a command answers the newest odometry within the planning time, and a
    tick that just missed a message does not wait for the next one. A controller must not
    sleep on top of it (``metadata.self_paced``); one that calls :meth:`send` and
    :meth:`next_observation` itself does its own bookkeeping in between, while the robot
    waits.

    Safety: while odometry is older than ``odom_timeout_s``, or the people feed, once live,
    is silent for ``people_timeout_s``, the observation carries that fault and zero velocity
    is published (at once, and on every step while it lasts). Without a task (before the
    first goal or path, after an empty path, once the goal is reached) zero velocity is
    published too. A watchdog thread publishes zero when no ``step`` comes for
    ``command_timeout_s``; :meth:`close` publishes zero. Messages in a frame other than
    ``fixed_frame`` are refused with a fault line naming both frames.

    The task (a goal on the goal topic, a path on the path topic) is handed to the
    controller as a :class:`~heyrobot.task.Task` through the listener of
    :meth:`set_task_listener` (``Ros2Node.bind`` makes it ``Navigator.set_task``); with
    ``behavior: path`` a goal alone becomes the straight path to it from where the robot
    is. Once the task's target is within ``goal_tolerance_m`` the robot holds (zero
    velocity) until the next task.

    Args:
        settings: Topics, frame, rate, limits, timeouts and bounds.
        transport: The transport; by default a :class:`~heyrobot.robots.ros2.DdsTransport`
            on ``domain_id`` (closed by :meth:`close`; a transport handed in is not).
        domain_id: The DDS domain when no transport is given (default ``ROS_DOMAIN_ID``,
            else 0).

    Raises:
        MissingExtraError: If cyclonedds is needed and not installed.
        RobotError: If the DDS entities cannot be created.
        ConfigError: For invalid settings.
    """

    def __init__(
        self,
        settings: Ros2Settings | None = None,
        *,
        transport: Transport | None = None,
        domain_id: int | None = None,
    ) -> None:
        self._settings = settings if settings is not None else Ros2Settings()
        if not isinstance(self._settings, Ros2Settings):
            raise ConfigError(f"settings must be Ros2Settings, got {self._settings!r}")
        s = self._settings
        self._owns_transport = transport is None
        if transport is None:
            from heyrobot.robots.ros2._dds import DdsTransport, domain_from_env

            transport = DdsTransport(domain_from_env() if domain_id is None else domain_id)
        self._transport = transport
        self._dt = s.dt
        self._lock = threading.Lock()
        self._fresh_odometry = threading.Condition(self._lock)
        self._odometry: _Stamped | None = None
        self._people: _Stamped | None = None
        self._task = Task()
        self._task_kind = "none"
        self._task_listener: Callable[[Task], None] | None = None
        self._segments: SegmentIndex | None = None
        self._walls_cache: tuple[SegmentIndex, float, float, FloatArray] | None = None
        self._map_pending: OccupancyGrid | None = None
        self._map_event = threading.Event()
        self.rejections: dict[str, int] = {}
        """Messages refused so far, per topic (undecodable, wrong frame, out of bounds)."""
        self.last_rejection: dict[str, str] = {}
        """The reason of the latest refusal, per topic."""
        self._ids = NameIds()
        self._tracker = PoseArrayTracker()
        self._v_cmd = 0.0
        self._sent = (0.0, 0.0)
        self._state = RobotState(x=0.0, y=0.0, theta=0.0, v=0.0)
        self._halt: str | None = "not reset yet"
        self._t0 = time.monotonic()
        self._last_tick = self._t0
        self._last_step = time.monotonic()
        self._stop = threading.Event()
        self._limits = DecodeLimits(max_bytes=s.max_message_bytes, max_sequence=100_000)
        self.published: list[tuple[float, float, float]] = []
        """The last velocity commands sent ``(monotonic time, v, omega)`` (at most 1000)."""
        self.reaction_times_s: collections.deque[float] = collections.deque(maxlen=10_000)
        """From receiving the odometry an observation carried to publishing the command that
        answers it [s]: the controller's planning plus the bridge (the last 10 000)."""
        self._observed_odometry = math.nan
        self._answered = -math.inf  # when the odometry the latest observation carries arrived
        self._odometry_gap = math.inf  # between the two latest odometry messages [s]
        self._commanded = threading.Condition()
        self._steps = 0
        self._waits = 0  # waits for a tick begun
        self.bridge_times_s: collections.deque[float] = collections.deque(maxlen=10_000)
        """The bridge's own time in each :meth:`step` [s]: the command out and the
        observation in, without the wait for the period (the last 10 000)."""
        self._sent_cost = 0.0
        t = s.topics
        try:
            self._cmd: Writer = transport.writer(
                t.cmd_vel, TwistStamped if s.cmd_vel_stamped else Twist, DEFAULT_QOS
            )
            transport.reader(t.odom, Odometry, SENSOR_QOS, self._on_odometry)
            if t.people:
                people_type: type[Message] = (
                    People if s.people_type == "people_msgs/msg/People" else PoseArray
                )
                transport.reader(t.people, people_type, SENSOR_QOS, self._on_people)
            if t.goal:
                transport.reader(t.goal, PoseStamped, DEFAULT_QOS, self._on_goal)
            if t.path:
                transport.reader(t.path, Path, DEFAULT_QOS, self._on_path)
            if t.map:
                transport.reader(t.map, OccupancyGrid, LATCHED_QOS, self._on_map)
        except Exception:
            self.close()
            raise
        self._threads = [
            threading.Thread(target=self._watchdog, name="heyrobot-ros2-watchdog", daemon=True),
            threading.Thread(target=self._map_worker, name="heyrobot-ros2-map", daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    # --- RobotInterface --------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self._dt

    @property
    def settings(self) -> Ros2Settings:
        """The settings."""
        return self._settings

    @property
    def transport(self) -> Transport:
        """The transport (the node publishes its own topics on the same participant)."""
        return self._transport

    @property
    def metadata(self) -> RobotMetadata:
        """Wall clock, self-paced, the configured limits, no camera, no task end; the
        workspace a square of ``workspace_half_m`` about the fixed frame's origin."""
        h = self._settings.workspace_half_m
        return RobotMetadata(
            clock="wall", self_paced=True, limits=self._settings.limits, extent=(-h, -h, h, h)
        )

    def reset(self, *, seed: int | None = None) -> Observation:
        """Stop, wait for odometry (``connect_timeout_s``) and return the first observation.

        ``seed`` is accepted for interface compatibility and ignored (the world is real).

        Raises:
            RobotLinkError: If no usable odometry arrives in time.
            RobotError: If the robot is closed.
        """
        del seed
        with _backend_errors("reset"):
            self._check_open()
            self._send(0.0, 0.0)
            self._v_cmd = 0.0
            deadline = time.monotonic() + self._settings.connect_timeout_s
            with self._fresh_odometry:
                while (
                    self._odometry is None
                    or time.monotonic() - self._odometry.received > self._settings.odom_timeout_s
                ):
                    left = deadline - time.monotonic()
                    if left <= 0:
                        why = self.last_rejection.get(self._settings.topics.odom)
                        raise RobotLinkError(
                            f"no odometry on {self._settings.topics.odom} within "
                            f"{self._settings.connect_timeout_s:g} s"
                            + (f" (refused: {why})" if why else "")
                            + "; is the robot up, on the same ROS_DOMAIN_ID?"
                        )
                    self._fresh_odometry.wait(min(left, 0.1))
            self._t0 = self._last_tick = self._last_step = time.monotonic()
            return self._observe()

    def step(self, command: Command) -> Observation:
        """Publish ``command`` now, wait for the next tick, return the observation
        (:meth:`send`, then :meth:`next_observation`).

        Raises:
            RobotError: If the robot is closed or the command is not finite (zero velocity
                is published first).
        """
        self.send(command)
        return self.next_observation()

    def send(self, command: Command) -> None:
        """Publish ``command`` now (the first half of :meth:`step`).

        The acceleration is integrated into the commanded speed (within the limits and
        :data:`WINDUP_M_S` of the measured speed); the turn rate is clipped. While a fault or
        the lack of a task holds the robot, zero velocity is published instead.

        Raises:
            RobotError: If the robot is closed or the command is not finite (zero velocity
                is published first).
        """
        with _backend_errors("send"):
            started = time.perf_counter()
            self._check_open()
            a, omega = float(command.a), float(command.omega)
            if not (math.isfinite(a) and math.isfinite(omega)):
                self._send(0.0, 0.0)
                raise RobotError(f"command must be finite, got a={a!r}, omega={omega!r}; stopped")
            lim = self._settings.limits
            if self._halt is not None:
                v = omega = 0.0
            else:
                measured = self._state.v
                v = min(
                    max(self._v_cmd + a * self._dt, measured - WINDUP_M_S), measured + WINDUP_M_S
                )
                v = min(max(v, lim.v_min), lim.v_max)
                omega = min(max(omega, -lim.omega_max), lim.omega_max)
            self._v_cmd = v
            self._send(v, omega)
            if math.isfinite(self._observed_odometry):
                self.reaction_times_s.append(time.monotonic() - self._observed_odometry)
                self._observed_odometry = math.nan
            with self._commanded:
                self._steps += 1
                self._commanded.notify_all()
            self._last_step = time.monotonic()
            self._sent_cost = time.perf_counter() - started

    def next_observation(self) -> Observation:
        """Wait for the next tick (see the class docs) and return its observation (the second
        half of :meth:`step`).

        Raises:
            RobotError: If the robot is closed.
        """
        with _backend_errors("next_observation"):
            self._check_open()
            with self._commanded:
                self._waits += 1
                self._commanded.notify_all()
            self._wait_for_tick()
            started = time.perf_counter()
            observation = self._observe()
            sent, self._sent_cost = self._sent_cost, 0.0
            self.bridge_times_s.append(sent + time.perf_counter() - started)
            return observation

    def capture_image(self) -> NDArray[np.uint8]:
        """A black placeholder image of shape :data:`IMAGE_SHAPE` (no camera topic yet)."""
        return np.zeros(IMAGE_SHAPE, dtype=np.uint8)

    def _release(self) -> None:
        """Publish zero velocity, stop the threads and release the transport (``close``)."""
        cmd = getattr(self, "_cmd", None)
        if cmd is not None:
            for _ in range(_ZERO_REPEATS):
                self._send(0.0, 0.0)
            wait = getattr(cmd, "wait_for_acks", None)
            if callable(wait):
                wait(0.2)
        self._stop.set()
        self._map_event.set()
        for thread in getattr(self, "_threads", ()):
            thread.join(timeout=2.0)
        if self._owns_transport:
            self._transport.close()

    def set_task_listener(self, listener: Callable[[Task], None] | None) -> None:
        """Call ``listener(task)`` (from the transport thread) with each new task: a goal,
        a path, or ``Task()`` for an empty path (hold). The current task is handed over at
        once."""
        self._task_listener = listener
        if listener is not None:
            listener(self._task)

    @property
    def task(self) -> Task:
        """The task last received (``Task()`` before any)."""
        return self._task

    # --- status ------------------------------------------------------------------------------
    @property
    def task_kind(self) -> str:
        """``"none"`` (no task yet, or an empty path), ``"goal"``, ``"path"`` or
        ``"reached"``."""
        return self._task_kind

    @property
    def halted(self) -> str | None:
        """Why zero velocity is being published, or ``None`` while the MPC drives."""
        return self._halt

    @property
    def obstacle_count(self) -> int:
        """Wall segments of the current map (0 without a map)."""
        index = self._segments
        return 0 if index is None else len(index)

    @property
    def steps(self) -> int:
        """Commands sent by :meth:`step` so far."""
        return self._steps

    def wait_for_step(self, after: int, timeout: float) -> bool:
        """Wait until :attr:`steps` exceeds ``after`` (or ``timeout`` seconds): a thread that
        would compete with the control loop for the interpreter waits for the next command
        to be out first. Whether it is."""
        with self._commanded:
            return self._commanded.wait_for(lambda: self._steps > after, timeout)

    @property
    def waits(self) -> int:
        """Waits for a tick (:meth:`next_observation`) begun so far."""
        return self._waits

    def wait_for_wait(self, after: int, timeout: float) -> bool:
        """Wait until :attr:`waits` exceeds ``after`` (or ``timeout`` seconds): a thread that
        would compete with the control loop for the interpreter runs once the loop has
        begun waiting for its next tick. Whether it has."""
        with self._commanded:
            return self._commanded.wait_for(lambda: self._waits > after, timeout)

    @property
    def last_command(self) -> tuple[float, float]:
        """The velocity ``(v, omega)`` last published."""
        return self._sent

    # --- incoming (transport thread) -----------------------------------------------------
    def _reject(self, topic: str, reason: str) -> None:
        count = self.rejections.get(topic, 0) + 1
        self.rejections[topic] = count
        self.last_rejection[topic] = reason
        if count in (1, 10, 100, 1000) or count % 10_000 == 0:
            logger.warning("refused a message on %s (%d so far): %s", topic, count, reason)

    def _parse(
        self, topic: str, cls: type[M], payload: bytes, limits: DecodeLimits | None = None
    ) -> M | None:
        try:
            return decode(cls, payload, limits or self._limits)
        except CdrError as exc:
            self._reject(topic, str(exc))
            return None

    def _on_odometry(self, payload: bytes) -> None:
        topic = self._settings.topics.odom
        msg = self._parse(topic, Odometry, payload)
        if msg is None:
            return
        try:
            state = odometry_in(msg, self._settings.fixed_frame)
        except InputRejected as exc:
            self._reject(topic, str(exc))
            return
        with self._fresh_odometry:
            now = time.monotonic()
            if self._odometry is not None:
                self._odometry_gap = now - self._odometry.received
            self._odometry = _Stamped(state, now)
            self._fresh_odometry.notify_all()

    def _on_people(self, payload: bytes) -> None:
        s = self._settings
        topic = s.topics.people
        around = (self._state.x, self._state.y)
        try:
            if s.people_type == "people_msgs/msg/People":
                msg = self._parse(topic, People, payload)
                if msg is None:
                    return
                people = people_in(
                    msg,
                    s.fixed_frame,
                    self._ids,
                    radius=s.person_radius,
                    limit=s.max_people,
                    around=around,
                )
            else:
                poses = self._parse(topic, PoseArray, payload)
                if poses is None:
                    return
                people = self._tracker.update(
                    poses,
                    s.fixed_frame,
                    time.monotonic(),
                    radius=s.person_radius,
                    limit=s.max_people,
                    around=around,
                )
        except InputRejected as exc:
            self._reject(topic, str(exc))
            return
        with self._lock:
            self._people = _Stamped(people, time.monotonic())

    def _on_goal(self, payload: bytes) -> None:
        topic = self._settings.topics.goal
        msg = self._parse(topic, PoseStamped, payload)
        if msg is None:
            return
        try:
            goal = goal_in(msg, self._settings.fixed_frame)
        except InputRejected as exc:
            self._reject(topic, str(exc))
            return
        self._set_goal(goal)
        logger.info("new goal (%.2f, %.2f) from %s", goal[0], goal[1], topic)

    def _on_path(self, payload: bytes) -> None:
        s = self._settings
        topic = s.topics.path
        msg = self._parse(topic, Path, payload)
        if msg is None:
            return
        try:
            points = path_in(msg, s.fixed_frame, s.max_path_points)
        except InputRejected as exc:
            self._reject(topic, str(exc))
            return
        if len(points) == 0:
            self._set_task("none", Task())
            logger.info("empty path on %s: holding position", topic)
        elif len(points) == 1:
            self._set_goal((float(points[0, 0]), float(points[0, 1])))
        else:
            end = (float(points[-1, 0]), float(points[-1, 1]))
            self._set_task("path", Task(path=points, goal=end))

    def _on_map(self, payload: bytes) -> None:
        s = self._settings
        limits = DecodeLimits(max_bytes=s.max_map_cells + 4096, max_sequence=s.max_map_cells)
        grid = self._parse(s.topics.map, OccupancyGrid, payload, limits)
        if grid is None:
            return
        if grid.header.frame_id != s.fixed_frame:
            self._reject(
                s.topics.map,
                f"map in frame {grid.header.frame_id!r}, "
                f"expected the fixed frame {s.fixed_frame!r}",
            )
            return
        with self._lock:
            self._map_pending = grid
        self._map_event.set()

    def _set_goal(self, goal: tuple[float, float]) -> None:
        here = self._state
        if (
            self._settings.behavior == "path"
            and math.hypot(goal[0] - here.x, goal[1] - here.y) > 1e-3
        ):
            line = np.array([[here.x, here.y], [goal[0], goal[1]]])
            self._set_task("goal", Task(path=line, goal=goal))
        else:
            self._set_task("goal", Task(goal=goal))

    def _set_task(self, kind: str, task: Task) -> None:
        with self._lock:
            self._task_kind = kind
            self._task = task
        listener = self._task_listener
        if listener is not None:
            listener(task)

    # --- threads -------------------------------------------------------------------------------
    def _map_worker(self) -> None:
        s = self._settings
        while not self._stop.is_set():
            self._map_event.wait()
            self._map_event.clear()
            with self._lock:
                grid, self._map_pending = self._map_pending, None
            if grid is None or self._stop.is_set():
                continue
            started = time.perf_counter()
            try:
                segments = grid_segments(
                    grid,
                    occupied_threshold=s.occupied_threshold,
                    unknown_is_obstacle=s.unknown_is_obstacle,
                    max_cells=s.max_map_cells,
                )
                index = SegmentIndex(segments)
            except (ConfigError, ValueError, MemoryError) as exc:
                self._reject(s.topics.map, str(exc))
                continue
            self._segments = index
            logger.info(
                "map %d x %d cells -> %d wall segments in %.0f ms",
                grid.info.width,
                grid.info.height,
                len(index),
                1e3 * (time.perf_counter() - started),
            )

    def _watchdog(self) -> None:
        period = min(0.05, self._settings.command_timeout_s / 4)
        while not self._stop.wait(period):
            idle = time.monotonic() - self._last_step
            if idle > self._settings.command_timeout_s and self._sent != (0.0, 0.0):
                logger.warning("no step for %.2f s: zero velocity published", idle)
                self._v_cmd = 0.0
                self._send(0.0, 0.0)

    # --- control thread --------------------------------------------------------------------
    def _send(self, v: float, omega: float) -> None:
        s = self._settings
        twist = twist_out(v, omega)
        msg: Message = (
            TwistStamped(header=header(s.base_frame, time.time()), twist=twist)
            if s.cmd_vel_stamped
            else twist
        )
        self._cmd.write(encode(msg))
        self._sent = (v, omega)
        self.published.append((time.monotonic(), v, omega))
        if len(self.published) > 1000:
            del self.published[:500]

    def _wait_for_tick(self) -> None:
        """Until ``EARLY_DT`` periods after the previous tick; then until an odometry message
        the latest observation did not carry is there (the tick answers it at once, so it
        locks onto the odometry stream), or ``LATE_DT`` periods have passed. With odometry
        faster than twice the control rate, the message must have arrived after the early
        bound (the newest one, not one a period old)."""
        dt = self._dt
        early = self._last_tick + EARLY_DT * dt
        late = self._last_tick + LATE_DT * dt
        now = time.monotonic()
        if now - late > dt:  # far behind (a slow tick): restart the schedule from now
            early, late = now, now + 0.25 * dt
        if early > now:
            time.sleep(early - now)
        with self._fresh_odometry:
            while True:
                now = time.monotonic()
                odom = self._odometry
                if odom is not None and odom.received > self._answered:
                    fast = self._odometry_gap < 0.5 * dt
                    if not fast or odom.received >= early:
                        break
                if now >= late:
                    break
                self._fresh_odometry.wait(late - now)
        self._last_tick = time.monotonic()

    def _observe(self) -> Observation:
        s = self._settings
        now = time.monotonic()
        faults: list[str] = []
        with self._lock:
            odom, people = self._odometry, self._people
        if odom is not None:
            self._state = odom.value
            self._observed_odometry = self._answered = odom.received
        state = self._state
        odom_age = math.inf if odom is None else now - odom.received
        if odom_age > s.odom_timeout_s:
            why = self.last_rejection.get(s.topics.odom)
            faults.append(
                f"no odometry on {s.topics.odom} for more than {s.odom_timeout_s:g} s"
                + (f" (the last one was refused: {why})" if why else "")
            )
        humans: tuple[HumanState, ...] = ()
        if people is not None:
            age = now - people.received
            if age > s.people_timeout_s:
                faults.append(
                    f"the people feed on {s.topics.people} is silent for more than "
                    f"{s.people_timeout_s:g} s"
                )
            humans = (
                tuple(
                    HumanState(
                        id=h.id,
                        x=h.x + h.vx * age,
                        y=h.y + h.vy * age,
                        vx=h.vx,
                        vy=h.vy,
                        radius=h.radius,
                    )
                    for h in people.value
                )
                if age <= s.people_timeout_s
                else people.value
            )
        obstacles = self._nearby_walls(state)
        self._check_reached(state)
        held = self._task_kind in ("none", "reached")
        self._halt = faults[0] if faults else ("waiting for a task" if held else None)
        if self._halt is not None and self._sent != (0.0, 0.0):
            self._v_cmd = 0.0
            self._send(0.0, 0.0)
        return Observation(
            time=now - self._t0,
            robot=state,
            humans=humans,
            obstacles=obstacles,
            stopped=None
            if not held
            else ("goal reached" if self._task_kind == "reached" else "waiting for a task"),
            faults=tuple(faults),
        )

    def _nearby_walls(self, state: RobotState) -> FloatArray:
        """The map's segments near the robot; the last answer while it moved less than
        :data:`REQUERY_M` (queried that much wider, so nothing near is missed)."""
        index = self._segments
        if index is None:
            return np.zeros((0, 2, 2))
        cached = self._walls_cache
        if (
            cached is not None
            and cached[0] is index
            and math.hypot(state.x - cached[1], state.y - cached[2]) < REQUERY_M
        ):
            return cached[3]
        s = self._settings
        walls = index.near(state.x, state.y, s.obstacle_radius_m + REQUERY_M, s.max_obstacles)
        self._walls_cache = (index, state.x, state.y, walls)
        return walls

    def _check_reached(self, state: RobotState) -> None:
        """Hold once the task's target is within ``goal_tolerance_m`` (until the next task)."""
        with self._lock:
            target = self._task.target if self._task_kind in ("goal", "path") else None
            if target is None:
                return
            if (
                math.hypot(target[0] - state.x, target[1] - state.y)
                > self._settings.goal_tolerance_m
            ):
                return
            self._task_kind = "reached"
        logger.info("goal (%.2f, %.2f) reached: holding", target[0], target[1])


@contextlib.contextmanager
def _backend_errors(call: str) -> Iterator[None]:
    """Let HeyRobotError through; wrap anything else in RobotError, cause chained."""
    try:
        yield
    except HeyRobotError:
        raise
    except Exception as exc:
        raise RobotError(f"Ros2Robot.{call}() failed: {type(exc).__name__}: {exc}") from exc


Handler = Callable[[bytes], None]
"""What a transport calls with each message's bytes."""
