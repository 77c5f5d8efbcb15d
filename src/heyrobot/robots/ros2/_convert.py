"""Between ROS 2 messages and heyrobot's types: what comes in (odometry, people, goal, path)
is checked here (frame, finite numbers, sizes) and what goes out (commands, plan, markers,
``/tf``) is built here, for DDS and for MCAP recordings alike.

Every ``*_in`` function raises :class:`InputRejected` with a one-line reason for a message
that cannot be used; the caller counts it and keeps the previous value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.mpc.corridor import corridor_polygon
from heyrobot.robots._types import HumanState, RobotState
from heyrobot.robots.ros2._msgs import (
    ColorRGBA,
    Duration,
    Header,
    Marker,
    MarkerArray,
    Odometry,
    Path,
    People,
    Point,
    Pose,
    PoseArray,
    PoseStamped,
    PoseWithCovariance,
    Quaternion,
    TFMessage,
    Time,
    Transform,
    TransformStamped,
    Twist,
    TwistWithCovariance,
    Vector3,
)

__all__ = [
    "MAX_COORDINATE_M",
    "InputRejected",
    "NameIds",
    "PoseArrayTracker",
    "goal_in",
    "header",
    "markers_out",
    "odometry_in",
    "odometry_out",
    "path_in",
    "path_out",
    "people_in",
    "quaternion",
    "stamp",
    "tf_out",
    "twist_out",
    "yaw",
]

MAX_COORDINATE_M = 1e5
"""Positions farther than this from the origin are refused [m]."""
MAX_SPEED = 50.0
"""Speeds above this are refused [m/s, rad/s]."""


class InputRejected(ValueError):
    """A message that cannot be used (wrong frame, non-finite or out-of-range values)."""


def stamp(t: float) -> Time:
    """A ROS time from seconds since the epoch (or since the start of a recording)."""
    t = max(0.0, float(t))
    sec = int(t)
    nanosec = min(int(round((t - sec) * 1e9)), 999_999_999)
    return Time(sec=sec, nanosec=nanosec)


def header(frame: str, t: float) -> Header:
    """A header in ``frame`` at ``t`` seconds."""
    return Header(stamp=stamp(t), frame_id=frame)


def yaw(q: Quaternion) -> float:
    """The yaw of a quaternion [rad] (rotation about z)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion(theta: float) -> Quaternion:
    """The rotation by ``theta`` about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))


def _frame(got: str, want: str, what: str) -> None:
    if got != want:
        raise InputRejected(
            f"{what} in frame {got!r}, expected the fixed frame {want!r} "
            "(heyrobot does not transform; publish in the fixed frame or set fixed_frame)"
        )


def _position(x: float, y: float, what: str) -> tuple[float, float]:
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputRejected(f"{what}: non-finite position")
    if max(abs(x), abs(y)) > MAX_COORDINATE_M:
        raise InputRejected(f"{what}: position beyond {MAX_COORDINATE_M:g} m")
    return float(x), float(y)


def _heading(q: Quaternion, what: str) -> float:
    values = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        raise InputRejected(f"{what}: non-finite orientation")
    if sum(v * v for v in values) < 1e-12:
        raise InputRejected(f"{what}: zero quaternion")
    return yaw(q)


def odometry_in(msg: Odometry, frame: str) -> RobotState:
    """The robot's state from an odometry message in ``frame``.

    Raises:
        InputRejected: For another frame or non-finite or absurd values.
    """
    _frame(msg.header.frame_id, frame, "odometry")
    p = msg.pose.pose
    x, y = _position(p.position.x, p.position.y, "odometry")
    theta = _heading(p.orientation, "odometry")
    v, omega = msg.twist.twist.linear.x, msg.twist.twist.angular.z
    if not (math.isfinite(v) and math.isfinite(omega)) or max(abs(v), abs(omega)) > MAX_SPEED:
        raise InputRejected("odometry: non-finite or absurd speed")
    return RobotState(x=x, y=y, theta=theta, v=float(v), omega=float(omega))


def goal_in(msg: PoseStamped, frame: str) -> tuple[float, float]:
    """The goal position of a pose in ``frame``.

    Raises:
        InputRejected: For another frame or a non-finite position.
    """
    _frame(msg.header.frame_id, frame, "goal")
    _heading(msg.pose.orientation, "goal")
    return _position(msg.pose.position.x, msg.pose.position.y, "goal")


def path_in(msg: Path, frame: str, max_points: int) -> FloatArray:
    """The way-points ``(P, 2)`` of a path in ``frame`` (consecutive duplicates dropped).

    Raises:
        InputRejected: For another frame, too many poses or a non-finite position.
    """
    _frame(msg.header.frame_id, frame, "path")
    if len(msg.poses) > max_points:
        raise InputRejected(f"path of {len(msg.poses)} poses (at most {max_points})")
    for pose in msg.poses:
        if pose.header.frame_id not in ("", frame):
            _frame(pose.header.frame_id, frame, "path pose")
    points = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses], dtype=float)
    points = points.reshape(-1, 2)
    if not np.all(np.isfinite(points)) or (len(points) and np.abs(points).max() > MAX_COORDINATE_M):
        raise InputRejected("path: non-finite or far-away way-point")
    if len(points) > 1:
        keep = np.concatenate([[True], np.any(np.diff(points, axis=0) != 0.0, axis=1)])
        points = points[keep]
    return points


class NameIds:
    """Integer track ids for people's names: a name that is an integer keeps its value,
    any other name gets the next free id. Bounded: the oldest names are forgotten."""

    def __init__(self, capacity: int = 4096) -> None:
        self._ids: dict[str, int] = {}
        self._next = 1_000_000
        self._capacity = capacity

    def id(self, name: str) -> int:
        """The id of ``name``."""
        text = name.strip()
        if text.isdigit() and len(text) <= 9:
            return int(text)
        known = self._ids.get(text)
        if known is not None:
            return known
        if len(self._ids) >= self._capacity:
            self._ids.pop(next(iter(self._ids)))
        self._next += 1
        self._ids[text] = self._next
        return self._next


def _nearest(people: list[HumanState], around: tuple[float, float], limit: int) -> list[HumanState]:
    if len(people) <= limit:
        return people
    x, y = around
    return sorted(people, key=lambda h: (h.x - x) ** 2 + (h.y - y) ** 2)[:limit]


def people_in(
    msg: People,
    frame: str,
    ids: NameIds,
    *,
    radius: float,
    limit: int,
    around: tuple[float, float],
) -> tuple[HumanState, ...]:
    """The people of a ``people_msgs/People`` message in ``frame`` (the nearest ``limit``
    to ``around``).

    Raises:
        InputRejected: For another frame, a non-finite value or a repeated name.
    """
    _frame(msg.header.frame_id, frame, "people")
    out: list[HumanState] = []
    seen: set[int] = set()
    for person in msg.people:
        x, y = _position(person.position.x, person.position.y, f"person {person.name!r}")
        vx, vy = person.velocity.x, person.velocity.y
        if not (math.isfinite(vx) and math.isfinite(vy)) or max(abs(vx), abs(vy)) > MAX_SPEED:
            raise InputRejected(f"person {person.name!r}: non-finite or absurd velocity")
        track = ids.id(person.name)
        if track in seen:
            raise InputRejected(f"person name {person.name!r} appears twice in one message")
        seen.add(track)
        out.append(HumanState(id=track, x=x, y=y, vx=float(vx), vy=float(vy), radius=radius))
    return tuple(_nearest(out, around, limit))


class PoseArrayTracker:
    """People from ``geometry_msgs/PoseArray`` (positions only): each pose is matched to
    the nearest person of the previous message within ``gate_m`` (greedy, nearest pairs
    first); a match keeps its id and gets a smoothed finite-difference velocity, a new
    pose gets a new id and zero velocity."""

    def __init__(self, *, gate_m: float = 0.6, smoothing: float = 0.5) -> None:
        self._gate = gate_m
        self._alpha = smoothing
        self._last: dict[int, tuple[float, float, float, float]] = {}  # id -> x, y, vx, vy
        self._time: float | None = None
        self._next = 1

    def update(
        self,
        msg: PoseArray,
        frame: str,
        t: float,
        *,
        radius: float,
        limit: int,
        around: tuple[float, float],
    ) -> tuple[HumanState, ...]:
        """The people of ``msg``, received at ``t`` [s].

        Raises:
            InputRejected: For another frame or a non-finite position.
        """
        _frame(msg.header.frame_id, frame, "people")
        points = [_position(p.position.x, p.position.y, "person") for p in msg.poses]
        if len(points) > 4 * max(limit, 1):
            points = sorted(points, key=lambda q: (q[0] - around[0]) ** 2 + (q[1] - around[1]) ** 2)
            points = points[: 4 * max(limit, 1)]
        dt = None if self._time is None else t - self._time
        pairs = sorted(
            (math.hypot(px - lx, py - ly), i, track)
            for i, (px, py) in enumerate(points)
            for track, (lx, ly, _, _) in self._last.items()
        )
        matched: dict[int, int] = {}
        used: set[int] = set()
        for distance, i, track in pairs:
            if distance > self._gate:
                break
            if i in matched or track in used:
                continue
            matched[i] = track
            used.add(track)
        current: dict[int, tuple[float, float, float, float]] = {}
        out: list[HumanState] = []
        for i, (px, py) in enumerate(points):
            vx = vy = 0.0
            if i not in matched:
                track = self._next
                self._next += 1
            elif dt is not None and dt > 1e-3:
                track = matched[i]
                lx, ly, lvx, lvy = self._last[track]
                a = self._alpha
                vx = a * (px - lx) / dt + (1 - a) * lvx
                vy = a * (py - ly) / dt + (1 - a) * lvy
                if max(abs(vx), abs(vy)) > MAX_SPEED:
                    vx = vy = 0.0
            else:
                track = matched[i]
            current[track] = (px, py, vx, vy)
            out.append(HumanState(id=track, x=px, y=py, vx=vx, vy=vy, radius=radius))
        self._last = current
        self._time = t
        return tuple(_nearest(out, around, limit))


# ---- out ----------------------------------------------------------------------------------------
def twist_out(v: float, omega: float) -> Twist:
    """A velocity command (forward speed, turn rate)."""
    return Twist(linear=Vector3(x=float(v)), angular=Vector3(z=float(omega)))


def odometry_out(state: RobotState, frame: str, child: str, t: float) -> Odometry:
    """An odometry message of ``state`` (for recordings)."""
    return Odometry(
        header=header(frame, t),
        child_frame_id=child,
        pose=PoseWithCovariance(
            pose=Pose(position=Point(x=state.x, y=state.y), orientation=quaternion(state.theta))
        ),
        twist=TwistWithCovariance(twist=twist_out(state.v, state.omega)),
    )


def tf_out(state: RobotState, frame: str, child: str, t: float) -> TFMessage:
    """The transform ``frame`` -> ``child`` of the robot's pose."""
    return TFMessage(
        transforms=(
            TransformStamped(
                header=header(frame, t),
                child_frame_id=child,
                transform=Transform(
                    translation=Vector3(x=state.x, y=state.y), rotation=quaternion(state.theta)
                ),
            ),
        )
    )


