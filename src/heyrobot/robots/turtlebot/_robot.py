"""TurtlebotRobot: a Turtlebot 2 (Kobuki base) over a serial port, behind RobotInterface."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections.abc import Iterator, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import (
    ConfigError,
    HeyRobotError,
    MissingExtraError,
    RobotError,
    RobotLinkError,
)
from heyrobot.robots._types import (
    Command,
    HumanState,
    Observation,
    Robot,
    RobotMetadata,
    RobotState,
)
from heyrobot.robots.tracking import (
    HumanSource,
    PoseSource,
    ScriptedHumanSource,
    StaticHumanSource,
    source_fault,
)
from heyrobot.robots.turtlebot._driver import (
    DriverLink,
    DriverProcess,
    DriverSettings,
    LocalDriver,
)
from heyrobot.robots.turtlebot._emulator import KobukiEmulator
from heyrobot.robots.turtlebot._protocol import (
    FirmwareVersion,
    HardwareVersion,
    UniqueDeviceId,
)

__all__ = [
    "IMAGE_SHAPE",
    "KOBUKI_LIMITS",
    "StopReason",
    "TurtlebotRobot",
    "emulated_turtlebot",
]

_log = logging.getLogger(__name__)

StopReason = Literal["bumper", "cliff", "wheel_drop", "command_timeout"]
"""Why the base stopped itself, as reported in ``Observation.stopped``."""

KOBUKI_LIMITS = UnicycleLimits(v_min=0.0, v_max=0.7, a_min=-1.0, a_max=0.5, omega_max=1.9)
"""Limits for a Kobuki base: 0.7 m/s top speed, and 1.9 rad/s (110 deg/s), the rate up to
which its gyro is specified; gentle accelerations suit the base's wheel controller."""

IMAGE_SHAPE = (240, 320, 3)
"""Shape of the placeholder image :meth:`TurtlebotRobot.capture_image` returns."""

_DRIVER_IN_PROCESS = os.name != "posix"
"""Run the serial driver in threads of this process (where a child process with an
inherited socket is not available) instead of its own process."""
_START_ALLOWANCE_S = 15.0
"""Time allowed for the driver process to start (interpreter, imports) on a loaded machine."""
_RESET_ALLOWANCE_S = 2.0
"""Time allowed on top of ``connect_timeout_s`` for the driver to answer a reset (the base
is sent a stop, with the short call timeout, before the reset is asked for)."""


