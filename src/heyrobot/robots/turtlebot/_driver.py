"""The Kobuki serial driver (reader, writer, command timeout, hazard stop) in its own process.

Why a process: every thread of a Python process shares one interpreter lock (the GIL). A
C call that never releases it (a catastrophically backtracking regular expression, a
long NumPy or CasADi call without a GIL release) freezes every other thread of the
process for as long as it runs. Threads in the control process therefore cannot
guarantee a stop. The Kobuki firmware does not stop on its own either: it keeps executing
the last Base Control command until another arrives (no command watchdog; its safety
controller for bumpers and cliffs is disabled since firmware 1.1.2, the reference driver
does both jobs on the host). So :class:`TurtlebotRobot` starts this driver in a child
process with its own interpreter and GIL; nothing the control process does can stall the
bumper, cliff and wheel-drop stop, the command timeout or the link watchdog.

Transport: a Unix socket pair, one JSON object per line in each direction. The parent
sends a request and reads exactly one answer (same ``id``); the child never writes
unasked, so the socket buffer cannot fill up while the parent is busy. Every answer
carries the driver's status (commanded velocity, hazard, link state, counters, versions)
and the log lines the driver produced since the last answer, which the parent re-emits
on its own loggers. The child ends, stopping the base first, when asked to, when the
parent's end of the socket closes (the parent exited or died), or on SIGTERM; it ignores
SIGINT (Ctrl-C reaches the parent, which then closes the driver in order).

Where a child process cannot be started with an inherited socket (not POSIX), the same
driver runs in threads of the calling process (:class:`LocalDriver`), with the GIL caveat.

Layout: ``_serial_driver`` holds the driver itself (:class:`KobukiDriver`,
:class:`DriverSettings`), ``_driver_link`` the control process's side of it
(:class:`DriverProcess`, :class:`LocalDriver`, :func:`emergency_stop`); this module is the
driver process's entry point (:func:`child_main`) and exports all of them.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import socket
from collections import deque
from collections.abc import Iterator
from types import FrameType
from typing import Any

from heyrobot.errors import HeyRobotError, RobotError
from heyrobot.robots.turtlebot._driver_link import (
    _MAX_LOGS_PER_ANSWER,
    DriverLink,
    DriverProcess,
    LocalDriver,
    _Channel,
    emergency_stop,
)
from heyrobot.robots.turtlebot._serial_driver import _LOGGER_NAME, DriverSettings, KobukiDriver

__all__ = [
    "DriverLink",
    "DriverProcess",
    "DriverSettings",
    "KobukiDriver",
    "LocalDriver",
    "emergency_stop",
]

_log = logging.getLogger(_LOGGER_NAME)


# --------------------------------------------------------------------------------------
# The child process
# --------------------------------------------------------------------------------------
class _LogBuffer(logging.Handler):
    """Keeps the driver's log lines until the next answer carries them to the parent."""

    def __init__(self) -> None:
        super().__init__(level=logging.INFO)
        self.lines: deque[list[Any]] = deque(maxlen=200)

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        if record.exc_info and record.exc_info[1] is not None:
            text += f" ({record.exc_info[1]!r})"
        self.lines.append([record.levelno, record.name, text[:2000]])

    def drain(self) -> list[list[Any]]:
        out = list(self.lines)[:_MAX_LOGS_PER_ANSWER]
        for _ in out:
            self.lines.popleft()
        return out


@contextlib.contextmanager
def _captured_logs() -> Iterator[_LogBuffer]:
    buffer = _LogBuffer()
    logger = logging.getLogger("heyrobot")
    logger.addHandler(buffer)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    try:
        yield buffer
    finally:
        logger.removeHandler(buffer)


def _terminate(signum: int, frame: FrameType | None) -> None:
    del frame
    raise SystemExit(128 + signum)


def child_main(fd: int) -> None:
    """Entry point of the driver process: serve the parent on socket ``fd`` until told to stop.

    The base is stopped on every way out (close request, the parent gone, SIGTERM).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminate)
    channel = _Channel(socket.socket(fileno=fd))
    driver: KobukiDriver | None = None
    with _captured_logs() as logs:
        try:
            driver = _open(channel, logs)
            while driver is not None:
                request = channel.recv(timeout=None)
                if request is None:  # the parent is gone
                    _log.warning("the control process went away: stopping the base")
                    break
                answer = driver.serve(request)
                answer["logs"] = logs.drain()
                channel.send(answer)
                if request.get("op") == "close":
                    break
        except (OSError, ValueError) as exc:
            _log.error("driver channel failed (%s): stopping the base", exc)
        finally:
            if driver is not None:
                driver.close()
            channel.close()


def _open(channel: _Channel, logs: _LogBuffer) -> KobukiDriver | None:
    request = channel.recv(timeout=None)
    if request is None:
        return None
    answer: dict[str, Any] = {"id": request.get("id")}
    driver: KobukiDriver | None = None
    try:
        if request.get("op") != "open":
            raise RobotError(f"the driver expected 'open', got {request.get('op')!r}")
        driver = KobukiDriver(DriverSettings.from_json(request.get("settings")))
        driver.connect()
        answer.update(ok=True, status=driver.status())
    except HeyRobotError as exc:
        answer.update(ok=False, error=type(exc).__name__, message=str(exc))
        if driver is not None:
            driver.close()
        driver = None
    answer["logs"] = logs.drain()
    channel.send(answer)
    return driver
