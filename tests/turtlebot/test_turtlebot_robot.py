"""TurtlebotRobot against the Kobuki emulator over a real pseudo-terminal and pyserial."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest
import serial

from heyrobot.errors import ConfigError, MissingExtraError, RobotError, RobotLinkError
from heyrobot.navigator import Navigator
from heyrobot.robots import Command, HumanState, RobotInterface
from heyrobot.robots.turtlebot import (
    KOBUKI_LIMITS,
    KobukiEmulator,
    TurtlebotRobot,
    emulated_turtlebot,
    frame,
)
from heyrobot.robots.turtlebot import _protocol as p
from heyrobot.robots.turtlebot._protocol import BaseControl, base_control_speed_radius
from heyrobot.robots.turtlebot._robot import IMAGE_SHAPE
from heyrobot.task import Task
from heyrobot.testing import check_robot

ZERO = BaseControl(speed=0, radius=0)


@pytest.fixture
def emulator() -> Iterator[KobukiEmulator]:
    with KobukiEmulator() as emu:
        yield emu


@pytest.fixture
def robot(emulator: KobukiEmulator) -> Iterator[TurtlebotRobot]:
    with TurtlebotRobot(emulator.port) as bot:
        bot.reset()
        yield bot


def drive(robot: TurtlebotRobot, steps: int, a: float, omega: float = 0.0) -> None:
    for _ in range(steps):
        robot.step(Command(a=a, omega=omega))


def wait_for(predicate: object, timeout: float = 1.0) -> bool:
    assert callable(predicate)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return bool(predicate())


def test_implements_robot_interface(robot: TurtlebotRobot) -> None:
    assert isinstance(robot, RobotInterface)
    assert robot.dt == pytest.approx(0.1)


def test_closed_loop_drive_follows_the_base(
    robot: TurtlebotRobot, emulator: KobukiEmulator
) -> None:
    # Accelerate for 1 s (0.5 m/s^2 -> 0.5 m/s), cruise straight 1 s, then arc left 1 s.
    drive(robot, 10, a=0.5)
    obs = robot.step(Command(a=0.0, omega=0.0))
    assert obs.robot.v == pytest.approx(0.5, abs=0.03)
    assert obs.robot.x == pytest.approx(0.25 + 0.05, abs=0.06)  # 1/2 a t^2 + 0.1 s at 0.5
    drive(robot, 9, a=0.0)
    drive(robot, 10, a=0.0, omega=0.8)
    obs = robot.step(Command(a=0.0, omega=0.8))
    true = emulator.state
    # Odometry follows the true pose up to one feedback period of motion.
    assert math.hypot(obs.robot.x - true.x, obs.robot.y - true.y) < 0.03
    assert abs(obs.robot.theta - true.theta) < 0.05
    assert obs.robot.theta == pytest.approx(0.8 * 1.1, abs=0.06)
    assert obs.robot.y > 0.15  # turned left
    assert obs.robot.omega == pytest.approx(0.8, abs=0.02)
    assert obs.stopped is None
    assert robot.checksum_errors == 0
    assert emulator.invalid_packets == 0


def test_commands_reach_the_base_byte_exact(
    robot: TurtlebotRobot, emulator: KobukiEmulator
) -> None:
    robot.step(Command(a=10.0, omega=5.0))  # clamped to a_max and omega_max
    v, omega = robot.commanded_velocity
    assert v == pytest.approx(KOBUKI_LIMITS.a_max * robot.dt)
    assert omega == KOBUKI_LIMITS.omega_max
    speed, radius = base_control_speed_radius(v, omega)
    assert emulator.base_controls[-1] == BaseControl(speed=speed, radius=radius)
    drive(robot, 20, a=10.0)
    assert robot.commanded_velocity[0] == KOBUKI_LIMITS.v_max


def test_step_is_paced_by_wall_time(robot: TurtlebotRobot) -> None:
    start = time.monotonic()
    times = [robot.step(Command.zero()).time for _ in range(5)]
    elapsed = time.monotonic() - start
    assert 0.45 <= elapsed < 0.75
    assert np.diff(times) == pytest.approx([0.1] * 4, abs=0.03)


def test_current_command_is_resent_at_50_hz(
    robot: TurtlebotRobot, emulator: KobukiEmulator
) -> None:
    robot.step(Command(a=0.5, omega=0.0))
    current = BaseControl(speed=50, radius=0)
    before = len(emulator.base_controls)
    started = time.monotonic()
    time.sleep(0.4)  # no step for a while, but less than command_timeout_s (0.6 s)
    elapsed = time.monotonic() - started
    window = emulator.base_controls[before:]
    # Only the current command (or, had the sleep overrun the timeout, the watchdog's stop).
    assert all(c in (current, ZERO) for c in window)
    resent = sum(c == current for c in window)
    # About 50 per second of the time actually slept (the watchdog stops the resending
    # 0.6 s after the step); wide bounds, as a loaded machine delays the threads.
    assert 0.5 * 50 * min(elapsed, 0.5) <= resent <= 1.5 * 50 * elapsed + 3


def test_corrupted_feedback_is_skipped(robot: TurtlebotRobot, emulator: KobukiEmulator) -> None:
    drive(robot, 3, a=0.5)
    emulator.corrupt_next_packets(4)
    emulator.inject_bytes(b"\xaa\x55\x20garbage\x00\xff\xaa")
    drive(robot, 5, a=0.0)
    obs = robot.step(Command.zero())
    assert robot.checksum_errors >= 4
    assert obs.stopped is None
    true = emulator.state
    assert math.hypot(obs.robot.x - true.x, obs.robot.y - true.y) < 0.03


def test_link_loss_stops_the_base_and_raises(
    robot: TurtlebotRobot, emulator: KobukiEmulator
) -> None:
    drive(robot, 5, a=0.5)
    emulator.stall()
    with pytest.raises(RobotLinkError, match="no feedback"):
        for _ in range(10):
            robot.step(Command(a=0.5, omega=0.0))
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO)
    assert emulator.state.v == 0.0
    with pytest.raises(RobotLinkError):
        robot.step(Command.zero())
    emulator.resume()
    obs = robot.reset()
    assert obs.robot.x == 0.0
    assert robot.step(Command(a=0.5, omega=0.0)).stopped is None


@pytest.mark.parametrize(
    ("fault", "reason"),
    [("bumper", "bumper"), ("cliff", "cliff"), ("wheel_drop", "wheel_drop")],
)
def test_safety_sensors_stop_the_base(
    robot: TurtlebotRobot, emulator: KobukiEmulator, fault: str, reason: str
) -> None:
    drive(robot, 5, a=0.5)
    set_fault = {
        "bumper": emulator.press_bumper,
        "cliff": emulator.set_cliff,
        "wheel_drop": emulator.set_wheel_drop,
    }[fault]
    set_fault(0x02)
    obs = robot.step(Command(a=0.5, omega=0.3))
    assert obs.stopped == reason
    assert robot.commanded_velocity == (0.0, 0.0)
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO)
    assert robot.step(Command(a=0.5, omega=0.3)).stopped == reason  # stays stopped
    set_fault(0)
    time.sleep(0.05)
    obs = robot.step(Command(a=0.5, omega=0.0))
    assert obs.stopped is None
    assert robot.commanded_velocity[0] == pytest.approx(0.05)


def test_command_timeout_stops_the_base(emulator: KobukiEmulator) -> None:
    # A longer timeout than the default 0.6 s keeps the "still moving" check clear of
    # scheduling jitter on a loaded machine; the mechanism is the same.
    robot = TurtlebotRobot(emulator.port, command_timeout_s=1.2)
    robot.reset()
    drive(robot, 5, a=0.5)
    time.sleep(0.4)
    assert emulator.base_controls[-1] != ZERO  # still moving within the timeout
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO, timeout=2.0)
    obs = robot.step(Command(a=0.0, omega=0.0))
    assert obs.stopped == "command_timeout"
    assert robot.commanded_velocity == (0.0, 0.0)
    assert robot.step(Command(a=0.5, omega=0.0)).stopped is None
    robot.close()


def test_close_sends_a_zero_command(emulator: KobukiEmulator) -> None:
    robot = TurtlebotRobot(emulator.port)
    robot.reset()
    drive(robot, 5, a=0.5)
    robot.close()
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO)
    robot.close()  # twice is fine
    time.sleep(0.05)
    assert emulator.state.v == 0.0
    with pytest.raises(RobotError, match="closed"):
        robot.step(Command.zero())


def test_an_exception_in_the_with_block_stops_the_base(emulator: KobukiEmulator) -> None:
    with pytest.raises(ZeroDivisionError), TurtlebotRobot(emulator.port) as robot:
        robot.reset()
        drive(robot, 3, a=0.5)
        _ = 1 / 0
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO)


def test_non_finite_command_stops_and_raises(
    robot: TurtlebotRobot, emulator: KobukiEmulator
) -> None:
    drive(robot, 3, a=0.5)
    with pytest.raises(RobotError, match="finite"):
        robot.step(Command(a=math.nan, omega=0.0))
    assert robot.commanded_velocity == (0.0, 0.0)


def test_versions_are_requested_and_decoded(robot: TurtlebotRobot) -> None:
    assert wait_for(lambda: robot.unique_device_id is not None)
    assert robot.hardware_version == p.HardwareVersion(major=1, minor=0, patch=4)
    assert robot.firmware_version == p.FirmwareVersion(major=1, minor=2, patch=0)


def test_capture_image_is_a_placeholder(robot: TurtlebotRobot) -> None:
    image = robot.capture_image()
    assert image.shape == IMAGE_SHAPE
    assert image.dtype == np.uint8


def test_missing_pyserial_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "serial", None)
    with pytest.raises(MissingExtraError, match=r"heyrobot\[serial\]"):
        TurtlebotRobot("/dev/null")


def test_unopenable_port_is_a_link_error(tmp_path: object) -> None:
    with pytest.raises(RobotLinkError, match="cannot open"):
        TurtlebotRobot(f"{tmp_path}/no-such-device")


def test_invalid_arguments_raise_config_errors(emulator: KobukiEmulator) -> None:
    with pytest.raises(ConfigError, match="dt"):
        TurtlebotRobot(emulator.port, dt=0.0)
    with pytest.raises(ConfigError, match="obstacles"):
        TurtlebotRobot(emulator.port, obstacles=[[1.0, 2.0]])


def test_silent_base_is_a_link_error() -> None:
    emu = KobukiEmulator()  # never started: the port exists but nothing answers
    try:
        with pytest.raises(RobotLinkError, match="no feedback"):
            TurtlebotRobot(emu.port, connect_timeout_s=0.3)
    finally:
        emu.close()


def test_emulator_validates_incoming_packets(emulator: KobukiEmulator) -> None:
    with serial.Serial(emulator.port, p.BAUDRATE, timeout=0.1) as port:
        port.write(frame(p.encode_sound_sequence(p.SoundSequence.BUTTON)))
        port.write(frame(p.encode_general_purpose_output(0x00F0)))
        port.write(frame(bytes([0x63, 1, 0])))  # unknown command
        bad = bytearray(frame(p.encode_base_control(100, 0)))
        bad[5] ^= 0x01
        port.write(bytes(bad))  # bad checksum
        port.write(frame(p.encode_base_control(100, 0)))
        port.flush()
        assert wait_for(lambda: len(emulator.commands) >= 3)
    kinds = [r.command for r in emulator.commands]
    assert kinds[:3] == [
        p.SoundSequenceCommand(sequence=3),
        p.GeneralPurposeOutput(flags=0x00F0),
        BaseControl(speed=100, radius=0),
    ]
    assert emulator.invalid_packets == 1
    assert emulator.checksum_errors == 1


def test_emulated_turtlebot_factory_with_walking_humans() -> None:
    walker = HumanState(id=7, x=3.0, y=0.0, vx=-0.5, vy=0.0)
    wall = [[[0.0, 3.0], [5.0, 3.0]]]
    with emulated_turtlebot(humans=[walker], initial_pose=(1.0, 2.0, 0.5), obstacles=wall) as robot:
        first = robot.reset()
        assert first.obstacles.tolist() == wall
        assert (first.robot.x, first.robot.y, first.robot.theta) == (1.0, 2.0, 0.5)
        assert robot.metadata.task is None  # a real base brings no task of its own
        drive(robot, 4, a=0.5)
        obs = robot.step(Command.zero())
        assert [h.id for h in obs.humans] == [7]
        assert obs.humans[0].x < first.humans[0].x - 0.2
        assert obs.robot.x > 1.0 and obs.robot.y > 2.0  # drove along heading 0.5 rad


def test_check_robot_passes(emulator: KobukiEmulator) -> None:
    robot = TurtlebotRobot(emulator.port)
    check_robot(robot, determinism=False)  # closes the robot
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO)


def test_feedback_controller_reaches_a_goal_through_the_emulator() -> None:
    # A pursuit law closes the loop through pyserial, the pty and the emulated base: it only
    # sees the odometry the robot reports, so reaching the goal checks the whole chain.
    goal = (1.2, 0.6)
    emulator = KobukiEmulator()
    # Link loss is tested elsewhere; here a generous feedback timeout keeps a loaded machine
    # from turning a scheduling hiccup into a lost link.
    with emulated_turtlebot(emulator=emulator, feedback_timeout_s=1.0) as robot:
        obs = robot.reset()
        for _ in range(60):
            dx, dy = goal[0] - obs.robot.x, goal[1] - obs.robot.y
            distance = math.hypot(dx, dy)
            if distance < 0.1:
                break
            bearing = math.atan2(dy, dx) - obs.robot.theta
            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
            v_target = min(0.6, 1.5 * distance) * max(0.0, math.cos(bearing))
            a = (v_target - robot.commanded_velocity[0]) / robot.dt
            obs = robot.step(Command(a=a, omega=2.0 * bearing))
        assert math.hypot(goal[0] - obs.robot.x, goal[1] - obs.robot.y) < 0.12
        assert obs.stopped is None
        true = emulator.state
        assert math.hypot(goal[0] - true.x, goal[1] - true.y) < 0.15


class SwitchablePose:
    def __init__(self) -> None:
        self.value: tuple[float, float, float] | None = (5.0, 5.0, 1.0)
        self.closed = False

    def pose(self) -> tuple[float, float, float] | None:
        return self.value

    def close(self) -> None:
        self.closed = True


def test_external_localisation_overrides_and_reanchors_odometry(
    emulator: KobukiEmulator,
) -> None:
    mocap = SwitchablePose()
    with TurtlebotRobot(emulator.port, localization=mocap) as robot:
        obs = robot.reset()
        assert (obs.robot.x, obs.robot.y, obs.robot.theta) == (5.0, 5.0, 1.0)
        drive(robot, 3, a=0.5)
        obs = robot.step(Command.zero())
        assert (obs.robot.x, obs.robot.y, obs.robot.theta) == (5.0, 5.0, 1.0)
        mocap.value = None  # tracking lost: odometry carries on from the last fix
        drive(robot, 5, a=0.0)
        obs = robot.step(Command.zero())
        travelled = math.hypot(obs.robot.x - 5.0, obs.robot.y - 5.0)
        assert travelled == pytest.approx(0.15 * 0.6, abs=0.03)  # 0.15 m/s for 0.6 s
        assert math.atan2(obs.robot.y - 5.0, obs.robot.x - 5.0) == pytest.approx(1.0, abs=0.05)
        assert obs.robot.theta == pytest.approx(1.0, abs=0.02)
    assert mocap.closed


def test_navigator_reaches_a_goal_on_the_emulated_base() -> None:
    # The whole stack on the pseudo-terminal: Navigator (MPC with the robot's limits) ->
    # TurtlebotRobot -> pyserial -> KobukiEmulator, with a person standing beside the route
    # (1.3 m from it: closer, the speed-dependent clearance sends the robot round them and
    # the goal term, weak near the goal, then needs longer than this test's 7 s to turn in).
    goal = (1.8, 0.4)
    person = HumanState(id=1, x=0.9, y=1.6, vx=0.0, vy=0.0)
    emulator = KobukiEmulator()
    with emulated_turtlebot(emulator=emulator, humans=[person], feedback_timeout_s=1.0) as robot:
        navigator = Navigator(robot, task=Task(goal=goal))
        assert navigator.mpc_config.limits == KOBUKI_LIMITS
        episode = navigator.run(
            max_time=7.0,
            until=lambda o: math.hypot(o.robot.x - goal[0], o.robot.y - goal[1]) < 0.2,
        )
        final = navigator.observation
        true = emulator.state
        navigator.close()
    assert math.hypot(final.robot.x - goal[0], final.robot.y - goal[1]) < 0.2
    assert math.hypot(true.x - goal[0], true.y - goal[1]) < 0.25
    assert all(t.status != "brake" for t in episode.ticks)
    clearance = min(math.hypot(t.state.x - person.x, t.state.y - person.y) for t in episode.ticks)
    assert clearance > person.radius
    assert max(t.state.v for t in episode.ticks) <= KOBUKI_LIMITS.v_max + 0.02
    assert wait_for(lambda: emulator.base_controls[-1] == ZERO)


@pytest.mark.slow
def test_the_emulated_base_stops_at_its_goal_and_stays() -> None:
    # The default goal behaviour tracks v_ref = v_max; the tracked speed tapers to a stop at
    # the goal (docs/safety.md), so the base arrives and holds there instead of driving on.
    goal = (1.0, 0.0)
    emulator = KobukiEmulator()
    with emulated_turtlebot(emulator=emulator, feedback_timeout_s=1.0) as robot:
        navigator = Navigator(robot, task=Task(goal=goal))
        episode = navigator.run(max_time=6.0)
        true = emulator.state
        navigator.close()
    held = [t for t in episode.ticks if t.time >= 4.0]
    assert held
    assert all(math.hypot(t.state.x - goal[0], t.state.y - goal[1]) < 0.3 for t in held)
    assert all(abs(t.state.v) < 0.1 for t in held)
    assert math.hypot(true.x - goal[0], true.y - goal[1]) < 0.3
