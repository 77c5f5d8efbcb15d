"""Ros2Robot: the contract, fail-safe stops, frames, bounded inputs and the task, against a
fake base on the in-memory bus (unit tests) and over real DDS on loopback."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from heyrobot.errors import ConfigError, RobotLinkError
from heyrobot.robots import Command
from heyrobot.robots.ros2 import DdsTransport, Ros2Robot, Ros2Settings, Ros2Topics
from heyrobot.robots.ros2 import _msgs as m
from heyrobot.robots.ros2._cdr import encode
from heyrobot.robots.ros2._convert import header
from heyrobot.robots.ros2._transport import DEFAULT_QOS, LATCHED_QOS, SENSOR_QOS
from heyrobot.testing import check_robot

FAST = Ros2Settings(connect_timeout_s=3.0)


def _robot(bus, settings: Ros2Settings = FAST) -> Ros2Robot:
    return Ros2Robot(settings, transport=bus.transport())


def _goal(bus, x: float, y: float, frame: str = "odom") -> None:
    pose = m.PoseStamped(header=header(frame, 0.0), pose=m.Pose(position=m.Point(x=x, y=y)))
    bus.transport().writer("/goal_pose", m.PoseStamped, DEFAULT_QOS).write(encode(pose))


def test_the_backend_passes_check_robot(memory_base) -> None:
    bus, _ = memory_base
    check_robot(_robot(bus), determinism=False)


def test_reset_without_odometry_is_a_link_error_naming_the_topic() -> None:
    from heyrobot.robots.ros2 import MemoryBus

    robot = Ros2Robot(Ros2Settings(connect_timeout_s=0.3), transport=MemoryBus().transport())
    with robot, pytest.raises(RobotLinkError, match="no odometry on /odom"):
        robot.reset()


def test_without_a_task_zero_is_published_whatever_the_command(memory_base) -> None:
    bus, base = memory_base
    with _robot(bus) as robot:
        obs = robot.reset()
        assert obs.stopped == "waiting for a task" and robot.halted == "waiting for a task"
        robot.step(Command(a=1.0, omega=0.5))
        assert robot.last_command == (0.0, 0.0)
        assert robot.task.kind == "none"


def test_a_goal_is_driven_to_then_held(memory_base) -> None:
    bus, base = memory_base
    with _robot(bus) as robot:
        robot.reset()
        _goal(bus, 0.3, 0.0)
        obs = robot.step(Command(a=0.5, omega=0.0))
        assert robot.task.target == (0.3, 0.0) and robot.task_kind == "goal"
        assert robot.task.kind == "path" and len(robot.task.path) == 2  # the line to it
        for _ in range(60):
            obs = robot.step(Command(a=0.5, omega=0.0))
            if robot.task_kind == "reached":
                break
        assert robot.task_kind == "reached", base.state
        assert math.hypot(base.state[0] - 0.3, base.state[1]) <= FAST.goal_tolerance_m + 0.1
        obs = robot.step(Command(a=0.5, omega=0.0))
        assert obs.stopped == "goal reached" and robot.last_command == (0.0, 0.0)


def test_commands_integrate_acceleration_within_limits_and_windup(memory_base) -> None:
    bus, base = memory_base
    settings = Ros2Settings(connect_timeout_s=3.0)
    with _robot(bus, settings) as robot:
        robot.reset()
        _goal(bus, 50.0, 0.0)
        robot.step(Command.zero())  # the observation with the goal: from now on it drives
        speeds = []
        for _ in range(5):
            robot.step(Command(a=10.0, omega=9.0))
            speeds.append(robot.last_command)
        v, omega = speeds[-1]
        assert omega == settings.limits.omega_max
        # one period of acceleration per tick, never more than WINDUP above the measured speed
        assert speeds[0][0] == pytest.approx(min(10.0 * settings.dt, 0.25))
        assert v <= settings.limits.v_max


def test_stale_odometry_is_a_fault_and_zero_is_published_at_once(memory_base) -> None:
    bus, base = memory_base
    with _robot(bus) as robot:
        robot.reset()
        _goal(bus, 50.0, 0.0)
        for _ in range(5):
            robot.step(Command(a=0.5, omega=0.1))
        assert robot.last_command[0] > 0.0
        base.silence()
        start = time.monotonic()
        obs = robot.step(Command(a=0.5, omega=0.1))
        while not obs.faults and time.monotonic() - start < 3.0:
            obs = robot.step(Command(a=0.5, omega=0.1))
        assert obs.faults[0] == "no odometry on /odom for more than 0.5 s"
        assert robot.last_command == (0.0, 0.0)
        assert base.commands[-1] == (0.0, 0.0)
        assert 0.5 <= time.monotonic() - start < 0.5 + 0.8  # timeout, plus a tick and a hiccup


def test_a_silent_people_feed_is_a_fault_once_it_was_live(memory_base) -> None:
    bus, base = memory_base
    with _robot(bus) as robot:
        obs = robot.reset()
        assert not obs.faults  # no people yet: not a fault
        base.people = [m.Person(name="4", position=m.Point(x=2.0, y=1.0), velocity=m.Point(x=0.1))]
        time.sleep(0.1)
        obs = robot.step(Command.zero())
        assert [h.id for h in obs.humans] == [4] and obs.humans[0].vx == 0.1
        base.people = None
        deadline = time.monotonic() + 3.0
        while not obs.faults and time.monotonic() < deadline:
            obs = robot.step(Command.zero())
        assert obs.faults == ("the people feed on /people is silent for more than 0.5 s",)


def test_a_message_in_another_frame_is_refused_with_both_frames_named(memory_base) -> None:
    bus, base = memory_base
    with _robot(bus) as robot:
        robot.reset()
        _goal(bus, 1.0, 1.0, frame="map")
        obs = robot.step(Command.zero())
        assert robot.task_kind == "none"
        assert robot.rejections["/goal_pose"] == 1
        assert "frame 'map', expected the fixed frame 'odom'" in robot.last_rejection["/goal_pose"]
        base.frame = "map"
        deadline = time.monotonic() + 3.0
        while not obs.faults and time.monotonic() < deadline:
            obs = robot.step(Command.zero())
        assert "refused: odometry in frame 'map'" in obs.faults[0]


def test_garbage_costs_one_counted_rejection_and_the_reader_lives_on(memory_base) -> None:
    bus, base = memory_base
    with _robot(bus) as robot:
        robot.reset()
        writer = bus.transport().writer("/goal_pose", m.PoseStamped, DEFAULT_QOS)
        for junk in (b"", b"\x00\x01\x00\x00\xff\xff\xff\xff", b"\x00\x07\x00\x00" + b"\x00" * 80):
            writer.write(junk)
        nan_goal = m.PoseStamped(
            header=header("odom", 0), pose=m.Pose(position=m.Point(x=math.nan))
        )
        writer.write(encode(nan_goal))
        assert robot.rejections["/goal_pose"] == 4
        _goal(bus, 2.0, 0.0)
        robot.step(Command.zero())
        assert robot.task.goal == (2.0, 0.0)


def test_a_path_is_the_task_and_an_empty_path_cancels_it(memory_base) -> None:
    bus, base = memory_base
    writer = bus.transport().writer("/plan", m.Path, DEFAULT_QOS)
    poses = tuple(
        m.PoseStamped(header=header("odom", 0), pose=m.Pose(position=m.Point(x=x, y=0.5 * x)))
        for x in (1.0, 2.0, 2.0, 3.0)
    )
    with _robot(bus) as robot:
        robot.reset()
        writer.write(encode(m.Path(header=header("odom", 0), poses=poses)))
        robot.step(Command.zero())
        assert robot.task_kind == "path"
        np.testing.assert_allclose(
            robot.task.path, np.array([[1, 0.5], [2, 1], [3, 1.5]])
        )  # duplicate gone
        assert robot.task.goal == (3.0, 1.5)
        writer.write(encode(m.Path(header=header("odom", 0))))
        robot.step(Command.zero())
        assert robot.task_kind == "none"


def test_a_map_becomes_nearby_wall_segments(memory_base) -> None:
    bus, base = memory_base
    grid = np.zeros((40, 40), dtype=np.int8)
    grid[30, :] = 100  # a wall 1.5 m north of the robot (0.05 m cells, origin -1, -1 m)
    msg = m.OccupancyGrid(
        header=header("odom", 0),
        info=m.MapMetaData(
            resolution=0.05, width=40, height=40, origin=m.Pose(position=m.Point(x=-1.0, y=-1.0))
        ),
        data=grid.reshape(-1),
    )
    bus.transport().writer("/map", m.OccupancyGrid, LATCHED_QOS).write(encode(msg))
    with _robot(bus) as robot:  # a late joiner still gets the latched map
        robot.reset()
        deadline = time.monotonic() + 3.0
        obs = robot.step(Command.zero())
        while not len(obs.obstacles) and time.monotonic() < deadline:
            obs = robot.step(Command.zero())
        ys = obs.obstacles[..., 1]
        assert robot.obstacle_count == 4 and len(obs.obstacles) == 4
        assert sorted(set(np.round(ys.reshape(-1), 3))) == [0.5, 0.55]


def test_the_watchdog_stops_a_base_nobody_steps(memory_base) -> None:
    bus, base = memory_base
    with _robot(bus, Ros2Settings(connect_timeout_s=3.0, command_timeout_s=0.2)) as robot:
        robot.reset()
        _goal(bus, 50.0, 0.0)
        for _ in range(3):
            robot.step(Command(a=0.5, omega=0.0))
        assert robot.last_command != (0.0, 0.0)
        time.sleep(0.6)  # the control loop is stuck
        assert robot.last_command == (0.0, 0.0) and base.commands[-1] == (0.0, 0.0)


def test_close_publishes_zero(memory_base) -> None:
    bus, base = memory_base
    robot = _robot(bus)
    robot.reset()
    _goal(bus, 50.0, 0.0)
    robot.step(Command(a=0.5, omega=0.3))
    robot.close()
    assert base.commands[-1] == (0.0, 0.0)
    robot.close()


def test_people_as_a_pose_array_get_ids_and_velocities(memory_base) -> None:
    bus, base = memory_base
    settings = Ros2Settings(connect_timeout_s=3.0, people_type="geometry_msgs/msg/PoseArray")
    writer = bus.transport().writer("/people", m.PoseArray, SENSOR_QOS)
    with _robot(bus, settings) as robot:
        robot.reset()
        ids = []
        for k in range(4):
            poses = (
                m.Pose(position=m.Point(x=1.0 + 0.1 * k, y=2.0)),
                m.Pose(position=m.Point(x=-3.0)),
            )
            writer.write(encode(m.PoseArray(header=header("odom", 0), poses=poses)))
            obs = robot.step(Command.zero())
            ids.append(tuple(h.id for h in obs.humans))
        assert len(set(ids)) == 1  # the same two tracks throughout
        walker = obs.humans[0]
        assert 0.3 < walker.vx < 1.5 and abs(walker.vy) < 0.05 and obs.humans[1].vx == 0.0


def test_settings_refuse_bad_topics_and_values() -> None:
    with pytest.raises(ConfigError, match="topic name"):
        Ros2Topics(odom="odom")
    with pytest.raises(ConfigError, match="fixed_frame"):
        Ros2Settings(fixed_frame="/map")
    with pytest.raises(ConfigError, match="odom_timeout_s"):
        Ros2Settings(odom_timeout_s=math.nan)
    assert Ros2Topics(map="", people="").map == ""


def test_the_backend_passes_check_robot_over_dds(domain_id: int, fake_base_type) -> None:
    base_side = DdsTransport(domain_id)
    base = fake_base_type(base_side)
    try:
        robot = Ros2Robot(FAST, domain_id=domain_id)
        check_robot(robot, determinism=False)
        assert base.commands and base.commands[-1] == (0.0, 0.0)  # close() stopped the base
    finally:
        base.close()
        base_side.close()
