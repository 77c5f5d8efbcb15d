"""The Kobuki serial driver itself: settings, the reader and writer threads, the hazard stop.

It runs in the driver process (see :mod:`heyrobot.robots.turtlebot._driver`) or, where no
child process can be started, in threads of the calling process.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

from heyrobot.errors import (
    ConfigError,
    HeyRobotError,
    MissingExtraError,
    RobotError,
    RobotLinkError,
)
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

__all__ = ["DriverSettings", "KobukiDriver"]

_LOGGER_NAME = "heyrobot.robots.turtlebot._driver"
"""The one logger of the whole driver, whichever module logs (see docs/turtlebot.md)."""
_log = logging.getLogger(_LOGGER_NAME)

_ZERO = encode_velocity(0.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class DriverSettings:
    """Everything the driver needs; sent to the child process as JSON."""

    port: str
    """Serial device of the base."""
    dt: float
    """Control period [s] over which a step's acceleration is integrated."""
    v_min: float
    """Lowest commanded forward speed [m/s]."""
    v_max: float
    """Highest commanded forward speed [m/s]."""
    a_min: float
    """Strongest deceleration [m/s^2]."""
    a_max: float
    """Strongest acceleration [m/s^2]."""
    omega_max: float
    """Largest angular speed magnitude [rad/s]."""
    command_timeout_s: float
    """Stop when no command arrives for this long while moving [s]."""
    feedback_timeout_s: float
    """Declare the link lost after this long without valid feedback [s]."""
    send_period_s: float
    """Period at which the current command is resent [s]."""
    connect_timeout_s: float
    """How long to wait for feedback on connect and reset [s]."""
    initial_pose: tuple[float, float, float]
    """Where odometry starts."""

    def to_json(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: object) -> DriverSettings:
        """Rebuild settings sent by :meth:`to_json`.

        Raises:
            ConfigError: If a field is missing or has the wrong type.
        """
        if not isinstance(data, dict):
            raise ConfigError("driver settings must be an object")
        try:
            pose = data["initial_pose"]
            x, y, theta = (float(c) for c in pose)
            values = {
                f.name: float(data[f.name])
                for f in dataclasses.fields(cls)
                if f.name not in ("port", "initial_pose")
            }
            return cls(port=str(data["port"]), initial_pose=(x, y, theta), **values)
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"invalid driver settings: {exc}") from exc


def _version_list(
    version: HardwareVersion | FirmwareVersion | None,
) -> list[int] | None:
    return None if version is None else [version.major, version.minor, version.patch]


