"""A driver process that stops answering does not leave the base driving.

SIGSTOP freezes the driver process the way a write blocked on a wedged USB adapter does:
its writer thread no longer resends, its command timeout no longer runs, and the base (the
byte-exact emulator on a pseudo-terminal, which like the real firmware executes the last
Base Control command until another arrives) keeps its last speed. The control process
must notice within the driver's own command timeout, send the stop itself and end the
driver.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Iterator

import pytest

from heyrobot.errors import RobotLinkError
from heyrobot.robots import Command
from heyrobot.robots.turtlebot import KobukiEmulator, TurtlebotRobot

COMMAND_TIMEOUT_S = 0.6
SCHEDULER_MARGIN_S = 0.5
"""A whole scheduler hiccup on a loaded 2-core machine."""


@pytest.fixture
def emulator() -> Iterator[KobukiEmulator]:
    with KobukiEmulator() as emu:
        yield emu


def wait_until_still(emulator: KobukiEmulator, timeout: float) -> float | None:
    """Wall time at which the emulated base stopped, or ``None`` if it still moves."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if emulator.state.v == 0.0:
            return time.monotonic()
        time.sleep(0.005)
    return None


def drive_to_top_speed(robot: TurtlebotRobot, emulator: KobukiEmulator) -> None:
    robot.reset()
    for _ in range(30):
        robot.step(Command(a=0.5, omega=0.0))
        if emulator.state.v >= 0.69:
            return
    pytest.fail(f"the emulated base never reached top speed ({emulator.state.v} m/s)")


@contextlib.contextmanager
def frozen_at_top_speed(
    emulator: KobukiEmulator, command_timeout_s: float = COMMAND_TIMEOUT_S
) -> Iterator[tuple[TurtlebotRobot, int, float]]:
    """A robot driving at 0.7 m/s whose driver process was just frozen: (robot, pid, when).

    The driver is resumed (if still there) and the robot closed on exit, whatever the test
    found, so no stopped process is left behind.
    """
    robot = TurtlebotRobot(emulator.port, command_timeout_s=command_timeout_s)
    pid = robot.driver_pid
    try:
        assert pid is not None
        drive_to_top_speed(robot, emulator)
        os.kill(pid, signal.SIGSTOP)
        yield robot, pid, time.monotonic()
    finally:
        if pid is not None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
        robot.close()


def wait_for_exit(pid: int, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.01)
    return False


@pytest.mark.parametrize("op", ["step", "commanded_velocity", "reset"])
def test_a_frozen_driver_is_stopped_from_the_control_process(
    emulator: KobukiEmulator, op: str
) -> None:
    with frozen_at_top_speed(emulator) as (robot, pid, frozen_at):
        x0 = emulator.state.x
        with pytest.raises(RobotLinkError, match="did not answer") as raised:
            if op == "step":
                robot.step(Command(a=0.5, omega=0.0))
            elif op == "commanded_velocity":
                _ = robot.commanded_velocity
            else:
                robot.reset()
        raised_after = time.monotonic() - frozen_at
        # No close() yet: the stop must come from the timeout itself.
        stopped_at = wait_until_still(emulator, timeout=3.0)
        moved = emulator.state.x - x0
        assert stopped_at is not None, (
            f"the base kept driving after the driver froze ({moved:.2f} m so far)"
        )
        kept_driving = stopped_at - frozen_at
        bound = COMMAND_TIMEOUT_S + SCHEDULER_MARGIN_S
        assert raised_after <= bound
        assert kept_driving <= bound, f"drove {kept_driving:.2f} s / {moved:.2f} m"
        assert moved <= 0.7 * bound + 0.05
        assert "a stop was sent" in str(raised.value)
        # The frozen child is gone (ended, not left behind stopped) and stays refused.
        assert wait_for_exit(pid, timeout=2.0)
        with pytest.raises(RobotLinkError):
            robot.step(Command.zero())


def test_a_driver_frozen_at_close_is_stopped_within_the_command_timeout(
    emulator: KobukiEmulator,
) -> None:
    with frozen_at_top_speed(emulator) as (robot, pid, frozen_at):
        robot.close()
        closed_after = time.monotonic() - frozen_at
        stopped_at = wait_until_still(emulator, timeout=3.0)
        assert stopped_at is not None
        assert stopped_at - frozen_at <= COMMAND_TIMEOUT_S + SCHEDULER_MARGIN_S
        assert closed_after <= COMMAND_TIMEOUT_S + 2 * SCHEDULER_MARGIN_S
        assert wait_for_exit(pid, timeout=2.0)


def test_the_call_timeout_never_exceeds_the_command_timeout(emulator: KobukiEmulator) -> None:
    # A short command timeout shortens the wait for the driver's answers with it.
    with frozen_at_top_speed(emulator, command_timeout_s=0.3) as (robot, _, frozen_at):
        with pytest.raises(RobotLinkError, match=r"within 0\.3 s"):
            robot.step(Command(a=0.0, omega=0.0))
        stopped_at = wait_until_still(emulator, timeout=3.0)
        assert stopped_at is not None
        assert stopped_at - frozen_at <= 0.3 + SCHEDULER_MARGIN_S
