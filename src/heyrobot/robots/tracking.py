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

Every datagram is checked before it touches the filter: at most :data:`MAX_DATAGRAM_BYTES`
bytes, JSON nesting at most :data:`MAX_JSON_DEPTH` deep (checked by a linear scan before
parsing), no ``NaN``/``Infinity`` and no number that overflows to infinity, coordinates
within :data:`MAX_COORDINATE_M`, time stamps within :data:`MAX_TIME_STAMP_S`, at most
:data:`MAX_PEOPLE` people, radii in ``(0, MAX_RADIUS_M]``. A datagram failing any check is
dropped whole and counted (:attr:`UdpJsonHumanSource.rejected`, by kind in
:attr:`UdpJsonHumanSource.rejections`); the receiver thread never stops for a datagram.

Sources may report faults. A source with a ``fault()`` method (:class:`FaultReporting`)
returns ``None`` while healthy and a one-line reason otherwise; :func:`source_fault` asks
any source and treats one without the method as never faulty. ``UdpJsonHumanSource``
reports a fault while no valid datagram has arrived for ``TrackerConfig.max_age_s``
(including "none yet"): a silent tracker is a fault, never an empty room.
"""

from __future__ import annotations

import json
import logging
import math
import re
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from heyrobot._validate import is_int, is_number
from heyrobot.errors import ConfigError, RobotError
from heyrobot.robots._types import HumanState

__all__ = [
    "MAX_COORDINATE_M",
    "MAX_DATAGRAM_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_PEOPLE",
    "MAX_RADIUS_M",
    "MAX_SPEED_M_S",
    "MAX_TIME_STAMP_S",
    "Clock",
    "ConstantVelocityTracker",
    "FaultReporting",
    "HumanSource",
    "PoseSource",
    "ScriptedHumanSource",
    "StaticHumanSource",
    "TrackerConfig",
    "UdpJsonHumanSource",
    "source_fault",
]

_log = logging.getLogger(__name__)

Clock = Callable[[], float]

MAX_DATAGRAM_BYTES = 32768
"""Largest tracker datagram accepted [bytes]; larger ones are rejected unread."""
MAX_JSON_DEPTH = 8
"""Deepest JSON nesting accepted in a datagram (the format itself needs 3)."""
MAX_PEOPLE = 256
"""Most people one datagram may carry."""
MAX_COORDINATE_M = 1.0e4
"""Largest accepted magnitude of a position coordinate [m]."""
MAX_RADIUS_M = 10.0
"""Largest accepted radius of a person [m]."""
MAX_TIME_STAMP_S = 1.0e10
"""Largest accepted magnitude of a time stamp [s] (about 317 years)."""
MAX_SPEED_M_S = 20.0
"""A track whose estimated speed exceeds this is restarted at its last measurement [m/s]."""
_MAX_HEADING_RAD = 1.0e3
_GATE = 100.0
"""Squared Mahalanobis distance (10 sigma) beyond which a measurement restarts its track."""
_MAX_INT_DIGITS = 20
_LOG_INTERVAL_S = 10.0
_MAX_FAULT_CHARS = 200


@runtime_checkable
class HumanSource(Protocol):
    """Where a real robot gets the people around it.

    A source may also implement :class:`FaultReporting` (a ``fault()`` method) to say when
    its people cannot be trusted (e.g. the tracker fell silent); one without it is taken
    as never faulty.
    """

    def humans(self) -> tuple[HumanState, ...]:
        """The people tracked now, with velocity estimates, in the world frame."""
        ...

    def close(self) -> None:
        """Release the source's resources. Safe to call twice."""
        ...


@runtime_checkable
class PoseSource(Protocol):
    """An external localisation of the robot itself (e.g. motion capture).

    Like a :class:`HumanSource`, it may implement :class:`FaultReporting`.
    """

    def pose(self) -> tuple[float, float, float] | None:
        """The latest ``(x, y, theta)`` in the world frame, or ``None`` when none is fresh."""
        ...

    def close(self) -> None:
        """Release the source's resources. Safe to call twice."""
        ...


@runtime_checkable
class FaultReporting(Protocol):
    """Optional part of a :class:`HumanSource` or :class:`PoseSource`: its health."""

    def fault(self) -> str | None:
        """``None`` while the source can be trusted, else one line saying what is wrong."""
        ...