class TurtlebotRobot(Robot):
    """A Turtlebot 2 driven over its Kobuki base's serial port (``RobotInterface``).

    The serial driver runs in a child process of its own (see docs/turtlebot.md, "The
    safety path"): it resends the current velocity command at 50 Hz, reads the feedback
    stream (odometry from the wheel encoders, heading from the gyro) and stops the base on
    a bumper, cliff or wheel drop, on a command timeout and on a lost link, however busy
    the calling process is (a thread holding the GIL for seconds cannot delay it). ``step``
    integrates the MPC's acceleration into the commanded forward speed (clamped to
    ``limits``) and clamps the angular speed.

    ``step`` is paced by wall time: it applies the command at once, then waits until ``dt``
    has elapsed since the previous observation was taken, and returns the observation at
    that instant. If the caller is late by more than one period, the schedule restarts from
    now rather than bursting.

    Safety: the base is stopped (zero velocity sent) on :meth:`close`, when no new command
    arrives within ``command_timeout_s`` while moving, and while a bumper, cliff or wheel
    drop sensor fires; ``Observation.stopped`` names the reason. When no valid feedback
    arrives for ``feedback_timeout_s`` the link is considered lost: the base is sent a stop
    and the next ``step`` raises :class:`~heyrobot.errors.RobotLinkError`, as does every
    later one until :meth:`reset` finds the link alive again. If the driver process dies,
    or does not answer a request within ``command_timeout_s`` (frozen, or blocked in a
    write to a wedged USB adapter), it is ended, a stop is sent from this process and
    every later call raises ``RobotLinkError``.

    Faults: ``Observation.faults`` lists, one line each, what the sensors around the base
    report as broken in this step: a stale people tracker (see
    :func:`~heyrobot.robots.tracking.source_fault`), a human or pose source that raised or
    returned non-finite values (those values are dropped), a stale localisation. The
    Navigator brakes while any fault is present.

    Errors: every call raises only :class:`~heyrobot.errors.HeyRobotError` subclasses;
    anything else a backend call runs into is wrapped in
    :class:`~heyrobot.errors.RobotError` with the cause chained.

    Args:
        port: Serial device of the base, e.g. ``/dev/kobuki`` or ``/dev/ttyUSB0``.
        humans: Where tracked people come from; ``None`` means no tracker (no people). The
            robot takes ownership and closes it in :meth:`close`.
        localization: External localisation of the robot (e.g. motion capture, often the
            same :class:`~heyrobot.robots.tracking.UdpJsonHumanSource` as ``humans``). While
            it reports a fresh pose, the observed pose is that pose and odometry is
            re-anchored to it, so odometry carries on from there when it drops out. ``None``:
            odometry alone. Closed in :meth:`close`.
        limits: Speed, acceleration and turn-rate limits.
        dt: Control period [s].
        command_timeout_s: Stop when no ``step`` arrives for this long [s]; also the
            longest wait for the driver process's answer to a request, after which the
            driver is ended and the base stopped from this process.
        feedback_timeout_s: Declare the link lost after this long without feedback [s].
        initial_pose: ``(x, y, theta)`` where odometry starts on :meth:`reset`, in the
            tracker's world frame.
        send_rate_hz: Rate at which the current command is resent [Hz].
        connect_timeout_s: How long to wait for the first feedback [s] (the driver
            process's start-up comes on top).
        obstacles: Known static walls as segments ``(M, 2, 2)`` in the world frame (from a
            map of the room), reported in every observation; none by default.

    Raises:
        MissingExtraError: If pyserial is not installed.
        RobotLinkError: If the port cannot be opened or the base sends no feedback.
        RobotError: If the driver process cannot be started.
        ConfigError: If an argument is out of range.
    """

    def __init__(
        self,
        port: str,
        *,
        humans: HumanSource | None = None,
        localization: PoseSource | None = None,
        limits: UnicycleLimits = KOBUKI_LIMITS,
        dt: float = 0.1,
        command_timeout_s: float = 0.6,
        feedback_timeout_s: float = 0.2,
        initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        send_rate_hz: float = 50.0,
        connect_timeout_s: float = 2.0,
        obstacles: ArrayLike | None = None,
    ) -> None:
        checks = {
            "dt": dt,
            "command_timeout_s": command_timeout_s,
            "feedback_timeout_s": feedback_timeout_s,
            "send_rate_hz": send_rate_hz,
            "connect_timeout_s": connect_timeout_s,
        }
        for name, value in checks.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"TurtlebotRobot {name} must be a positive number, got {value!r}")
        if len(initial_pose) != 3 or not all(math.isfinite(c) for c in initial_pose):
            raise ConfigError(f"initial_pose must be three finite numbers, got {initial_pose!r}")
        try:
            import serial  # noqa: F401  (the driver process imports it; fail early here)
        except ImportError as exc:
            raise MissingExtraError(
                'TurtlebotRobot needs pyserial: pip install "heyrobot[serial]"'
            ) from exc

        self._dt = float(dt)
        self._limits = limits
        self._connect_timeout = float(connect_timeout_s)
        # The driver normally answers in well under a millisecond. One that does not answer
        # within the command timeout is ended and the base stopped from this process (see
        # DriverProcess.call), so a frozen driver leaves the base driving no longer than its
        # own command timeout would.
        self._call_timeout = float(command_timeout_s)
        walls = np.zeros((0, 2, 2)) if obstacles is None else np.asarray(obstacles, dtype=float)
        if walls.size == 0:
            walls = walls.reshape((0, 2, 2))
        if walls.ndim != 3 or walls.shape[1:] != (2, 2) or not np.all(np.isfinite(walls)):
            raise ConfigError(f"obstacles must be finite segments (M, 2, 2), got {walls.shape}")
        self._obstacles = walls
        x0, y0, theta0 = (float(c) for c in initial_pose)
        self._humans: HumanSource = humans if humans is not None else StaticHumanSource()
        self._localization = localization
        self._port = port
        self._status: dict[str, Any] = {}
        self._t0 = time.monotonic()
        self._last_obs = self._t0
        settings = DriverSettings(
            port=str(port),
            dt=self._dt,
            v_min=limits.v_min,
            v_max=limits.v_max,
            a_min=limits.a_min,
            a_max=limits.a_max,
            omega_max=limits.omega_max,
            command_timeout_s=float(command_timeout_s),
            feedback_timeout_s=float(feedback_timeout_s),
            send_period_s=1.0 / send_rate_hz,
            connect_timeout_s=self._connect_timeout,
            initial_pose=(x0, y0, theta0),
        )
        try:
            self._driver: DriverLink = (
                LocalDriver(settings)
                if _DRIVER_IN_PROCESS
                else DriverProcess(
                    settings, start_timeout=self._connect_timeout + _START_ALLOWANCE_S
                )
            )
        except Exception as exc:
            self._closed = True
            self._close_sources()
            if isinstance(exc, HeyRobotError):
                raise
            raise RobotError(f"cannot start the Kobuki driver: {exc!r}") from exc

    # --- RobotInterface --------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self._dt

    @property
    def self_paced(self) -> bool:
        """Always ``True``: :meth:`step` waits for the control period itself.

        A control loop must not sleep on top of it: that would make every command act on an
        observation one period old.
        """
        return True

    @property
    def limits(self) -> UnicycleLimits:
        """Speed, acceleration and turn-rate limits applied to commands."""
        return self._limits

    @property
    def metadata(self) -> RobotMetadata:
        """Wall clock, self-paced, the configured limits, no camera, no task of its own."""
        return RobotMetadata(clock="wall", self_paced=True, limits=self._limits, camera=False)

    @property
    def checksum_errors(self) -> int:
        """Feedback packets rejected so far for a bad checksum (line noise)."""
        self._refresh_status()
        return int(self._status.get("checksum_errors", 0))

    @property
    def commanded_velocity(self) -> tuple[float, float]:
        """The velocity ``(v, omega)`` currently being sent to the base.

        Raises:
            RobotLinkError: If the driver process is gone.
        """
        if not self._closed:
            self._call("status")
        return float(self._status.get("v_cmd", 0.0)), float(self._status.get("omega_cmd", 0.0))

    @property
    def hardware_version(self) -> HardwareVersion | None:
        """The base's hardware version, once reported."""
        raw = self._version("hardware_version")
        return None if raw is None else HardwareVersion(major=raw[0], minor=raw[1], patch=raw[2])

    @property
    def firmware_version(self) -> FirmwareVersion | None:
        """The base's firmware version, once reported."""
        raw = self._version("firmware_version")
        return None if raw is None else FirmwareVersion(major=raw[0], minor=raw[1], patch=raw[2])

    @property
    def unique_device_id(self) -> UniqueDeviceId | None:
        """The base's unique device id, once reported."""
        raw = self._version("unique_device_id")
        return None if raw is None else UniqueDeviceId(udid0=raw[0], udid1=raw[1], udid2=raw[2])

    @property
    def driver_pid(self) -> int | None:
        """Process id of the driver process, or ``None`` when the driver runs in-process."""
        return self._driver.pid if isinstance(self._driver, DriverProcess) else None

    def reset(self, *, seed: int | None = None) -> Observation:
        """Stop, restart odometry at ``initial_pose`` and return the first observation.

        ``seed`` is accepted for interface compatibility and ignored (the world is real).

        Raises:
            RobotLinkError: If no fresh feedback arrives within ``connect_timeout_s``.
            RobotError: If the robot is closed, or anything else fails.
        """
        del seed
        with _backend_errors("reset"):
            self._check_open()
            # Stop first, with the short timeout: the reset itself may wait for feedback.
            self._call("halt")
            self._call("reset", timeout=self._connect_timeout + _RESET_ALLOWANCE_S)
            self._t0 = self._last_obs = time.monotonic()
            return self._observation(timed_out=False)

    def step(self, command: Command) -> Observation:
        """Apply ``command`` now, wait until ``dt`` has elapsed, return the observation.

        Raises:
            RobotLinkError: If the feedback stream stopped (the base has been sent a stop).
            RobotError: If the robot is closed, the command is not finite, or anything else
                fails.
        """
        with _backend_errors("step"):
            self._check_open()
            a, omega = float(command.a), float(command.omega)
            if not (math.isfinite(a) and math.isfinite(omega)):
                self._call("halt")
                raise RobotError(f"command must be finite, got a={a!r}, omega={omega!r}; stopped")
            answer = self._call("command", a=a, omega=omega)
            self._raise_if_link_lost()
            timed_out = bool(answer.get("timed_out"))
            self._wait_for_tick()
            return self._observation(timed_out=timed_out)

    def capture_image(self) -> NDArray[np.uint8]:
        """A black placeholder image of shape :data:`IMAGE_SHAPE` ``(240, 320, 3)``.

        The Kobuki base has no camera; mount one and feed its frames to the camera
        assistant yourself.
        """
        with _backend_errors("capture_image"):
            return np.zeros(IMAGE_SHAPE, dtype=np.uint8)

    def close(self) -> None:
        """Stop the base and the driver process, release the port and the sources.

        Safe to call twice. Every step is attempted even if an earlier one fails.

        Raises:
            RobotError: If releasing something failed (the base was still sent a stop).
        """
        super().close()

    def _release(self) -> None:
        errors: list[Exception] = []
        try:
            self._driver.close()
        except Exception as exc:
            errors.append(exc)
        errors += self._close_sources()
        self._status.update(v_cmd=0.0, omega_cmd=0.0)
        if errors:
            first = errors[0]
            if isinstance(first, HeyRobotError):
                raise first
            raise RobotError(f"closing the TurtlebotRobot failed: {first!r}") from first

    # --- internals ---------------------------------------------------------------------------
    def _call(self, op: str, *, timeout: float | None = None, **args: Any) -> dict[str, Any]:
        wait = self._call_timeout if timeout is None else timeout
        answer = self._driver.call(op, timeout=wait, **args)
        status = answer.get("status")
        if isinstance(status, dict):
            self._status = status
        return answer

    def _refresh_status(self) -> None:
        if not self._closed:
            with contextlib.suppress(HeyRobotError):
                self._call("status")

    def _version(self, name: str) -> list[int] | None:
        if self._status.get(name) is None:
            self._refresh_status()
        raw = self._status.get(name)
        return [int(v) for v in raw] if isinstance(raw, list) and len(raw) == 3 else None

    def _close_sources(self) -> list[Exception]:
        errors: list[Exception] = []
        humans: object = self._humans
        sources: list[HumanSource | PoseSource] = [self._humans]
        if self._localization is not None and self._localization is not humans:
            sources.append(self._localization)
        for source in sources:
            try:
                source.close()
            except Exception as exc:
                errors.append(exc)
        return errors

    def _check_open(self) -> None:
        if self._closed:
            raise RobotError("this TurtlebotRobot is closed; create a new one")

    def _raise_if_link_lost(self) -> None:
        reason = self._status.get("link_lost")
        if reason is not None:
            raise RobotLinkError(
                f"lost the link to the Kobuki base on {self._port!r}: {reason}; "
                "the base was sent a stop; call reset() once the link is back"
            )

    def _observation(self, *, timed_out: bool) -> Observation:
        faults: list[str] = []
        pose = self._external_pose(faults)
        answer = self._call("observe", pose=pose)
        self._raise_if_link_lost()
        x, y, theta, v, omega = (float(c) for c in answer["odometry"])
        hazard = self._status.get("hazard")
        stopped: StopReason | None = hazard if hazard in _HAZARDS else None
        if stopped is None and timed_out:
            stopped = "command_timeout"
        humans = self._tracked_humans(faults)
        return Observation(
            time=time.monotonic() - self._t0,
            robot=RobotState(x=x, y=y, theta=theta, v=v, omega=omega),
            humans=humans,
            obstacles=self._obstacles,
            stopped=stopped,
            faults=tuple(dict.fromkeys(faults)),  # one line per fault, in order
        )

    def _external_pose(self, faults: list[str]) -> list[float] | None:
        source = self._localization
        if source is None:
            return None
        fault = source_fault(source)
        if fault is not None:
            faults.append(fault)
        try:
            pose = source.pose()
            if pose is None:
                return None
            x, y, theta = (float(c) for c in pose)
        except Exception as exc:
            faults.append(_one_line(f"localization failed: {type(exc).__name__}: {exc}"))
            return None
        if not all(math.isfinite(c) for c in (x, y, theta)):
            faults.append("localization gave a non-finite pose; odometry used instead")
            return None
        return [x, y, theta]

    def _tracked_humans(self, faults: list[str]) -> tuple[HumanState, ...]:
        fault = source_fault(self._humans)
        if fault is not None:
            faults.append(fault)
        try:
            raw = tuple(self._humans.humans())
        except Exception as exc:
            faults.append(_one_line(f"people tracking failed: {type(exc).__name__}: {exc}"))
            return ()
        valid = tuple(h for h in raw if _valid_human(h))
        if len(valid) < len(raw):
            faults.append(
                f"people tracking gave {len(raw) - len(valid)} invalid person(s) "
                "(not a HumanState, non-finite, or a radius that is not positive); dropped"
            )
        return valid

    def _wait_for_tick(self) -> None:
        deadline = self._last_obs + self._dt
        now = time.monotonic()
        if deadline > now:
            time.sleep(deadline - now)
        now = time.monotonic()
        self._last_obs = deadline if now - deadline < self._dt else now


