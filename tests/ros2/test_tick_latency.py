"""When a ROS 2 tick starts and what runs before its command: a tick answers odometry it has
not answered as soon as it may (not a period later), and the navigator's bookkeeping runs
while the robot waits, after the command is out. In-memory bus (the odometry timing is the
test's own); the DDS path is the end-to-end test's and ``heyrobot bench ros2``'s."""

from __future__ import annotations

import json
import time
from collections.abc import Callable

import numpy as np

from heyrobot.navigator import Navigator, NavigatorConfig, TickFrame
from heyrobot.robots import Command, RobotState
from heyrobot.robots.ros2 import MemoryBus, Ros2Node, Ros2Robot, Ros2Settings
from heyrobot.robots.ros2 import _msgs as m
from heyrobot.robots.ros2._cdr import decode, encode
from heyrobot.robots.ros2._convert import odometry_out
from heyrobot.robots.ros2._transport import DEFAULT_QOS


def _odometry(bus: MemoryBus) -> Callable[[float], None]:
    writer = bus.transport().writer("/odom", m.Odometry, DEFAULT_QOS)

    def send(x: float) -> None:
        state = RobotState(x=x, y=0.0, theta=0.0, v=0.0)
        writer.write(encode(odometry_out(state, "odom", "base_link", time.time())))

    return send


def test_odometry_that_came_before_the_early_bound_is_answered_at_once() -> None:
    # Odometry at about the control rate, one message early (it arrived while the tick was
    # not yet due). It must be answered at 0.9 dt, not left waiting until 1.25 dt for a
    # message that is not coming (the 80-90 ms p99 of heyrobot bench ros2).
    bus = MemoryBus()
    send = _odometry(bus)
    settings = Ros2Settings(control_rate_hz=5.0, connect_timeout_s=3.0)  # dt = 0.2 s
    dt = settings.dt
    with Ros2Robot(settings, transport=bus.transport()) as robot:
        send(0.0)
        time.sleep(0.6 * dt)  # the stream's period, seen by the robot: a slow stream
        first = robot.reset()
        time.sleep(0.15 * dt)
        send(1.0)  # arrives 0.15 dt after the tick: before the 0.9 dt bound
        started = time.monotonic()
        obs = robot.step(Command.zero())
        waited = time.monotonic() - started
    assert obs.robot.x == 1.0  # the message the tick answered
    assert obs.faults == ()
    # 0.9 dt after the previous tick (minus the 0.15 dt already gone), not 1.25 dt.
    assert waited < (1.25 - 0.15) * dt - 0.02, waited
    assert obs.time - first.time < 1.1 * dt, obs.time - first.time


def test_without_new_odometry_the_tick_comes_at_the_late_bound() -> None:
    bus = MemoryBus()
    send = _odometry(bus)
    settings = Ros2Settings(control_rate_hz=10.0, connect_timeout_s=3.0)
    with Ros2Robot(settings, transport=bus.transport()) as robot:
        send(0.0)
        first = robot.reset()
        obs = robot.step(Command.zero())  # nothing new: the period and a quarter
    gap = obs.time - first.time
    assert 1.25 * settings.dt - 1e-3 <= gap < 1.25 * settings.dt + 0.1, gap
    assert obs.faults == ()  # 0.125 s old: not yet the 0.5 s silence fault


def test_fast_odometry_ticks_at_the_control_rate_on_fresh_messages(memory_base) -> None:
    # FakeBase publishes at 50 Hz; with a 10 Hz control rate a tick waits for a message that
    # came after 0.9 dt (not the one already there), so ticks stay about a period apart.
    bus, _base = memory_base
    settings = Ros2Settings(connect_timeout_s=3.0)
    with Ros2Robot(settings, transport=bus.transport()) as robot:
        times = [robot.reset().time]
        for _ in range(8):
            times.append(robot.step(Command.zero()).time)
    gaps = np.diff(times)
    assert np.all(gaps >= 0.9 * settings.dt - 1e-3), gaps
    assert 0.9 * settings.dt <= float(np.median(gaps)) < 1.25 * settings.dt, gaps


class _Probe:
    """A recorder that notes, per tick, how long after its command was published it was
    called, and whether the robot was waiting for its next tick then."""

    def __init__(self, robot: Ros2Robot) -> None:
        self.robot = robot
        self.after_command_s: list[float] = []

    def start(self, scene: object) -> None:
        pass

    def tick(self, frame: TickFrame) -> None:
        sent_at, v, omega = self.robot.published[-1]
        assert (v, omega) == self.robot.last_command
        self.after_command_s.append(time.monotonic() - sent_at)

    def query(self, *args: object) -> None:
        pass

    def image(self, *args: object) -> None:
        pass

    def close(self) -> None:
        pass


def test_the_navigator_records_the_tick_after_its_command_and_before_the_wait(
    memory_base,
) -> None:
    bus, _base = memory_base
    settings = Ros2Settings(connect_timeout_s=3.0)
    robot = Ros2Robot(settings, transport=bus.transport())
    probe = _Probe(robot)
    with Navigator(robot, config=NavigatorConfig(clock="wall"), recorder=probe) as nav:
        for _ in range(6):
            nav.step()
        ticks = nav.episode().ticks
    assert len(probe.after_command_s) == 6
    # Called right after the command went out (not a period later, after the wait).
    assert max(probe.after_command_s) < 0.5 * settings.dt, probe.after_command_s
    # Then the tick's own time excludes the wait for the next one.
    assert all(t.tick_time_s < 0.5 * settings.dt for t in ticks), [t.tick_time_s for t in ticks]


def test_the_node_publishes_each_tick_while_the_loop_waits_for_the_next(memory_base) -> None:
    # The frame of a tick is published in the wait that follows its command, so when the
    # next tick starts, the newest status is that tick's (not the one before, as when
    # publishing waited for the next command).
    bus, _base = memory_base
    settings = Ros2Settings(connect_timeout_s=3.0)
    robot = Ros2Robot(settings, transport=bus.transport())
    statuses: list[float] = []

    def on_status(payload: bytes) -> None:
        statuses.append(json.loads(decode(m.String, payload).data)["time"])

    bus.transport().reader("/heyrobot/status", m.String, DEFAULT_QOS, on_status)
    node = Ros2Node(robot)
    newest = []
    with Navigator(robot, config=NavigatorConfig(clock="wall"), recorder=node) as nav:
        node.bind(nav)
        for _ in range(5):
            record = nav.step()
            newest.append((round(record.time, 3), statuses[-1] if statuses else None))
    # (The first tick may come at once, the solver's build having made it late.)
    assert all(mine == published for mine, published in newest[1:]), newest
    assert node.publish_errors == 0
