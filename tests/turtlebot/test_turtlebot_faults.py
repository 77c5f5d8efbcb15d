"""TurtlebotRobot under faults: stale or broken sensors, foreign exceptions, dying processes."""

from __future__ import annotations

import json
import math
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator

import pytest

import heyrobot.robots.turtlebot._robot as robot_module
from heyrobot.errors import RobotError, RobotLinkError
from heyrobot.robots import Command, HumanState
from heyrobot.robots.tracking import TrackerConfig, UdpJsonHumanSource
from heyrobot.robots.turtlebot import KobukiEmulator, TurtlebotRobot
from heyrobot.robots.turtlebot._protocol import BaseControl

ZERO = BaseControl(speed=0, radius=0)
DEEP = b'{"humans": ' + b"[" * 5000 + b"]" * 5000 + b"}"


@pytest.fixture
def emulator() -> Iterator[KobukiEmulator]:
    with KobukiEmulator() as emu:
        yield emu


def wait_for(predicate: Callable[[], bool], timeout: float = 2.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


def drive(robot: TurtlebotRobot, steps: int, a: float = 0.5) -> None:
    for _ in range(steps):
        robot.step(Command(a=a, omega=0.0))


def send(address: tuple[str, int], data: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.sendto(data, address)


class StandingPerson:
    """A tracker reporting one person standing at (1.5, 0) every 50 ms until stopped."""

    def __init__(self, address: tuple[str, int]) -> None:
        self.address = address
        self.stop = threading.Event()
        self.last_sent = math.nan
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        k = 0
        while not self.stop.is_set():
            message = {"t": 0.05 * k, "humans": [{"id": 1, "x": 1.5, "y": 0.0}]}
            send(self.address, json.dumps(message).encode())
            self.last_sent = time.monotonic()
            k += 1
            self.stop.wait(0.05)


def test_a_silent_tracker_is_a_fault_in_every_observation_and_keeps_the_person(
    emulator: KobukiEmulator,
) -> None:
    max_age = 0.5
    source = UdpJsonHumanSource("127.0.0.1", 0, config=TrackerConfig(max_age_s=max_age))
    tracker = StandingPerson(source.address)
    with TurtlebotRobot(
        emulator.port, humans=source, localization=source, feedback_timeout_s=1.0
    ) as robot:
        first = robot.reset()
        assert len(first.faults) == 1  # humans and localization: the same line once
        assert "no valid tracker datagram received yet" in first.faults[0]
        tracker.thread.start()
        assert wait_for(lambda: source.datagrams >= 3)
        obs = robot.step(Command.zero())
        assert obs.faults == ()
        assert [h.id for h in obs.humans] == [1]
        assert obs.humans[0].x == pytest.approx(1.5, abs=0.05)
        tracker.stop.set()  # the tracker falls silent
        tracker.thread.join()
        silent_since = tracker.last_sent
        while not obs.faults and time.monotonic() - silent_since < 5.0:
            obs = robot.step(Command.zero())
        noticed_after = time.monotonic() - silent_since
        assert obs.faults and "stale" in obs.faults[0]
        assert noticed_after <= max_age + 0.4  # one step period and scheduling margin
        assert [h.id for h in obs.humans] == [1]  # not silently dropped
        for _ in range(5):  # only bad datagrams from now on: every observation says so
            send(source.address, DEEP)
            obs = robot.step(Command.zero())
            assert obs.faults and "stale" in obs.faults[0]
        assert wait_for(lambda: source.rejected == 5)
        obs = robot.step(Command.zero())
        assert "5 datagram(s) rejected since" in obs.faults[0]


class ScriptedFaults:
    """A human and pose source whose misbehaviour the test switches."""

    def __init__(self) -> None:
        self.mode = "ok"
        self.closed = False

    def humans(self) -> tuple[HumanState, ...]:
        if self.mode == "raise":
            raise RuntimeError("tracker process crashed")
        if self.mode == "nan":
            return (
                HumanState(id=1, x=math.nan, y=0.0),
                HumanState(id=2, x=2.0, y=0.0),
                HumanState(id=3, x=2.0, y=1.0, radius=-0.3),
            )
        return (HumanState(id=2, x=2.0, y=0.0),)

    def pose(self) -> tuple[float, float, float] | None:
        if self.mode == "raise":
            raise OSError("motion capture unreachable")
        if self.mode == "nan":
            return (math.nan, 0.0, 0.0)
        return None

    def fault(self) -> str | None:
        return "depth camera overheated" if self.mode == "fault" else None

    def close(self) -> None:
        self.closed = True


def test_broken_sources_become_faults_not_crashes_or_nan_people(emulator: KobukiEmulator) -> None:
    source = ScriptedFaults()
    with TurtlebotRobot(emulator.port, humans=source, localization=source) as robot:
        obs = robot.reset()
        assert obs.faults == () and [h.id for h in obs.humans] == [2]
        source.mode = "raise"
        obs = robot.step(Command(a=0.5, omega=0.0))
        assert obs.humans == ()
        crashed = "people tracking failed: RuntimeError: tracker process crashed"
        assert any(crashed in f for f in obs.faults)
        assert any("localization failed: OSError" in f for f in obs.faults)
        source.mode = "nan"
        obs = robot.step(Command(a=0.5, omega=0.0))
        assert [h.id for h in obs.humans] == [2]  # the NaN person and the negative radius dropped
        assert any("2 invalid person(s)" in f for f in obs.faults)
        assert any("non-finite pose" in f for f in obs.faults)
        assert all(math.isfinite(v) for v in (obs.robot.x, obs.robot.y, obs.robot.theta))
        source.mode = "fault"
        assert robot.step(Command.zero()).faults == ("depth camera overheated",)
        source.mode = "ok"
        assert robot.step(Command.zero()).faults == ()
    assert source.closed


class ExplodingClose(ScriptedFaults):
    def close(self) -> None:
        raise OSError("socket already gone")


def test_foreign_exceptions_are_wrapped_in_robot_error(
    emulator: KobukiEmulator, monkeypatch: pytest.MonkeyPatch
) -> None:
    robot = TurtlebotRobot(emulator.port, humans=ExplodingClose())
    robot.reset()
    drive(robot, 3)
    with pytest.raises(RobotError) as bad_command:
        robot.step(Command(a=None, omega=0.0))  # type: ignore[arg-type]
    assert isinstance(bad_command.value.__cause__, TypeError)

    def boom(*args: object, **kwargs: object) -> dict[str, object]:
        raise KeyError("driver answer without a field")

    with monkeypatch.context() as patch:
        patch.setattr(robot._driver, "call", boom)
        with pytest.raises(RobotError) as failed_reset:
            robot.reset()
    assert isinstance(failed_reset.value.__cause__, KeyError)
    assert robot.capture_image().shape == (240, 320, 3)
    with pytest.raises(RobotError) as failed_close:
        robot.close()
    assert isinstance(failed_close.value.__cause__, OSError)
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO)  # stopped all the same
    robot.close()  # twice is fine


def test_a_dead_driver_process_stops_the_base_and_raises_link_errors(
    emulator: KobukiEmulator,
) -> None:
    with TurtlebotRobot(emulator.port, command_timeout_s=30.0) as robot:
        robot.reset()
        drive(robot, 5)
        pid = robot.driver_pid
        assert pid is not None and pid != os.getpid()
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(RobotLinkError, match="driver process ended unexpectedly"):
            drive(robot, 5)
        assert wait_for(lambda: emulator.base_controls[-1] == ZERO)  # sent from this process
        with pytest.raises(RobotLinkError):
            robot.step(Command.zero())


def test_the_base_stops_when_the_control_process_is_killed(emulator: KobukiEmulator) -> None:
    # A long command timeout: only noticing that the control process is gone can stop it.
    code = (
        "import time\n"
        "from heyrobot.robots import Command\n"
        "from heyrobot.robots.turtlebot import TurtlebotRobot\n"
        f"robot = TurtlebotRobot({emulator.port!r}, command_timeout_s=30.0)\n"
        "robot.reset()\n"
        "for _ in range(5):\n"
        "    robot.step(Command(a=0.5, omega=0.0))\n"
        "print('driving', flush=True)\n"
        "time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        ready, _, _ = select.select([proc.stdout], [], [], 30.0)
        assert ready and proc.stdout.readline().strip() == "driving"
        assert emulator.base_controls[-1] != ZERO
        proc.kill()
        proc.wait(timeout=10.0)
        assert wait_for(lambda: emulator.base_controls[-1] == ZERO), (
            "the control process died and the base kept driving"
        )
        time.sleep(0.2)
        assert emulator.state.v == 0.0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()


def test_the_in_process_driver_fallback_still_drives_and_stops(
    emulator: KobukiEmulator, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(robot_module, "_DRIVER_IN_PROCESS", True)
    with TurtlebotRobot(emulator.port) as robot:
        assert robot.driver_pid is None
        robot.reset()
        drive(robot, 5)
        assert robot.commanded_velocity[0] == pytest.approx(0.25)
        emulator.press_bumper()
        obs = robot.step(Command(a=0.5, omega=0.0))
        assert obs.stopped == "bumper"
        assert wait_for(lambda: emulator.base_controls[-1] == ZERO)