def source_fault(source: object) -> str | None:
    """The fault ``source`` reports now, as one line, or ``None``.

    A source without a ``fault()`` method is never faulty. A ``fault()`` that raises is
    itself reported as a fault. Long reasons are cut to 200 characters.
    """
    method = getattr(source, "fault", None)
    if method is None or not callable(method):
        return None
    try:
        reason = method()
    except Exception as exc:  # a broken health check is a fault, not a crash
        reason = f"{type(source).__name__}.fault() failed: {type(exc).__name__}: {exc}"
    if reason is None:
        return None
    line = " ".join(str(reason).split()) or f"{type(source).__name__} reports a fault"
    return line if len(line) <= _MAX_FAULT_CHARS else line[: _MAX_FAULT_CHARS - 3] + "..."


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
    """A track without a measurement for this long, while the feed carries on, is dropped
    [s]; a track is never extrapolated further than this."""
    default_radius: float = 0.3
    """Radius of a person when the measurement gives none [m]."""
    max_age_s: float = 0.5
    """A :class:`UdpJsonHumanSource` with no valid datagram for this long is stale: it
    reports a fault (:meth:`UdpJsonHumanSource.fault`) [s]."""

    def __post_init__(self) -> None:
        values = {
            "position_std": self.position_std,
            "acceleration_std": self.acceleration_std,
            "initial_velocity_std": self.initial_velocity_std,
            "stale_after_s": self.stale_after_s,
            "default_radius": self.default_radius,
            "max_age_s": self.max_age_s,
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

    The filter never produces a non-finite person: measurements must be finite and within
    :data:`MAX_COORDINATE_M`; a stamp earlier than the track's by less than
    ``stale_after_s`` is an out-of-order measurement and ignored, while a jump of the
    sender's clock (backwards by more than that, or forwards by more than
    ``max(1 s, 10 * stale_after_s)``), a measurement more than 10 standard deviations
    from the prediction (an id handed to someone else), a non-finite estimate or a speed
    above :data:`MAX_SPEED_M_S` restarts the track at the measurement.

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
        self._max_gap = max(1.0, 10.0 * config.stale_after_s)

    def update(
        self,
        track_id: int,
        x: float,
        y: float,
        *,
        stamp: float | None = None,
        radius: float | None = None,
    ) -> None:
        """Fuse one position measurement of ``track_id`` taken at ``stamp`` (default: now).

        Raises:
            ConfigError: If the position, stamp or radius is not finite or out of range.
        """
        try:
            x, y = float(x), float(y)
            stamp = None if stamp is None else float(stamp)
            radius = None if radius is None else float(radius)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"measurement of track {track_id} must be numbers: {exc}") from exc
        if not all(math.isfinite(c) and abs(c) <= MAX_COORDINATE_M for c in (x, y)):
            raise ConfigError(
                f"measurement of track {track_id} must be finite and within "
                f"{MAX_COORDINATE_M:g} m, got ({x}, {y})"
            )
        if stamp is not None and not math.isfinite(stamp):
            raise ConfigError(f"time stamp of track {track_id} must be finite, got {stamp!r}")
        if radius is not None and not (math.isfinite(radius) and radius > 0.0):
            raise ConfigError(f"radius of track {track_id} must be positive, got {radius!r}")
        local = self._clock()
        stamp = local if stamp is None else stamp
        cfg = self.config
        r = cfg.default_radius if radius is None else radius
        with self._lock:
            track = self._tracks.get(track_id)
            if track is None or local - track.last_local > cfg.stale_after_s:
                self._tracks[track_id] = _Track(x, y, stamp, local, r, cfg)
                return
            dt = stamp - track.last_stamp
            if -cfg.stale_after_s <= dt < 0.0:
                return  # out-of-order measurement: ignore
            if dt < 0.0 or dt > self._max_gap:
                # The sender's clock jumped: the old state says nothing about this stamp.
                self._tracks[track_id] = _Track(x, y, stamp, local, r, cfg)
                return
            f, qm = _transition(dt, cfg.acceleration_std**2)
            state = f @ track.state
            cov = f @ track.cov @ f.T + qm
            innovation = np.array([x, y]) - self._h @ state
            s = self._h @ cov @ self._h.T + self._r
            s_inv = np.linalg.inv(s)
            if float(innovation @ s_inv @ innovation) > _GATE:
                # Far outside the prediction (the id now names someone else): start afresh.
                self._tracks[track_id] = _Track(x, y, stamp, local, r, cfg)
                return
            gain = cov @ self._h.T @ s_inv
            new_state = state + gain @ innovation
            new_cov = (np.eye(4) - gain @ self._h) @ cov
            speed = math.hypot(float(new_state[2]), float(new_state[3]))
            if not (
                np.all(np.isfinite(new_state))
                and np.all(np.isfinite(new_cov))
                and speed <= MAX_SPEED_M_S
            ):
                self._tracks[track_id] = _Track(x, y, stamp, local, r, cfg)
                return
            track.state = new_state
            track.cov = new_cov
            track.last_stamp = stamp
            track.last_local = local
            track.radius = r

    def humans(self, *, as_of: float | None = None) -> tuple[HumanState, ...]:
        """Live tracks, extrapolated to now, sorted by id; stale tracks are dropped.

        Args:
            as_of: Local time [s] against which staleness is judged (default: now). A
                track whose last measurement is more than ``stale_after_s`` older is
                dropped. :class:`UdpJsonHumanSource` passes the time of its latest people
                datagram, so a silent feed holds its tracks rather than emptying the room.
                Extrapolation is capped at ``stale_after_s`` either way.
        """
        now = self._clock()
        reference = now if as_of is None else as_of
        limit = self.config.stale_after_s
        out: list[HumanState] = []
        with self._lock:
            for track_id in list(self._tracks):
                track = self._tracks[track_id]
                if reference - track.last_local > limit:
                    del self._tracks[track_id]
                    continue
                age = min(max(now - track.last_local, 0.0), limit)
                x, y, vx, vy = (float(v) for v in track.state)
                out.append(
                    HumanState(
                        id=track_id,
                        x=x + vx * age,
                        y=y + vy * age,
                        vx=vx,
                        vy=vy,
                        radius=track.radius,
                    )
                )
        out.sort(key=lambda h: h.id)
        return tuple(out)

    def close(self) -> None:
        """Forget all tracks."""
        with self._lock:
            self._tracks.clear()