def path_out(states: FloatArray, frame: str, t: float) -> Path:
    """A plan ``(N + 1, >= 3)`` (x, y, theta, ...) as a path; rows with non-finite values
    are left out."""
    h = header(frame, t)
    poses = tuple(
        PoseStamped(header=h, pose=Pose(position=Point(x=x, y=y), orientation=quaternion(th)))
        for x, y, th in np.asarray(states, dtype=float)
        .reshape(-1, states.shape[-1])[:, :3]
        .tolist()
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(th)
    )
    return Path(header=h, poses=poses)


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


_LIFETIME = Duration(sec=1, nanosec=0)
_NS = "heyrobot"


def markers_out(
    *,
    frame: str,
    t: float,
    predictions: FloatArray,
    halfspaces: FloatArray | None,
    robot: tuple[float, float],
    people: Sequence[HumanState] = (),
    robot_radius: float = 0.3,
    goal: tuple[float, float] | None = None,
) -> MarkerArray:
    """The markers of one tick: a ``DELETEALL``, each person's predicted path (line strip)
    and disc (cylinder), the free-space corridor of the first stage (line strip), the
    robot's disc and the goal. Each lasts one second unless replaced."""
    h = header(frame, t)
    markers: list[Marker] = [Marker(header=h, ns=_NS, action=Marker.DELETEALL)]
    next_id = 0

    def add(**fields: object) -> None:
        nonlocal next_id
        markers.append(Marker(header=h, ns=_NS, id=next_id, lifetime=_LIFETIME, **fields))  # type: ignore[arg-type]
        next_id += 1

    tracks = np.asarray(predictions, dtype=float)
    for track in tracks.reshape(-1, *tracks.shape[-2:]) if tracks.size else ():
        points = tuple(
            Point(x=x, y=y) for x, y in track.tolist() if math.isfinite(x) and math.isfinite(y)
        )
        if len(points) >= 2:
            add(
                type=Marker.LINE_STRIP,
                scale=Vector3(x=0.04),
                color=_color(1.0, 0.55, 0.1, 0.9),
                points=points,
            )
    for person in people:
        add(
            type=Marker.CYLINDER,
            pose=Pose(position=Point(x=person.x, y=person.y, z=0.5)),
            scale=Vector3(x=2 * person.radius, y=2 * person.radius, z=1.0),
            color=_color(0.9, 0.3, 0.1, 0.6),
        )
    if halfspaces is not None and len(halfspaces):
        polygon = corridor_polygon(halfspaces[0], np.array(robot))
        if len(polygon) >= 4:
            loop = polygon.tolist()
            add(
                type=Marker.LINE_STRIP,
                scale=Vector3(x=0.03),
                color=_color(0.2, 0.8, 0.3, 0.9),
                points=tuple(Point(x=x, y=y) for x, y in loop),
            )
    add(
        type=Marker.CYLINDER,
        pose=Pose(position=Point(x=robot[0], y=robot[1], z=0.1)),
        scale=Vector3(x=2 * robot_radius, y=2 * robot_radius, z=0.2),
        color=_color(0.1, 0.4, 0.9, 0.7),
    )
    if goal is not None:
        add(
            type=Marker.SPHERE,
            pose=Pose(position=Point(x=goal[0], y=goal[1], z=0.1)),
            scale=Vector3(x=0.3, y=0.3, z=0.3),
            color=_color(0.1, 0.8, 0.2, 0.9),
        )
    return MarkerArray(markers=tuple(markers))