class KobukiDriver:
    """The serial side of the base: one reader thread, one writer thread, the odometry.

    The reader decodes feedback, integrates odometry and, the moment a bumper, cliff or
    wheel-drop sensor fires, zeroes the command and writes a stop. The writer resends
    the current command every ``send_period_s``, zeroes it after ``command_timeout_s``
    without a command while moving, and declares the link lost after
    ``feedback_timeout_s`` without valid feedback. :meth:`serve` answers one request.

    Args:
        settings: Port, limits and timeouts.

    Raises:
        MissingExtraError: If pyserial is not installed.
        RobotLinkError: If the port cannot be opened.
    """

    def __init__(self, settings: DriverSettings) -> None:
        try:
            import serial
        except ImportError as exc:
            raise MissingExtraError(
                'TurtlebotRobot needs pyserial: pip install "heyrobot[serial]"'
            ) from exc
        self._settings = settings
        self._lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._feedback = threading.Condition(self._lock)
        self._odometry = Odometry()
        self._odometry.reset(*settings.initial_pose)
        self._finder = PacketFinder()
        self._v_cmd = 0.0
        self._omega_cmd = 0.0
        self._last_command = time.monotonic()
        self._last_feedback = -math.inf
        self._feedback_count = 0
        self._hazard: str | None = None
        self._timed_out = False
        self._link_lost: str | None = None
        self._closed = False
        self._stop = threading.Event()
        self._hardware: HardwareVersion | None = None
        self._firmware: FirmwareVersion | None = None
        self._udid: UniqueDeviceId | None = None
        port = settings.port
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
            raise RobotLinkError(
                f"cannot open the Kobuki serial port {port!r}: {exc}; check the cable, the "
                "udev rule and that your user may access the device (see docs/turtlebot.md)"
            ) from exc
        self._serial_errors: tuple[type[BaseException], ...] = (serial.SerialException, OSError)
        self._reader = threading.Thread(target=self._read_loop, name="kobuki-reader", daemon=True)
        self._writer = threading.Thread(target=self._write_loop, name="kobuki-writer", daemon=True)

    # --- lifecycle -------------------------------------------------------------------------
    def connect(self) -> None:
        """Start reading, wait for the first feedback, request the versions, start writing.

        Raises:
            RobotLinkError: If no feedback arrives within ``connect_timeout_s`` (the port is
                closed again).
        """
        self._reader.start()
        if not self._wait_for_feedback(0, self._settings.connect_timeout_s):
            self.close()
            raise RobotLinkError(
                f"no feedback from the Kobuki base on {self._settings.port!r} within "
                f"{self._settings.connect_timeout_s} s; is the base switched on and is this "
                "its port?"
            )
        extra = (
            ExtraRequest.HARDWARE_VERSION
            | ExtraRequest.FIRMWARE_VERSION
            | ExtraRequest.UNIQUE_DEVICE_ID
        )
        self._write(frame(encode_request_extra(extra)))
        self._writer.start()

    def close(self) -> None:
        """Send a zero velocity, stop the threads and release the port. Safe to call twice."""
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
        with contextlib.suppress(*self._serial_errors):
            self._serial.flush()
        if self._reader.is_alive():
            self._reader.join(timeout=1.0)
        with contextlib.suppress(*self._serial_errors):
            self._serial.close()

    # --- requests --------------------------------------------------------------------------
    def serve(self, request: dict[str, Any]) -> dict[str, Any]:
        """Answer one request (``{"op": ..., ...}``); never raises.

        The answer holds ``"ok"``, the request's ``"id"``, the driver status and, for a
        failed request, ``"error"`` (an error class name) and ``"message"``.
        """
        answer: dict[str, Any] = {"id": request.get("id")}
        try:
            answer.update(self._dispatch(request))
            answer["ok"] = True
        except HeyRobotError as exc:
            answer.update(ok=False, error=type(exc).__name__, message=str(exc))
        except Exception as exc:  # an answer, never a dead driver: the base must stay stoppable
            _log.exception("Kobuki driver failed on %r", request.get("op"))
            answer.update(ok=False, error="RobotError", message=f"driver error: {exc!r}")
        answer["status"] = self.status()
        return answer

    def status(self) -> dict[str, Any]:
        """Commanded velocity, hazard, link state, checksum errors and versions."""
        with self._lock:
            return {
                "v_cmd": self._v_cmd,
                "omega_cmd": self._omega_cmd,
                "hazard": self._hazard,
                "link_lost": self._link_lost,
                "checksum_errors": self._finder.checksum_errors,
                "hardware_version": _version_list(self._hardware),
                "firmware_version": _version_list(self._firmware),
                "unique_device_id": (
                    None
                    if self._udid is None
                    else [self._udid.udid0, self._udid.udid1, self._udid.udid2]
                ),
            }

    def _dispatch(self, request: dict[str, Any]) -> dict[str, Any]:
        op = request.get("op")
        if op == "command":
            return self._command(float(request["a"]), float(request["omega"]))
        if op == "observe":
            return self._observe(request.get("pose"))
        if op == "halt":
            self._halt()
            return {}
        if op == "reset":
            return self._reset()
        if op == "status":
            return {}
        if op == "close":
            self.close()
            return {}
        raise RobotError(f"unknown driver request {op!r}")

    def _command(self, a: float, omega: float) -> dict[str, Any]:
        if not (math.isfinite(a) and math.isfinite(omega)):
            self._halt()
            raise RobotError(f"command must be finite, got a={a!r}, omega={omega!r}; stopped")
        s = self._settings
        with self._lock:
            if self._link_lost is not None:
                return {"timed_out": False}
            timed_out, self._timed_out = self._timed_out, False
            if self._hazard is not None:
                v_new, omega_new = 0.0, 0.0
            else:
                a = min(max(a, s.a_min), s.a_max)
                v_new = min(max(self._v_cmd + a * s.dt, s.v_min), s.v_max)
                omega_new = min(max(omega, -s.omega_max), s.omega_max)
            self._v_cmd, self._omega_cmd = v_new, omega_new
            self._last_command = time.monotonic()
        self._write(encode_velocity(v_new, omega_new))
        return {"timed_out": timed_out}

    def _observe(self, pose: Any) -> dict[str, Any]:
        with self._lock:
            odo = self._odometry
            if pose is not None:
                x, y, theta = (float(c) for c in pose)
                if all(math.isfinite(c) for c in (x, y, theta)):
                    odo.set_pose(x, y, theta)
            return {"odometry": [odo.x, odo.y, odo.theta, odo.v, odo.omega]}

    def _reset(self) -> dict[str, Any]:
        with self._lock:
            self._v_cmd = self._omega_cmd = 0.0
            self._timed_out = False
            count = self._feedback_count
        self._write(_ZERO)
        if not self._wait_for_feedback(count, self._settings.connect_timeout_s):
            raise RobotLinkError(
                f"no feedback from the Kobuki base on {self._settings.port!r} within "
                f"{self._settings.connect_timeout_s} s"
            )
        with self._lock:
            self._link_lost = None
            self._odometry.reset(*self._settings.initial_pose)
            self._last_command = time.monotonic()
        return {}

    def _halt(self) -> None:
        with self._lock:
            self._v_cmd = self._omega_cmd = 0.0
        self._write(_ZERO)

    # --- the threads -----------------------------------------------------------------------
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
        period = self._settings.send_period_s
        next_send = time.monotonic()
        while not self._stop.is_set():
            try:
                self._write(encode_velocity(*self._watchdog()))
            except Exception:  # the writer must never die: it is what stops the base
                _log.exception("the Kobuki writer failed; sending a stop")
                with self._lock:
                    self._v_cmd = self._omega_cmd = 0.0
                with contextlib.suppress(Exception):
                    self._write(_ZERO)
            next_send += period
            delay = next_send - time.monotonic()
            if delay < -period:
                next_send = time.monotonic()
            self._stop.wait(max(0.0, delay))

    def _watchdog(self) -> tuple[float, float]:
        s = self._settings
        now = time.monotonic()
        with self._lock:
            silent = now - self._last_feedback
            if silent > s.feedback_timeout_s and self._link_lost is None:
                self._link_lost = f"no feedback for {silent:.2f} s (limit {s.feedback_timeout_s} s)"
                _log.error("Kobuki link lost: %s", self._link_lost)
            moving = self._v_cmd != 0.0 or self._omega_cmd != 0.0
            if moving and now - self._last_command > s.command_timeout_s:
                _log.warning("no command for %.2f s: stopping the base", now - self._last_command)
                self._timed_out = True
            if self._timed_out or self._link_lost is not None or self._hazard is not None:
                self._v_cmd = self._omega_cmd = 0.0
            return self._v_cmd, self._omega_cmd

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
                    try:
                        self._handle_payload(payload)
                    except Exception:  # one odd packet must not end the feedback stream
                        _log.exception("skipping a Kobuki feedback packet that failed to decode")

    def _handle_payload(self, payload: bytes) -> None:
        basic: BasicSensorData | None = None
        inertia: InertialSensorData | None = None
        for item in decode_feedback(payload):
            if isinstance(item, BasicSensorData):
                basic = item
            elif isinstance(item, InertialSensorData):
                inertia = item
            elif isinstance(item, HardwareVersion):
                self._hardware = item
            elif isinstance(item, FirmwareVersion):
                self._firmware = item
            elif isinstance(item, UniqueDeviceId):
                self._udid = item
        if basic is None:
            return
        hazard: str | None = None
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
            self._write(_ZERO)
            _log.warning("Kobuki %s sensor fired: stopping the base", hazard)
