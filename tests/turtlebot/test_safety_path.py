"""The base's safety path survives a thread that holds the GIL for seconds.

A C call that never releases the GIL (here a catastrophically backtracking regular
expression, the kind a hostile model answer once triggered) freezes every other Python
thread of its process. The emulated base runs in a separate process
(``emulator_process.py``), so the hog in this test process cannot freeze the base itself;
what it must not freeze is the driver's reader, writer and command timeout.
"""

from __future__ import annotations

import json
import math
import re
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import Any

from heyrobot.errors import HeyRobotError
from heyrobot.robots import Command
from heyrobot.robots.turtlebot import TurtlebotRobot

EMULATOR = Path(__file__).with_name("emulator_process.py")
# Backtracks roughly cubically on "```" followed by spaces, inside one C call that keeps
# the GIL the whole time.
CATASTROPHIC = re.compile(r"^\s*```(?:json)?\s*\n?(.*?)\n?\s*```\s*$", re.DOTALL)


class EmulatorProcess:
    """A Kobuki emulator in a child process, answering JSON requests."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(EMULATOR)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.port: str = self._read(timeout=30.0)["port"]

    def _read(self, timeout: float) -> dict[str, Any]:
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        assert ready, "the emulator process did not answer"
        answer: dict[str, Any] = json.loads(self.proc.stdout.readline())
        return answer

    def request(self, **message: object) -> dict[str, Any]:
        assert self.proc.stdin is not None
        self.proc.stdin.write(json.dumps(message) + "\n")
        self.proc.stdin.flush()
        return self._read(timeout=10.0)

    def __enter__(self) -> EmulatorProcess:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.write(json.dumps({"op": "quit"}) + "\n")
            self.proc.stdin.close()
            self.proc.wait(timeout=5.0)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        finally:
            if self.proc.stdout is not None:
                self.proc.stdout.close()


def _regex_time(spaces: int) -> float:
    start = time.perf_counter()
    CATASTROPHIC.match("```" + " " * spaces)
    return max(time.perf_counter() - start, 1e-3)


def hog_size(target_s: float) -> int:
    """Number of spaces that makes the regex hold the GIL for about ``target_s``.

    The time grows like ``spaces**k``; ``k`` (about 2.5 here, not the textbook 3, which
    undershot: 2.3 s for 3 s idle, 1.4 s on a busy machine) is fitted from two probes."""
    small, large = 600, 900
    t_small, t_large = _regex_time(small), _regex_time(large)
    k = min(3.5, max(2.0, math.log(t_large / t_small) / math.log(large / small)))
    return min(4000, int(large * (target_s / t_large) ** (1.0 / k)))


class Hog(threading.Thread):
    """A thread running the regex once; ``held`` is how long that took [s]."""

    def __init__(self, spaces: int) -> None:
        super().__init__(daemon=True)
        self.text = "```" + " " * spaces
        self.held = 0.0

    def run(self) -> None:
        start = time.monotonic()
        CATASTROPHIC.match(self.text)
        self.held = time.monotonic() - start


def hold_gil(spaces: int) -> float:
    """Run the regex in another thread and wait for it; return how long it held the GIL."""
    hog = Hog(spaces)
    hog.start()
    hog.join(timeout=120.0)
    return hog.held


def step_outcome(robot: TurtlebotRobot) -> str | None:
    """``Observation.stopped`` of the next step, or the error it raised."""
    try:
        return robot.step(Command(a=0.5, omega=0.0)).stopped
    except HeyRobotError as exc:
        return f"{type(exc).__name__}: {exc}"


def first_stop_after(controls: list[dict[str, Any]], since: float) -> dict[str, Any]:
    for control in controls:
        if control["time"] >= since and control["speed"] == 0 and control["radius"] == 0:
            return control
    raise AssertionError(f"the base was never sent a stop after t={since:.2f} s")


def test_bumper_stops_the_base_while_another_thread_holds_the_gil() -> None:
    spaces = hog_size(3.0)
    with EmulatorProcess() as emulator:
        # A long command timeout, so only the bumper path can stop the base here.
        robot = TurtlebotRobot(emulator.port, command_timeout_s=10.0, feedback_timeout_s=1.0)
        try:
            robot.reset()
            for _ in range(5):
                robot.step(Command(a=0.5, omega=0.0))
            emulator.request(op="press_bumper_in", delay=0.5)
            held = hold_gil(spaces)
            time.sleep(0.2)
            report = emulator.request(op="report")
            after = step_outcome(robot)
        finally:
            robot.close()
    assert held > 1.5, f"the GIL was held only {held:.2f} s: too short to test anything"
    pressed = report["pressed"]
    assert pressed is not None
    stop = first_stop_after(report["controls"], pressed["time"])
    latency = stop["time"] - pressed["time"]
    pushed = math.hypot(report["state"]["x"] - pressed["x"], report["state"]["y"] - pressed["y"])
    assert latency <= 0.5, (
        f"bumper stop took {latency:.2f} s while the GIL was held {held:.2f} s; "
        f"the base kept pushing {pushed:.2f} m"
    )
    assert after == "bumper"  # reported once the hog lets go, the link intact


def test_command_timeout_stops_the_base_while_another_thread_holds_the_gil() -> None:
    spaces = hog_size(3.0)
    with EmulatorProcess() as emulator:
        robot = TurtlebotRobot(emulator.port, command_timeout_s=0.6, feedback_timeout_s=1.0)
        try:
            robot.reset()
            for _ in range(5):
                robot.step(Command(a=0.5, omega=0.0))
            last_step = emulator.request(op="mark")["time"]
            held = hold_gil(spaces)
            time.sleep(0.2)
            report = emulator.request(op="report")
            after = step_outcome(robot)
        finally:
            robot.close()
    assert held > 1.5, f"the GIL was held only {held:.2f} s: too short to test anything"
    stop = first_stop_after(report["controls"], last_step)
    assert stop["time"] - last_step <= 0.6 + 0.5, (
        f"no command for {held:.2f} s, yet the base was stopped only "
        f"{stop['time'] - last_step:.2f} s after the last step"
    )
    assert after == "command_timeout"


def test_a_control_loop_caught_in_a_gil_hog_carries_on_afterwards() -> None:
    # The hog starts while the loop is stepping, so some request to the driver is pending
    # when the GIL is taken: its answer, waiting in the socket, must still be read.
    spaces = hog_size(3.0)
    outcomes: list[str | None] = []
    with EmulatorProcess() as emulator:
        robot = TurtlebotRobot(emulator.port, feedback_timeout_s=1.0)
        try:
            robot.reset()
            for _ in range(3):
                robot.step(Command(a=0.5, omega=0.0))
            hog = Hog(spaces)
            start = time.monotonic()
            hog.start()
            while (hog.is_alive() or len(outcomes) < 5) and time.monotonic() - start < 60.0:
                outcomes.append(step_outcome(robot))
            held = hog.held
        finally:
            robot.close()
    assert held > 1.5, f"the GIL was held only {held:.2f} s: too short to test anything"
    errors = [o for o in outcomes if o is not None and "Error" in o]
    assert errors == [], errors
    assert "command_timeout" in outcomes  # the driver stopped the base during the hog
    assert outcomes[-1] is None  # and drives again afterwards


def test_an_answer_that_arrived_during_a_stall_is_read_after_the_deadline() -> None:
    from heyrobot.robots.turtlebot._driver_link import _Channel

    ours, theirs = socket.socketpair()
    with ours, theirs:
        theirs.sendall(b'{"id": 7, "ok": true}\n')
        time.sleep(0.05)
        assert _Channel(ours).recv(timeout=0.0) == {"id": 7, "ok": True}