_HAZARDS = ("bumper", "cliff", "wheel_drop")
_MAX_FAULT_CHARS = 200


def _one_line(text: str) -> str:
    line = " ".join(text.split())
    return line if len(line) <= _MAX_FAULT_CHARS else line[: _MAX_FAULT_CHARS - 3] + "..."


def _valid_human(human: object) -> bool:
    if not isinstance(human, HumanState):
        return False
    values = (human.x, human.y, human.vx, human.vy, human.radius)
    try:
        return all(math.isfinite(float(v)) for v in values) and float(human.radius) > 0.0
    except (TypeError, ValueError):
        return False


@contextlib.contextmanager
def _backend_errors(call: str) -> Iterator[None]:
    """Let HeyRobotError through; wrap anything else in RobotError, cause chained."""
    try:
        yield
    except HeyRobotError:
        raise
    except Exception as exc:
        raise RobotError(f"TurtlebotRobot.{call}() failed: {type(exc).__name__}: {exc}") from exc


@contextlib.contextmanager
def emulated_turtlebot(
    *,
    humans: HumanSource | Sequence[HumanState] | None = None,
    emulator: KobukiEmulator | None = None,
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    dt: float = 0.1,
    limits: UnicycleLimits = KOBUKI_LIMITS,
    command_timeout_s: float = 0.6,
    feedback_timeout_s: float = 0.2,
    obstacles: ArrayLike | None = None,
) -> Iterator[TurtlebotRobot]:
    """A :class:`TurtlebotRobot` connected to a running :class:`KobukiEmulator`.

    For demos and tests without hardware (``heyrobot demo --robot kobuki-emulator``). Both
    are closed on exit.

    Args:
        humans: A human source, or people that walk in straight lines at their velocity
            (wrapped in a :class:`~heyrobot.robots.tracking.ScriptedHumanSource`), or
            ``None`` for nobody.
        emulator: An emulator to use (not yet started), e.g. to inject faults; by default
            one starting at ``initial_pose``.
        initial_pose: Start pose ``(x, y, theta)`` of the emulated base and of odometry.
        dt: Control period [s].
        limits: Speed, acceleration and turn-rate limits.
        command_timeout_s: See :class:`TurtlebotRobot`.
        feedback_timeout_s: See :class:`TurtlebotRobot`.
        obstacles: Static walls ``(M, 2, 2)`` reported in the observations (the emulated
            base itself drives through them).
    """
    if humans is None or isinstance(humans, HumanSource):
        source = humans
    else:
        source = ScriptedHumanSource(tuple(humans))
    if emulator is None:
        x, y, theta = initial_pose
        emulator = KobukiEmulator(x=x, y=y, theta=theta)
    with emulator:
        robot = TurtlebotRobot(
            emulator.port,
            humans=source,
            limits=limits,
            dt=dt,
            command_timeout_s=command_timeout_s,
            feedback_timeout_s=feedback_timeout_s,
            initial_pose=initial_pose,
            obstacles=obstacles,
        )
        with robot:
            yield robot
