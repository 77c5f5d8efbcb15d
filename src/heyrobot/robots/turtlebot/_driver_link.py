"""How :class:`TurtlebotRobot` talks to a driver: in a child process, or in this one.

:class:`DriverProcess` starts the driver process (its entry point is
:func:`heyrobot.robots.turtlebot._driver.child_main`) and talks to it over a Unix socket pair,
one JSON object per line (:class:`_Channel`); :class:`LocalDriver` runs the driver in threads
of this process.
"""

from __future__ import annotations

import contextlib
import json
import logging
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Protocol

from heyrobot.errors import (
    ConfigError,
    HeyRobotError,
    MissingExtraError,
    RobotError,
    RobotLinkError,
)
from heyrobot.robots.turtlebot._protocol import BAUDRATE
from heyrobot.robots.turtlebot._serial_driver import (
    _LOGGER_NAME,
    _ZERO,
    DriverSettings,
    KobukiDriver,
)

__all__ = ["DriverLink", "DriverProcess", "LocalDriver", "emergency_stop"]

_log = logging.getLogger(_LOGGER_NAME)

_MAX_LINE = 1 << 20
"""Longest JSON line either side accepts [bytes]; a real message is a few hundred."""
_MAX_LOGS_PER_ANSWER = 50
"""Most driver log lines one answer carries to the control process."""
_CLOSE_TIMEOUT_S = 3.0
"""Longest wait for the driver to release the port and exit, once the base is stopped [s]."""
_KILL_GRACE_S = 0.05
"""How long a killed driver process may take to exit before the stop is sent anyway [s]."""
_REAP_TIMEOUT_S = 0.5
"""Longest further wait for a killed driver process to exit [s]."""
_CHILD_CODE = (
    "import sys\n"
    # Not the working directory first (``-c`` puts it there); this copy of heyrobot last,
    # so the child imports what the parent imported without shadowing anything else.
    "if sys.path and sys.path[0] in ('', '.'):\n"
    "    del sys.path[0]\n"
    "if sys.argv[2] not in sys.path:\n"
    "    sys.path.append(sys.argv[2])\n"
    "from heyrobot.robots.turtlebot._driver import child_main\n"
    "child_main(int(sys.argv[1]))\n"
)


# --------------------------------------------------------------------------------------
# Links: how TurtlebotRobot talks to a driver
# --------------------------------------------------------------------------------------
class DriverLink(Protocol):
    """A running driver, in a child process or in this one."""

    def call(self, op: str, *, timeout: float, **args: Any) -> dict[str, Any]:
        """Send one request and return the answer.

        Raises:
            RobotLinkError: If the driver is gone or did not answer within ``timeout``.
            RobotError: If the driver refused the request.
        """
        ...

    def close(self) -> None:
        """Stop the base and the driver. Safe to call twice."""
        ...


_ERRORS: dict[str, type[HeyRobotError]] = {
    "RobotLinkError": RobotLinkError,
    "ConfigError": ConfigError,
    "MissingExtraError": MissingExtraError,
}


def _raise_for(answer: dict[str, Any]) -> dict[str, Any]:
    if answer.get("ok"):
        return answer
    error = _ERRORS.get(str(answer.get("error")), RobotError)
    raise error(str(answer.get("message", "the Kobuki driver refused the request")))


class LocalDriver:
    """A :class:`KobukiDriver` in threads of this process (no isolation from the GIL).

    Args:
        settings: Port, limits and timeouts.

    Raises:
        MissingExtraError: If pyserial is not installed.
        RobotLinkError: If the port cannot be opened or the base sends no feedback.
    """

    def __init__(self, settings: DriverSettings) -> None:
        self._driver = KobukiDriver(settings)
        self._driver.connect()

    def call(self, op: str, *, timeout: float, **args: Any) -> dict[str, Any]:
        """Serve one request in this process (``timeout`` is not needed here)."""
        del timeout
        return _raise_for(self._driver.serve({"op": op, **args}))

    def close(self) -> None:
        """Stop the base and release the port."""
        self._driver.close()


