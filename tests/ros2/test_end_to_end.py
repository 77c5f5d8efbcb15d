"""End to end across processes, over real DDS on loopback: a ROS 2 base (its own process and
participant, cyclonedds only: tests/ros2/sim_base.py, heyrobot's simulator behind the topics)
and ``heyrobot ros2`` in another process, watched from this one.

The robot reaches a goal sent on ``/goal_pose`` without contact; a request on
``/heyrobot/query`` changes its speed as the same request does in simulation; killing the
base makes the node publish zero and report the fault; Ctrl-C ends the node cleanly."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import threading
import time

import pytest

from heyrobot import scenarios
from heyrobot.costs import Behavior, CostLimits
from heyrobot.dynamics import UnicycleLimits
from heyrobot.mpc import MPCConfig
from heyrobot.navigator import Navigator
from heyrobot.robots.ros2 import DdsTransport
from heyrobot.robots.ros2 import _msgs as m
from heyrobot.robots.ros2._cdr import decode, encode
from heyrobot.robots.ros2._convert import header
from heyrobot.robots.ros2._settings import ROS2_LIMITS
from heyrobot.robots.ros2._transport import DEFAULT_QOS, SENSOR_QOS

V_MAX = 1.0
PARAMS = f"""\
heyrobot:
  ros__parameters:
    fixed_frame: odom
    controller_frequency: 10.0
    limits:
      v_max: {V_MAX}
"""
QUERY = "Drive slowly."


class _Lines:
    """A process's output lines with their arrival times, read on a thread."""

    def __init__(self, process: subprocess.Popen[str]) -> None:
        self.lines: list[tuple[float, str]] = []
        self._thread = threading.Thread(target=self._pump, args=(process,), daemon=True)
        self._thread.start()

    def _pump(self, process: subprocess.Popen[str]) -> None:
        assert process.stdout is not None
        for line in process.stdout:
            self.lines.append((time.monotonic(), line.rstrip("\n")))

    def wait_for(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for _, line in self.lines):
                return True
            if not self._thread.is_alive():  # the process closed its output: it is gone
                return any(text in line for _, line in self.lines)
            time.sleep(0.05)
        return False

    def states(self) -> list[dict]:
        return [json.loads(line) for _, line in self.lines if line.startswith('{"t"')]

    def text(self) -> str:
        return "\n".join(line for _, line in self.lines)


def _until(condition, timeout: float, step: float = 0.02) -> float | None:
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        if condition():
            return time.monotonic() - start
        time.sleep(step)
    return None


