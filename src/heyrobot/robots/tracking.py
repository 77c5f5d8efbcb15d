"""People from an external tracker: sources, a UDP JSON feed and a Kalman filter.

Real robots do not see people the way the simulator does. A :class:`HumanSource` supplies
the tracked people for each observation. :class:`UdpJsonHumanSource` listens for datagrams
from a motion-capture or perception process and runs every track through a
constant-velocity Kalman filter (:class:`ConstantVelocityTracker`), which estimates the
velocities the MPC's predictions need from noisy positions and drops tracks that fall
silent.

The datagram format (UTF-8 JSON, one object per datagram)::

    {"t": 12.345,
     "humans": [{"id": 3, "x": 1.20, "y": -0.40, "radius": 0.3}, ...],
     "robot": {"x": 0.10, "y": 0.00, "theta": 0.05}}

``t`` (optional, seconds on the sender's clock) time-stamps the measurements; a person may
carry its own ``"t"``. Without one, the arrival time is used. ``radius`` is optional.
``robot`` (optional) is the robot's own pose when the tracker localises it too (a
motion-capture system does); the source then also serves as a :class:`PoseSource`. At least
one of ``humans`` and ``robot`` must be present. Positions are in the world frame.
"""

from __future__ import annotations

import json
import logging
import math
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from heyrobot.errors import ConfigError, RobotError
from heyrobot.robots._types import HumanState

__all__ = [
    "ConstantVelocityTracker",
    "HumanSource",
    "PoseSource",
    "ScriptedHumanSource",
    "StaticHumanSource",
    "TrackerConfig",
    "UdpJsonHumanSource",
]

_log = logging.getLogger(__name__)

Clock = Callable[[], float]


@runtime_checkable
class HumanSource(Protocol):
    """Where a real robot gets the people around it."""

    def humans(self) -> tuple[HumanState, ...]:
        """The people tracked now, with velocity estimates, in the world frame."""
        ...

    def close(self) -> None:
        """Release the source's resources. Safe to call twice."""
        ...


@runtime_checkable
class PoseSource(Protocol):
    """An external localisation of the robot itself (e.g. motion capture)."""

    def pose(self) -> tuple[float, float, float] | None:
        """The latest ``(x, y, theta)`` in the world frame, or ``None`` when none is fresh."""
        ...

    def close(self) -> None:
        """Release the source's resources. Safe to call twice."""
        ...


class StaticHumanSource:
    """A fixed set of people (standing still unless their velocity says otherwise).

    The positions never change; use :class:`ScriptedHumanSource` for people that move.
    ``StaticHumanSource()`` is an empty source: a robot without a tracker.
    """

    def __init__(self, humans: Sequence[HumanState] = ()) -> None:
        self._humans = tuple(humans)

    def humans(self) -> tuple[HumanState, ...]:
        """The fixed people."""
        return self._humans

    def close(self) -> None:
        """Nothing to release."""


class ScriptedHumanSource:
    """People walking in straight lines at their constant velocity, on the wall clock.

    Handy with the Kobuki emulator: each person starts at its given position when the source
    is created and moves with ``(vx, vy)``.

    Args:
        humans: The people at time zero.
        clock: Monotonic clock [s]; injectable for tests.
    """

    def __init__(self, humans: Sequence[HumanState], *, clock: Clock = time.monotonic) -> None:
        self._start = tuple(humans)
        self._clock = clock
        self._t0 = clock()

    def humans(self) -> tuple[HumanState, ...]:
        """The people at the current time."""
        t = self._clock() - self._t0
        return tuple(
            HumanState(
                id=h.id, x=h.x + h.vx * t, y=h.y + h.vy * t, vx=h.vx, vy=h.vy, radius=h.radius
            )
            for h in self._start
        )

    def close(self) -> None:
        """Nothing to release."""


@dataclass(frozen=True, kw_only=True)
class TrackerConfig:
    """Noise model and track management of :class:`ConstantVelocityTracker`."""

    position_std: float = 0.05
    """Standard deviation of a position measurement [m]."""
    acceleration_std: float = 1.0
    """Standard deviation of the white-noise acceleration driving the model [m/s^2]."""
    initial_velocity_std: float = 1.0
    """Prior standard deviation of a new track's velocity [m/s]."""
    stale_after_s: float = 0.5
    """A track without a measurement for this long is dropped [s]."""
    default_radius: float = 0.3
    """Radius of a person when the measurement gives none [m]."""

    def __post_init__(self) -> None:
        values = {
            "position_std": self.position_std,
            "acceleration_std": self.acceleration_std,
            "initial_velocity_std": self.initial_velocity_std,
            "stale_after_s": self.stale_after_s,
            "default_radius": self.default_radius,
        }
        for name, value in values.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"TrackerConfig.{name} must be a positive number, got {value!r}")


