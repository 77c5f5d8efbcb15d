"""TurtlebotRobot: a Turtlebot 2 (Kobuki base) over a serial port, behind RobotInterface."""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Iterator, Sequence
from types import TracebackType
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError, MissingExtraError, RobotError, RobotLinkError
from heyrobot.robots._types import Command, HumanState, Observation, RobotState, TaskContext
from heyrobot.robots.tracking import (
    HumanSource,
    PoseSource,
    ScriptedHumanSource,
    StaticHumanSource,
)
from heyrobot.robots.turtlebot._emulator import KobukiEmulator
from heyrobot.robots.turtlebot._odometry import Odometry
from heyrobot.robots.turtlebot._protocol import (
    BAUDRATE,
    BasicSensorData,
    ExtraRequest,
    FirmwareVersion,
    HardwareVersion,
    InertialSensorData,
    PacketFinder,
    UniqueDeviceId,
    decode_feedback,
    encode_request_extra,
    encode_velocity,
    frame,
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

_ZERO = encode_velocity(0.0, 0.0)


class TurtlebotRobot:
    """A Turtlebot 2 driven over its Kobuki base's serial port (``RobotInterface``).

    A background thread resends the current velocity command at 50 Hz and another reads the
    feedback stream (odometry from the wheel encoders, heading from the gyro). ``step``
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
    later one until :meth:`reset` finds the link alive again.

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
        command_timeout_s: Stop when no ``step`` arrives for this long [s].
        feedback_timeout_s: Declare the link lost after this long without feedback [s].
        task: Reference path and/or goal reported in every observation.
        initial_pose: ``(x, y, theta)`` where odometry starts on :meth:`reset`, in the
            tracker's world frame.
        send_rate_hz: Rate at which the current command is resent [Hz].
        connect_timeout_s: How long to wait for the first feedback [s].
        obstacles: Known static walls as segments ``(M, 2, 2)`` in the world frame (from a
            map of the room), reported in every observation; none by default.

    Raises:
        MissingExtraError: If pyserial is not installed.
        RobotLinkError: If the port cannot be opened or the base sends no feedback.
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
        task: TaskContext | None = None,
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
            import serial
        except ImportError as exc:
            raise MissingExtraError(
                'TurtlebotRobot needs pyserial: pip install "heyrobot[serial]"'
            ) from exc

        self._dt = float(dt)
        self._limits = limits
        self._command_timeout = float(command_timeout_s)
        self._feedback_timeout = float(feedback_timeout_s)
        self._send_period = 1.0 / send_rate_hz
        self._connect_timeout = float(connect_timeout_s)
        self._task = task if task is not None else TaskContext()
        walls = np.zeros((0, 2, 2)) if obstacles is None else np.asarray(obstacles, dtype=float)
        if walls.size == 0:
            walls = walls.reshape((0, 2, 2))
        if walls.ndim != 3 or walls.shape[1:] != (2, 2) or not np.all(np.isfinite(walls)):
            raise ConfigError(f"obstacles must be finite segments (M, 2, 2), got {walls.shape}")
        self._obstacles = walls
        x0, y0, theta0 = initial_pose
        self._initial_pose = (float(x0), float(y0), float(theta0))
        self._humans: HumanSource = humans if humans is not None else StaticHumanSource()
        self._localization = localization
        self._port = port

        self._lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._feedback = threading.Condition(self._lock)
        self._odometry = Odometry()
        self._odometry.reset(*self._initial_pose)
        self._finder = PacketFinder()
        self._v_cmd = 0.0
        self._omega_cmd = 0.0
        self._last_command = time.monotonic()
        self._last_feedback = -math.inf
        self._feedback_count = 0
        self._hazard: StopReason | None = None
        self._timed_out = False
        self._link_lost: str | None = None
        self._t0 = time.monotonic()
        self._last_obs = self._t0
        self._closed = False
        self._stop = threading.Event()
        self.hardware_version: HardwareVersion | None = None
        """The base's hardware version, once reported."""
        self.firmware_version: FirmwareVersion | None = None
        """The base's firmware version, once reported."""
        self.unique_device_id: UniqueDeviceId | None = None
        """The base's unique device id, once reported."""

        try:
            self._serial: Any = serial.Serial(
                port,
                baudrate=BAUDRATE,
                bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE,
                stopbits=serial.STOPBITS_ONE,
                timeout=0.01,
                write_timeout=0.1,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            self._humans.close()
            if localization is not None:
                localization.close()
            raise RobotLinkError(
                f"cannot open the Kobuki serial port {port!r}: {exc}; check the cable, the "
                "udev rule and that your user may access the device (see docs/turtlebot.md)"
            ) from exc
        self._serial_errors: tuple[type[BaseException], ...] = (serial.SerialException, OSError)
        self._reader = threading.Thread(target=self._read_loop, name="kobuki-reader", daemon=True)
        self._writer = threading.Thread(target=self._write_loop, name="kobuki-writer", daemon=True)
        self._reader.start()
        if not self._wait_for_feedback(0, self._connect_timeout):
            self.close()
            raise RobotLinkError(
                f"no feedback from the Kobuki base on {port!r} within {connect_timeout_s} s; "
                "is the base switched on and is this its port?"
            )
        self._write(
            frame(
                encode_request_extra(
                    ExtraRequest.HARDWARE_VERSION
                    | ExtraRequest.FIRMWARE_VERSION
                    | ExtraRequest.UNIQUE_DEVICE_ID
                )
            )
        )
        self._writer.start()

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
    def checksum_errors(self) -> int:
        """Feedback packets rejected so far for a bad checksum (line noise)."""
        return self._finder.checksum_errors

    @property
    def commanded_velocity(self) -> tuple[float, float]:
        """The velocity ``(v, omega)`` currently being sent to the base."""
        with self._lock:
            return self._v_cmd, self._omega_cmd

    def reset(self, *, seed: int | None = None) -> Observation:
        """Stop, restart odometry at ``initial_pose`` and return the first observation.

        ``seed`` is accepted for interface compatibility and ignored (the world is real).

        Raises:
            RobotLinkError: If no fresh feedback arrives within ``connect_timeout_s``.
        """
        del seed
        self._check_open()
        with self._lock:
            self._v_cmd = self._omega_cmd = 0.0
            self._timed_out = False
            count = self._feedback_count
        self._write(_ZERO)
        if not self._wait_for_feedback(count, self._connect_timeout):
            raise RobotLinkError(
                f"no feedback from the Kobuki base on {self._port!r} within "
                f"{self._connect_timeout} s"
            )
        with self._lock:
            self._link_lost = None
            self._odometry.reset(*self._initial_pose)
            self._last_command = time.monotonic()
            self._t0 = self._last_obs = time.monotonic()
            return self._observation(stopped=self._hazard)

    def step(self, command: Command) -> Observation:
        """Apply ``command`` now, wait until ``dt`` has elapsed, return the observation.

        Raises:
            RobotLinkError: If the feedback stream stopped (the base has been sent a stop).
            RobotError: If the robot is closed or the command is not finite.
        """
        self._check_open()
        a, omega = float(command.a), float(command.omega)
        if not (math.isfinite(a) and math.isfinite(omega)):
            self._halt()
            raise RobotError(f"command must be finite, got a={a!r}, omega={omega!r}; stopped")
        lim = self._limits
        with self._lock:
            self._raise_if_link_lost()
            timed_out, self._timed_out = self._timed_out, False
            if self._hazard is not None:
                v_new, omega_new = 0.0, 0.0
            else:
                a = min(max(a, lim.a_min), lim.a_max)
                v_new = min(max(self._v_cmd + a * self._dt, lim.v_min), lim.v_max)
                omega_new = min(max(omega, -lim.omega_max), lim.omega_max)
            self._v_cmd, self._omega_cmd = v_new, omega_new
            self._last_command = time.monotonic()
        self._write(encode_velocity(v_new, omega_new))
        self._wait_for_tick()
        with self._lock:
            self._raise_if_link_lost()
            stopped: StopReason | None = self._hazard
            if stopped is None and timed_out:
                stopped = "command_timeout"
            return self._observation(stopped=stopped)

    def capture_image(self) -> NDArray[np.uint8]:
        """A black placeholder image of shape :data:`IMAGE_SHAPE` ``(240, 320, 3)``.

        The Kobuki base has no camera; mount one and feed its frames to the camera
        assistant yourself.
        """
        return np.zeros(IMAGE_SHAPE, dtype=np.uint8)

    def close(self) -> None:
        """Send a zero velocity, stop the threads, release the port and the human source.

        Safe to call twice.
        """
        if self._closed:
            return
        self._closed = True
        with self._lock:
            self._v_cmd = self._omega_cmd = 0.0
        self._stop.set()
        if self._writer.is_alive():
            self._writer.join(timeout=1.0)
        for _ in range(3):
            self._write(_ZERO)
        try:
            self._serial.flush()
        except self._serial_errors:
            pass
        if self._reader.is_alive():
            self._reader.join(timeout=1.0)
        try:
            self._serial.close()
        except self._serial_errors:
            pass
        self._humans.close()
        if self._localization is not None:
            self._localization.close()

    def __enter__(self) -> TurtlebotRobot:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # --- internals ---------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RobotError("this TurtlebotRobot is closed; create a new one")

    def _raise_if_link_lost(self) -> None:
        if self._link_lost is not None:
            raise RobotLinkError(
                f"lost the link to the Kobuki base on {self._port!r}: {self._link_lost}; "
                "the base was sent a stop; call reset() once the link is back"
            )

    def _halt(self) -> None:
        with self._lock:
            self._v_cmd = self._omega_cmd = 0.0
        self._write(_ZERO)

    def _observation(self, *, stopped: StopReason | None) -> Observation:
        odo = self._odometry
        if self._localization is not None:
            pose = self._localization.pose()
            if pose is not None:
                odo.set_pose(*pose)
        humans: tuple[HumanState, ...] = self._humans.humans()
        return Observation(
            time=time.monotonic() - self._t0,
            robot=RobotState(x=odo.x, y=odo.y, theta=odo.theta, v=odo.v, omega=odo.omega),
            humans=humans,
            obstacles=self._obstacles,
            task=self._task,
            stopped=stopped,
        )

    def _wait_for_tick(self) -> None:
        deadline = self._last_obs + self._dt
        now = time.monotonic()
        if deadline > now:
            time.sleep(deadline - now)
        now = time.monotonic()
        self._last_obs = deadline if now - deadline < self._dt else now

    def _wait_for_feedback(self, count: int, timeout: float) -> bool:
        end = time.monotonic() + timeout
        with self._feedback:
            while self._feedback_count <= count:
                remaining = end - time.monotonic()
                if remaining <= 0.0 or self._stop.is_set():
                    return False
                self._feedback.wait(remaining)
        return True

    def _write(self, packet: bytes) -> None:
        with self._write_lock:
            if not self._serial.is_open:
                return
            try:
                self._serial.write(packet)
            except self._serial_errors as exc:
                _log.warning("writing to the Kobuki base failed: %s", exc)
                with self._lock:
                    if self._link_lost is None:
                        self._link_lost = f"write failed ({exc})"

    def _write_loop(self) -> None:
        next_send = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            with self._lock:
                if now - self._last_feedback > self._feedback_timeout and self._link_lost is None:
                    self._link_lost = (
                        f"no feedback for {now - self._last_feedback:.2f} s "
                        f"(limit {self._feedback_timeout} s)"
                    )
                    _log.error("Kobuki link lost: %s", self._link_lost)
                moving = self._v_cmd != 0.0 or self._omega_cmd != 0.0
                if moving and now - self._last_command > self._command_timeout:
                    idle = now - self._last_command
                    _log.warning("no command for %.2f s: stopping the base", idle)
                    self._timed_out = True
                if self._timed_out or self._link_lost is not None or self._hazard is not None:
                    self._v_cmd = self._omega_cmd = 0.0
                v, omega = self._v_cmd, self._omega_cmd
            self._write(encode_velocity(v, omega))
            next_send += self._send_period
            delay = next_send - time.monotonic()
            if delay < -self._send_period:
                next_send = time.monotonic()
            self._stop.wait(max(0.0, delay))

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._serial.read(max(1, self._serial.in_waiting))
            except self._serial_errors as exc:
                with self._lock:
                    if self._link_lost is None:
                        self._link_lost = f"read failed ({exc})"
                if not self._stop.is_set():
                    _log.error("reading from the Kobuki base failed: %s", exc)
                return
            except TypeError:  # pyserial raises it when the port is closed under it
                return
            if data:
                for payload in self._finder.feed(data):
                    self._handle_payload(payload)

    def _handle_payload(self, payload: bytes) -> None:
        basic: BasicSensorData | None = None
        inertia: InertialSensorData | None = None
        for item in decode_feedback(payload):
            if isinstance(item, BasicSensorData):
                basic = item
            elif isinstance(item, InertialSensorData):
                inertia = item
            elif isinstance(item, HardwareVersion):
                self.hardware_version = item
            elif isinstance(item, FirmwareVersion):
                self.firmware_version = item
            elif isinstance(item, UniqueDeviceId):
                self.unique_device_id = item
        if basic is None:
            return
        hazard: StopReason | None = None
        if basic.bumper:
            hazard = "bumper"
        elif basic.cliff:
            hazard = "cliff"
        elif basic.wheel_drop:
            hazard = "wheel_drop"
        with self._feedback:
            self._odometry.update(basic, inertia)
            self._last_feedback = time.monotonic()
            self._feedback_count += 1
            new_hazard = hazard is not None and self._hazard is None
            if hazard is not None:
                self._v_cmd = self._omega_cmd = 0.0
            self._hazard = hazard
            self._feedback.notify_all()
        if new_hazard:
            _log.warning("Kobuki %s sensor fired: stopping the base", hazard)
            self._write(_ZERO)


@contextlib.contextmanager
def emulated_turtlebot(
    *,
    humans: HumanSource | Sequence[HumanState] | None = None,
    emulator: KobukiEmulator | None = None,
    task: TaskContext | None = None,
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
        task: Reference path and/or goal for the observations.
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
            task=task,
            initial_pose=initial_pose,
            obstacles=obstacles,
        )
        with robot:
            yield robot