def _median_moving(states: list[dict]) -> float:
    speeds = sorted(s["v"] for s in states if s["v"] > 0.1)
    return speeds[len(speeds) // 2]


def _v_ref_in_simulation() -> float:
    """What the same request makes of the speed reference in the simulator."""
    robot = scenarios.make("goal", seed=0)
    limits = UnicycleLimits(**{**vars(ROS2_LIMITS), "v_max": V_MAX})
    mpc = MPCConfig(limits=limits)
    cost_limits = CostLimits.from_unicycle(limits, clearance=mpc.robot_radius + mpc.human_radius)
    behavior = Behavior.default("path", limits=cost_limits)  # as the node starts
    with Navigator(robot, mpc=mpc, seed=0, behavior=behavior) as nav:
        result = nav.ask(QUERY).result(timeout=60)
    return float(result.behavior.params["v_ref"])


@pytest.mark.slow
def test_heyrobot_ros2_drives_a_ros2_base_in_another_process(
    tmp_path, dds_env, domain_id, sim_base_script
) -> None:
    params = tmp_path / "params.yaml"
    params.write_text(PARAMS, encoding="utf-8")
    recording = tmp_path / "node.mcap"
    base = subprocess.Popen(
        [*sim_base_script, "--domain", str(domain_id), "--scenario", "goal", "--seconds", "120"],
        env=dds_env,
        stdout=subprocess.PIPE,
        text=True,
    )
    node = subprocess.Popen(
        [sys.executable, "-m", "heyrobot.cli", "ros2", "--params", str(params), "--max-time", "110"]
        + ["--mcap", str(recording)],
        env=dds_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    base_out, node_out = _Lines(base), _Lines(node)
    probe = DdsTransport(domain_id)
    commands: list[tuple[float, float, float]] = []
    status: list[tuple[float, dict]] = []
    answers: list[dict] = []

    def on_cmd(payload: bytes) -> None:
        twist = decode(m.Twist, payload)
        commands.append((time.monotonic(), twist.linear.x, twist.angular.z))

    probe.reader("/cmd_vel", m.Twist, SENSOR_QOS, on_cmd)
    probe.reader(
        "/heyrobot/status",
        m.String,
        SENSOR_QOS,
        lambda p: status.append((time.monotonic(), json.loads(decode(m.String, p).data))),
    )
    probe.reader(
        "/heyrobot/query_result",
        m.String,
        DEFAULT_QOS,
        lambda p: answers.append(json.loads(decode(m.String, p).data)),
    )
    goal_writer = probe.writer("/goal_pose", m.PoseStamped, DEFAULT_QOS)
    query_writer = probe.writer("/heyrobot/query", m.String, DEFAULT_QOS)

    def send_goal(x: float, y: float) -> None:
        pose = m.Pose(position=m.Point(x=x, y=y))
        goal_writer.write(encode(m.PoseStamped(header=header("odom", time.time()), pose=pose)))

    def reached() -> bool:
        return bool(status) and status[-1][1]["task"] == "reached"

    try:
        assert node_out.wait_for("ready:", 60), node_out.text()
        assert _until(lambda: probe.matched(goal_writer) > 0, 10) is not None
        # 1. A goal 4.7 m away, in the room with its six people (and boxes, not in the way).
        send_goal(2.5, 5.5)
        assert _until(lambda: status and status[-1][1]["task"] == "goal", 5) is not None
        to_goal = _until(reached, 60)
        assert to_goal is not None, f"{status[-1][1]}\n{node_out.text()[-1500:]}"
        leg1 = base_out.states()
        assert status[-1][1]["map_segments"] > 0  # the base's latched /map, turned into walls
        pose = status[-1][1]["pose"]
        assert math.hypot(pose[0] - 2.5, pose[1] - 5.5) <= 0.25 + 0.25  # tolerance + braking
        assert not any(s["collision"] for s in leg1)
        min_gap = min(s["gap"] for s in leg1 if s["gap"] is not None)
        assert min_gap > 0.0
        fast = _median_moving(leg1)

        # 2. "Drive slowly." on the query topic, then a goal 3.6 m further on.
        query_writer.write(encode(m.String(data=QUERY)))
        assert _until(lambda: bool(answers), 30) is not None
        assert answers[0]["query"] == QUERY and answers[0]["status"] == "applied", answers
        settled = _until(  # in effect, and the 1 s blend towards it over
            lambda: (
                status[-1][1]["behavior_version"] >= 1 and not status[-1][1]["behavior"]["blending"]
            ),
            5,
        )
        assert settled is not None
        v_ref = status[-1][1]["behavior"]["params"]["v_ref"]
        assert v_ref == pytest.approx(_v_ref_in_simulation(), abs=1e-3), (answers, status[-1])
        assert v_ref < V_MAX
        start = len(base_out.states())
        send_goal(3.5, 9.0)
        assert _until(lambda: status and status[-1][1]["task"] == "goal", 5) is not None
        assert _until(reached, 60) is not None, f"{status[-1][1]}\n{node_out.text()[-1500:]}"
        leg2 = base_out.states()[start:]
        slow = _median_moving(leg2)
        assert slow < fast - 0.1, (slow, v_ref, fast)
        assert not any(s["collision"] for s in leg2)

        # 3. The base dies: zero velocity and the fault, after the 0.5 s odometry timeout.
        send_goal(5.0, 14.0)
        assert _until(lambda: commands and commands[-1][1] > 0.1, 20) is not None
        base.kill()
        killed = time.monotonic()
        base.wait(10)
        zeros = lambda: [t for t, v, w in commands if t > killed and v == 0.0 and w == 0.0]  # noqa: E731
        faults = lambda: [t for t, s in status if t > killed and (s["faults"] or s["halted"])]  # noqa: E731
        assert _until(lambda: zeros() and faults(), 5, 0.005) is not None
        to_zero, to_fault = zeros()[0] - killed, faults()[0] - killed
        assert to_zero < 0.5 + 0.4 and to_fault < 0.5 + 0.4  # the timeout, a tick, a hiccup
        stopped = [(t, v, w) for t, v, w in commands if t > zeros()[0]]
        assert all(v == 0.0 and w == 0.0 for _, v, w in stopped)
        assert node_out.wait_for("fault at", 5)
        assert "no odometry on /odom for more than 0.5 s" in node_out.text()

        # 4. Ctrl-C: the node stops cleanly, zero velocity last.
        node.send_signal(signal.SIGINT)
        assert node.wait(30) == 0, node_out.text()[-2000:]
        assert node_out.wait_for("stopped after", 5)
        assert commands[-1][1:] == (0.0, 0.0)
        print(
            f"\nend to end: goal reached in {to_goal:.1f} s, min gap {min_gap:.2f} m, "
            f"median speed {fast:.2f} -> {slow:.2f} m/s (v_ref {v_ref}), zero "
            f"{1e3 * to_zero:.0f} ms and fault {1e3 * to_fault:.0f} ms after the base was killed"
        )
    finally:
        for process in (base, node):
            if process.poll() is None:
                process.kill()
            process.wait(10)
            if process.stdout is not None:
                process.stdout.close()
        probe.close()
    # The node's own recording opens with the ROS tools.
    from rosbags.highlevel import AnyReader

    with AnyReader([recording]) as reader:
        topics = {c.topic for c in reader.connections}
    assert {"/cmd_vel", "/odom", "/tf", "/heyrobot/query", "/heyrobot/query_result"} <= topics