class _Track:
    __slots__ = ("cov", "last_local", "last_stamp", "radius", "state")

    def __init__(
        self, x: float, y: float, stamp: float, local: float, radius: float, cfg: TrackerConfig
    ) -> None:
        self.state = np.array([x, y, 0.0, 0.0])
        p_pos, p_vel = cfg.position_std**2, cfg.initial_velocity_std**2
        self.cov = np.diag([p_pos, p_pos, p_vel, p_vel])
        self.last_stamp = stamp
        self.last_local = local
        self.radius = radius


def _transition(dt: float, q: float) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    # Discrete white-noise acceleration (per axis [[dt^4/4, dt^3/2], [dt^3/2, dt^2]] * q).
    q11, q12, q22 = dt**4 / 4.0 * q, dt**3 / 2.0 * q, dt**2 * q
    qm = np.array(
        [[q11, 0.0, q12, 0.0], [0.0, q11, 0.0, q12], [q12, 0.0, q22, 0.0], [0.0, q12, 0.0, q22]]
    )
    return f, qm


class ConstantVelocityTracker:
    """A constant-velocity Kalman filter per track id, with stale-track dropping.

    State ``(x, y, vx, vy)``; measurements are positions. Each track keeps its own time axis
    (the measurement stamps); :meth:`humans` extrapolates every live track from its last
    update to the query time on the local clock. Thread-safe.

    Args:
        config: Noise model and track management.
        clock: Local monotonic clock [s] that judges staleness; injectable for tests.
    """

    def __init__(
        self, config: TrackerConfig = TrackerConfig(), *, clock: Clock = time.monotonic
    ) -> None:
        self.config = config
        self._clock = clock
        self._tracks: dict[int, _Track] = {}
        self._lock = threading.Lock()
        self._h = np.zeros((2, 4))
        self._h[0, 0] = self._h[1, 1] = 1.0
        self._r = np.eye(2) * config.position_std**2

    def update(
        self,
        track_id: int,
        x: float,
        y: float,
        *,
        stamp: float | None = None,
        radius: float | None = None,
    ) -> None:
        """Fuse one position measurement of ``track_id`` taken at ``stamp`` (default: now)."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ConfigError(f"measurement of track {track_id} must be finite, got ({x}, {y})")
        local = self._clock()
        stamp = local if stamp is None else stamp
        cfg = self.config
        with self._lock:
            track = self._tracks.get(track_id)
            r = cfg.default_radius if radius is None else radius
            if track is None or local - track.last_local > cfg.stale_after_s:
                self._tracks[track_id] = _Track(x, y, stamp, local, r, cfg)
                return
            dt = stamp - track.last_stamp
            if dt < 0.0:
                return  # out-of-order measurement: ignore
            f, qm = _transition(dt, cfg.acceleration_std**2)
            state = f @ track.state
            cov = f @ track.cov @ f.T + qm
            innovation = np.array([x, y]) - self._h @ state
            s = self._h @ cov @ self._h.T + self._r
            gain = cov @ self._h.T @ np.linalg.inv(s)
            track.state = state + gain @ innovation
            track.cov = (np.eye(4) - gain @ self._h) @ cov
            track.last_stamp = stamp
            track.last_local = local
            track.radius = r

    def humans(self) -> tuple[HumanState, ...]:
        """Live tracks, extrapolated to now, sorted by id; stale tracks are dropped."""
        now = self._clock()
        out: list[HumanState] = []
        with self._lock:
            for track_id in list(self._tracks):
                track = self._tracks[track_id]
                age = now - track.last_local
                if age > self.config.stale_after_s:
                    del self._tracks[track_id]
                    continue
                x, y, vx, vy = track.state
                out.append(
                    HumanState(
                        id=track_id,
                        x=float(x + vx * age),
                        y=float(y + vy * age),
                        vx=float(vx),
                        vy=float(vy),
                        radius=track.radius,
                    )
                )
        out.sort(key=lambda h: h.id)
        return tuple(out)

    def close(self) -> None:
        """Forget all tracks."""
        with self._lock:
            self._tracks.clear()


class UdpJsonHumanSource:
    """Tracked people from JSON datagrams on a UDP port, filtered by a Kalman tracker.

    A background thread receives the datagrams (format in the module docstring); malformed
    ones are logged and skipped. When the datagrams carry the robot's pose, :meth:`pose`
    returns it (a :class:`PoseSource`), until it is older than ``config.stale_after_s``.

    Args:
        host: Address to bind; ``"127.0.0.1"`` accepts only local senders.
        port: UDP port; 0 picks a free one (see :attr:`address`).
        config: Kalman filter and track management settings.
        clock: Local monotonic clock [s]; injectable for tests.

    Raises:
        RobotError: If the socket cannot be bound.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        config: TrackerConfig = TrackerConfig(),
        clock: Clock = time.monotonic,
    ) -> None:
        self._tracker = ConstantVelocityTracker(config, clock=clock)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as exc:
            self._sock.close()
            raise RobotError(
                f"cannot listen for tracker datagrams on {host}:{port}: {exc}; choose a free port"
            ) from exc
        self._sock.settimeout(0.05)
        self._stop = threading.Event()
        self._clock = clock
        self._stale_after = config.stale_after_s
        self._pose: tuple[float, float, float, float] | None = None
        self.datagrams = 0
        """Datagrams accepted so far."""
        self.rejected = 0
        """Datagrams rejected as malformed."""
        self._thread = threading.Thread(target=self._run, name="udp-humans", daemon=True)
        self._thread.start()

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)``."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def humans(self) -> tuple[HumanState, ...]:
        """Live tracks, extrapolated to now."""
        return self._tracker.humans()

    def pose(self) -> tuple[float, float, float] | None:
        """The robot's latest tracked pose ``(x, y, theta)``, or ``None`` if none is fresh."""
        latest = self._pose
        if latest is None or self._clock() - latest[3] > self._stale_after:
            return None
        return latest[0], latest[1], latest[2]

    def close(self) -> None:
        """Stop listening. Safe to call twice."""
        if not self._stop.is_set():
            self._stop.set()
            self._thread.join(timeout=1.0)
            self._sock.close()

    def __enter__(self) -> UdpJsonHumanSource:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                self._ingest(data)
            except (ValueError, TypeError, KeyError) as exc:
                self.rejected += 1
                _log.warning("rejected tracker datagram: %s", exc)

    def _ingest(self, data: bytes) -> None:
        message = json.loads(data.decode("utf-8"))
        if not isinstance(message, dict):
            raise ValueError("expected a JSON object")
        people = message.get("humans", [])
        robot = message.get("robot")
        if not isinstance(people, list) or ("humans" not in message and robot is None):
            raise ValueError('expected an object with a "humans" list and/or a "robot" pose')
        pose: tuple[float, float, float] | None = None
        if robot is not None:
            if not isinstance(robot, dict):
                raise ValueError('"robot" must be an object with x, y and theta')
            pose = (float(robot["x"]), float(robot["y"]), float(robot["theta"]))
            if not all(math.isfinite(c) for c in pose):
                raise ValueError(f"robot pose must be finite, got {pose}")
        default_stamp = message.get("t")
        measurements = []
        for person in people:
            if not isinstance(person, dict):
                raise ValueError("each person must be an object")
            track_id = person["id"]
            if not isinstance(track_id, int) or isinstance(track_id, bool):
                raise ValueError(f"person id must be an integer, got {track_id!r}")
            stamp = person.get("t", default_stamp)
            radius = person.get("radius")
            if radius is not None and not (math.isfinite(float(radius)) and float(radius) > 0):
                raise ValueError(f"person radius must be positive, got {radius!r}")
            measurements.append(
                (
                    track_id,
                    float(person["x"]),
                    float(person["y"]),
                    None if stamp is None else float(stamp),
                    None if radius is None else float(radius),
                )
            )
        for track_id, x, y, stamp, radius in measurements:
            self._tracker.update(track_id, x, y, stamp=stamp, radius=radius)
        if pose is not None:
            self._pose = (*pose, self._clock())
        self.datagrams += 1