class _Channel:
    """JSON lines over a stream socket, each line bounded by ``_MAX_LINE``."""

    def __init__(self, sock: socket.socket) -> None:
        self._sock = sock
        self._buffer = bytearray()

    def send(self, message: dict[str, Any]) -> None:
        self._sock.sendall(json.dumps(message, allow_nan=False).encode() + b"\n")

    def recv(self, timeout: float | None) -> dict[str, Any] | None:
        """The next message, or ``None`` at end of stream.

        Raises:
            TimeoutError: If no complete line arrives within ``timeout``.
            ValueError: If a line is too long or not a JSON object.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while b"\n" not in self._buffer:
            if len(self._buffer) > _MAX_LINE:
                raise ValueError(f"driver message longer than {_MAX_LINE} bytes")
            # Past the deadline, still take what has already arrived (timeout 0 polls): a
            # caller held up by another thread must not miss an answer sitting here.
            self._sock.settimeout(
                None if deadline is None else max(0.0, deadline - time.monotonic())
            )
            try:
                chunk = self._sock.recv(65536)
            except BlockingIOError as exc:
                raise TimeoutError("no answer in time") from exc
            if not chunk:
                return None
            self._buffer.extend(chunk)
        end = self._buffer.index(b"\n")
        line = bytes(self._buffer[:end])
        del self._buffer[: end + 1]
        if len(line) > _MAX_LINE:
            raise ValueError(f"driver message longer than {_MAX_LINE} bytes")
        message = json.loads(line)
        if not isinstance(message, dict):
            raise ValueError("driver message is not a JSON object")
        return message

    def close(self) -> None:
        self._sock.close()


def emergency_stop(port: str) -> None:
    """Best effort: open ``port`` from this process and send a few zero velocities.

    Used when the driver process died or stopped answering, so the base is not left
    executing its last command. Failures are logged, never raised.
    """
    try:
        import serial

        with serial.Serial(port, BAUDRATE, timeout=0.05, write_timeout=0.1) as line:
            for _ in range(3):
                line.write(_ZERO)
            line.flush()
    except Exception as exc:  # nothing better to do than report: we are already failing
        _log.error("could not send an emergency stop to the Kobuki base on %r: %s", port, exc)
    else:
        _log.warning("sent an emergency stop to the Kobuki base on %r", port)


def _package_root() -> str:
    # The directory holding the ``heyrobot`` package, so the child imports this very copy.
    return str(Path(__file__).resolve().parents[3])


class DriverProcess:
    """A :class:`KobukiDriver` in a child process of its own (see the module docstring).

    Args:
        settings: Port, limits and timeouts.
        start_timeout: How long to wait for the child to start, open the port and see the
            first feedback [s].

    Raises:
        RobotLinkError: If the port cannot be opened or the base sends no feedback.
        RobotError: If the child process cannot be started.
    """

    def __init__(self, settings: DriverSettings, *, start_timeout: float) -> None:
        self._port = settings.port
        self._lock = threading.Lock()
        self._next_id = 0
        self._dead: str | None = None
        self._closed = False
        self._stop_timeout = settings.command_timeout_s
        executable = sys.executable
        if not executable:
            raise RobotError("cannot start the Kobuki driver process: no Python executable")
        ours, theirs = socket.socketpair()
        try:
            self._proc = subprocess.Popen(
                [executable, "-c", _CHILD_CODE, str(theirs.fileno()), _package_root()],
                pass_fds=(theirs.fileno(),),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                start_new_session=True,
            )
        except (OSError, ValueError) as exc:
            ours.close()
            raise RobotError(f"cannot start the Kobuki driver process: {exc}") from exc
        finally:
            theirs.close()
        self._channel = _Channel(ours)
        try:
            self.call("open", timeout=start_timeout, settings=settings.to_json())
        except HeyRobotError:
            self._shutdown(stop_base=False)
            raise

    @property
    def pid(self) -> int:
        """Process id of the driver."""
        return self._proc.pid

    def call(self, op: str, *, timeout: float, **args: Any) -> dict[str, Any]:
        """Send one request to the child and return its answer.

        A child that does not answer within ``timeout`` is treated as wedged (frozen, or
        blocked in a write to the port): it is ended and the base is sent a stop from this
        process, so a caller's timeout is also the longest the base can go on executing a
        command that nobody watches any more.

        Raises:
            RobotLinkError: If the child is gone or did not answer within ``timeout`` (the
                base is then sent a stop from this process, and every later call raises).
            RobotError: If the child refused the request.
        """
        with self._lock:
            if self._dead is not None:
                raise RobotLinkError(self._dead)
            self._next_id += 1
            request_id = self._next_id
            deadline = time.monotonic() + timeout
            try:
                self._channel.send({"id": request_id, "op": op, **args})
                while True:
                    answer = self._channel.recv(max(0.0, deadline - time.monotonic()))
                    if answer is None:
                        raise OSError("the driver closed its end")
                    if answer.get("id") == request_id:
                        break
            except TimeoutError as exc:
                self._die(f"did not answer {op!r} within {timeout:g} s", wedged=True)
                raise RobotLinkError(str(self._dead)) from exc
            except (OSError, ValueError) as exc:
                self._die(f"{exc}", wedged=False)
                raise RobotLinkError(str(self._dead)) from exc
        _forward_logs(answer.get("logs"))
        return _raise_for(answer)

    def close(self) -> None:
        """Stop the base, ask the child to exit; end it and stop the base from here if not.

        The stop is asked for first with the driver's command timeout: a driver that does
        not answer it is ended and the base stopped from this process at once.
        """
        if self._closed:
            return
        if self._dead is None:
            try:
                self.call("halt", timeout=self._stop_timeout)
                self.call("close", timeout=_CLOSE_TIMEOUT_S)
            except HeyRobotError as exc:
                _log.warning("the Kobuki driver process did not close cleanly: %s", exc)
        self._shutdown(stop_base=self._dead is None)

    def _shutdown(self, *, stop_base: bool) -> None:
        self._closed = True
        self._channel.close()
        try:
            self._proc.wait(timeout=_CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._end(stop_base=stop_base)

    def _end(self, *, stop_base: bool) -> int | None:
        """SIGKILL the child, stop the base from here, reap the child; its exit code.

        The stop is sent once the child is gone, so it cannot resend its last command after
        it, but no later than ``_KILL_GRACE_S`` after the kill: a child stuck in the kernel
        (a write to a wedged USB adapter) dies only when that write returns, and then a
        second stop follows, in case the write was a command.
        """
        self._proc.kill()
        try:
            code: int | None = self._proc.wait(timeout=_KILL_GRACE_S)
        except subprocess.TimeoutExpired:
            code = None
        if stop_base:
            emergency_stop(self._port)
        if code is None:
            try:
                code = self._proc.wait(timeout=_REAP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                _log.error(
                    "the Kobuki driver process (pid %d) did not exit after SIGKILL",
                    self._proc.pid,
                )
            else:
                if stop_base:
                    emergency_stop(self._port)
        return code

    def _die(self, reason: str, *, wedged: bool) -> None:
        if wedged:
            self._end(stop_base=True)
            what = f"{reason}; it was ended"
        else:
            code = self._proc.poll()
            if code is None:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    code = self._proc.wait(timeout=0.5)
            if code is None:
                code = self._end(stop_base=True)
            else:
                emergency_stop(self._port)
            what = f"ended unexpectedly (exit code {code}: {reason})"
        self._dead = (
            f"the Kobuki driver process {what}; a stop was sent to the base from this "
            "process; create a new TurtlebotRobot"
        )
        _log.error("%s", self._dead)


def _forward_logs(lines: object) -> None:
    if not isinstance(lines, list):
        return
    for entry in lines[:_MAX_LOGS_PER_ANSWER]:
        if isinstance(entry, list) and len(entry) == 3:
            level, name, message = entry
            logger = logging.getLogger(name if str(name).startswith("heyrobot") else _LOGGER_NAME)
            logger.log(int(level), "[driver process] %s", message)