class _Rejected(ValueError):
    """A datagram failed a check; ``kind`` names which, for the counters."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(detail)
        self.kind = kind


_STRUCTURE = re.compile(r'["\\\[\]{}]')  # one character class: linear, no backtracking


def _nesting_exceeds(text: str, limit: int) -> bool:
    """Whether JSON ``text`` nests deeper than ``limit`` (brackets inside strings ignored)."""
    depth = 0
    in_string = False
    skip = -1
    for match in _STRUCTURE.finditer(text):
        i = match.start()
        if i == skip:
            continue
        ch = text[i]
        if in_string:
            if ch == "\\":
                skip = i + 1
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > limit:
                return True
        elif ch in "]}":
            depth -= 1
    return False


def _no_constant(name: str) -> float:
    raise _Rejected("non-finite number", f"{name} is not allowed")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _Rejected("non-finite number", f"{text[:40]} overflows to {value}")
    return value


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > _MAX_INT_DIGITS:
        raise _Rejected("number out of range", f"an integer of {len(text)} digits")
    return int(text)


def _number(value: object, what: str, limit: float) -> float:
    if not is_number(value):
        raise _Rejected("malformed", f"{what} must be a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise _Rejected("non-finite number", f"{what} is {number}")
    if abs(number) > limit:
        raise _Rejected("number out of range", f"|{what}| = {abs(number):.3g} > {limit:g}")
    return number


def _stamp(value: object, what: str) -> float | None:
    if value is None:
        return None
    try:
        return _number(value, what, MAX_TIME_STAMP_S)
    except _Rejected as exc:
        raise _Rejected("implausible time stamp", str(exc)) from None


def _parse(data: bytes) -> dict[str, Any]:
    """Bounded, validated decoding of one datagram into a JSON object."""
    if len(data) > MAX_DATAGRAM_BYTES:
        raise _Rejected("oversized", f"more than {MAX_DATAGRAM_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _Rejected("not UTF-8", str(exc)) from None
    if _nesting_exceeds(text, MAX_JSON_DEPTH):
        raise _Rejected("too deeply nested", f"JSON nested deeper than {MAX_JSON_DEPTH}")
    try:
        message = json.loads(
            text,
            parse_constant=_no_constant,
            parse_float=_finite_float,
            parse_int=_bounded_int,
        )
    except _Rejected:
        raise
    except ValueError as exc:
        raise _Rejected("not JSON", str(exc)) from None
    if not isinstance(message, dict):
        raise _Rejected("malformed", "expected a JSON object")
    return message


class UdpJsonHumanSource:
    """Tracked people from JSON datagrams on a UDP port, filtered by a Kalman tracker.

    A background thread receives the datagrams (format and limits in the module
    docstring); a datagram failing any check is dropped, counted in :attr:`rejected` and
    :attr:`rejections`, and logged (once per kind, then at most every 10 s per kind).
    Nothing a sender does stops the thread. When the datagrams carry the robot's pose,
    :meth:`pose` returns it (a :class:`PoseSource`), until it is older than
    ``config.stale_after_s``.

    Staleness: while no valid datagram has arrived for ``config.max_age_s`` (or none yet),
    :meth:`fault` returns a one-line reason; the robot backends put it in
    ``Observation.faults`` and the Navigator brakes. Meanwhile :meth:`humans` keeps the
    last tracks (extrapolated at most ``stale_after_s``): a silent tracker says nothing
    about people leaving. A sender must therefore send at a steady rate, with an empty
    ``"humans"`` list when it sees nobody.

    Args:
        host: Address to bind; ``"127.0.0.1"`` accepts only local senders.
        port: UDP port; 0 picks a free one (see :attr:`address`).
        config: Kalman filter, track management and staleness settings.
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
        except (OSError, OverflowError, TypeError) as exc:
            self._sock.close()
            raise RobotError(
                f"cannot listen for tracker datagrams on {host}:{port}: {exc}; choose a free port"
            ) from exc
        self._sock.settimeout(0.05)
        self._stop = threading.Event()
        self._clock = clock
        self._stale_after = config.stale_after_s
        self._max_age = config.max_age_s
        self._pose: tuple[float, float, float, float] | None = None
        self._last_valid: float | None = None
        self._last_people: float | None = None
        self._stats = threading.Lock()
        self._datagrams = 0
        self._rejected = 0
        self._rejected_since_valid = 0
        self._rejections: dict[str, int] = {}
        self._logged_at: dict[str, float] = {}
        self._unlogged: dict[str, int] = {}
        self._thread = threading.Thread(target=self._run, name="udp-humans", daemon=True)
        self._thread.start()

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)``."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    @property
    def datagrams(self) -> int:
        """Datagrams accepted so far."""
        return self._datagrams

    @property
    def rejected(self) -> int:
        """Datagrams rejected so far (malformed, oversized, too deep, non-finite, ...)."""
        return self._rejected

    @property
    def rejections(self) -> dict[str, int]:
        """Rejected datagrams by kind (e.g. ``{"too deeply nested": 3}``), a copy."""
        with self._stats:
            return dict(self._rejections)

    def humans(self) -> tuple[HumanState, ...]:
        """Live tracks, extrapolated to now; held (not dropped) while the feed is silent."""
        as_of = self._last_people
        if as_of is None:
            return ()
        return self._tracker.humans(as_of=as_of)

    def pose(self) -> tuple[float, float, float] | None:
        """The robot's latest tracked pose ``(x, y, theta)``, or ``None`` if none is fresh."""
        latest = self._pose
        if latest is None or self._clock() - latest[3] > self._stale_after:
            return None
        return latest[0], latest[1], latest[2]

    def fault(self) -> str | None:
        """``None`` while the feed is fresh, else why it cannot be trusted (one line)."""
        if self._stop.is_set():
            return "people tracking is closed"
        if not self._thread.is_alive():
            return "people tracking stopped: the tracker receiver thread ended"
        note = ""
        if self._rejected_since_valid:
            note = f"; {self._rejected_since_valid} datagram(s) rejected since"
        last = self._last_valid
        if last is None:
            return f"people tracking: no valid tracker datagram received yet{note}"
        age = self._clock() - last
        if age > self._max_age:
            return (
                f"people tracking stale: no valid tracker datagram for {age:.2f} s "
                f"(limit {self._max_age:g} s){note}"
            )
        return None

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
                self._receive_one()
            except Exception as exc:  # nothing may end this thread: log it and go on
                self._reject("internal error", f"{type(exc).__name__}: {exc}", exc_info=True)

    def _receive_one(self) -> None:
        try:
            data = self._sock.recv(MAX_DATAGRAM_BYTES + 1)
        except TimeoutError:
            return
        except OSError as exc:
            if not self._stop.is_set():
                self._log_limited("socket error", f"receiving tracker datagrams failed: {exc}", 0)
                self._stop.wait(0.05)
            return
        try:
            self._ingest(data)
        except _Rejected as exc:
            self._reject(exc.kind, str(exc))

    def _reject(self, kind: str, detail: str, *, exc_info: bool = False) -> None:
        with self._stats:
            self._rejected += 1
            self._rejected_since_valid += 1
            self._rejections[kind] = self._rejections.get(kind, 0) + 1
        message = f"rejected tracker datagram ({kind}): {detail}"
        self._log_limited(kind, message, 1, exc_info=exc_info)

    def _log_limited(self, kind: str, message: str, count: int, *, exc_info: bool = False) -> None:
        now = time.monotonic()
        last = self._logged_at.get(kind)
        if last is not None and now - last < _LOG_INTERVAL_S:
            self._unlogged[kind] = self._unlogged.get(kind, 0) + count
            return
        self._logged_at[kind] = now
        more = self._unlogged.pop(kind, 0)
        _log.warning(
            "%s%s",
            message[:300],
            f" [{more} more of this kind since the last report]" if more else "",
            exc_info=exc_info,
        )

    def _ingest(self, data: bytes) -> None:
        message = _parse(data)
        has_people = "humans" in message
        people = message.get("humans")
        robot = message.get("robot")
        if not has_people and robot is None:
            raise _Rejected("malformed", 'expected an object with "humans" and/or "robot"')
        if has_people and not isinstance(people, list):
            raise _Rejected("malformed", '"humans" must be a list')
        people = people if isinstance(people, list) else []
        if len(people) > MAX_PEOPLE:
            raise _Rejected("too many people", f"{len(people)} people (limit {MAX_PEOPLE})")
        pose: tuple[float, float, float] | None = None
        if robot is not None:
            if not isinstance(robot, dict) or not {"x", "y", "theta"} <= robot.keys():
                raise _Rejected("malformed", '"robot" must be an object with x, y and theta')
            pose = (
                _number(robot["x"], "robot x", MAX_COORDINATE_M),
                _number(robot["y"], "robot y", MAX_COORDINATE_M),
                _number(robot["theta"], "robot theta", _MAX_HEADING_RAD),
            )
        default_stamp = _stamp(message.get("t"), "t")
        measurements = []
        for person in people:
            if not isinstance(person, dict):
                raise _Rejected("malformed", "each person must be an object")
            track_id = person.get("id")
            if not is_int(track_id):
                raise _Rejected("malformed", f"person id must be an integer, got {track_id!r}")
            if "x" not in person or "y" not in person:
                raise _Rejected("malformed", f"person {track_id} needs x and y")
            x = _number(person["x"], f"x of person {track_id}", MAX_COORDINATE_M)
            y = _number(person["y"], f"y of person {track_id}", MAX_COORDINATE_M)
            stamp = _stamp(person.get("t"), f"t of person {track_id}")
            radius = person.get("radius")
            if radius is not None:
                radius = _number(radius, f"radius of person {track_id}", MAX_RADIUS_M)
                if radius <= 0.0:
                    raise _Rejected("malformed", f"radius of person {track_id} must be positive")
            measurements.append((track_id, x, y, default_stamp if stamp is None else stamp, radius))
        for track_id, x, y, stamp, radius in measurements:
            self._tracker.update(track_id, x, y, stamp=stamp, radius=radius)
        local = self._clock()
        if pose is not None:
            self._pose = (*pose, local)
        if has_people:
            self._last_people = local
        self._last_valid = local
        with self._stats:
            self._datagrams += 1
            self._rejected_since_valid = 0
