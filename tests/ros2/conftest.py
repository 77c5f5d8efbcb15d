"""Fixtures of the ROS 2 tests: DDS on loopback only, a domain of its own per test.

Every test here runs with ``CYCLONEDDS_URI`` set to :func:`heyrobot.robots.ros2.loopback_config`
(the loopback interface, no multicast, unicast discovery of ``127.0.0.1`` only), set before
any participant exists and handed to every subprocess, so nothing is sent off this machine.
Each test gets its own DDS domain, derived from the process id, so tests that run at the same
time (here or in another checkout) do not hear each other.
"""

from __future__ import annotations

import itertools
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from heyrobot.robots.ros2 import loopback_config

HERE = Path(__file__).resolve().parent
_COUNTER = itertools.count()


@pytest.fixture(scope="session", autouse=True)
def _loopback_dds() -> Iterator[None]:
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("CYCLONEDDS_URI", loopback_config())
        patch.delenv("ROS_DOMAIN_ID", raising=False)
        yield


@pytest.fixture
def domain_id() -> int:
    """A DDS domain for this test alone: 10..209, from the process id and a counter."""
    return 10 + (os.getpid() * 17 + next(_COUNTER)) % 200


@pytest.fixture
def dds_env(domain_id: int) -> dict[str, str]:
    """The environment of a subprocess on this test's domain (loopback DDS)."""
    env = dict(os.environ)
    env["CYCLONEDDS_URI"] = loopback_config()
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def sim_base_script() -> list[str]:
    """The command that starts the test ROS 2 base (tests/ros2/sim_base.py)."""
    return [sys.executable, str(HERE / "sim_base.py")]


class FakeBase:
    """A unicycle base behind ROS 2 topics on any transport: it integrates ``/cmd_vel`` and
    publishes ``/odom`` (and ``/people`` when given people) every ``period_s`` on a thread,
    until :meth:`silence` or :meth:`close`. For the unit tests; the end-to-end test's base
    is a process of its own (sim_base.py)."""

    def __init__(self, transport, *, period_s: float = 0.02, frame: str = "odom") -> None:
        import math
        import threading

        from heyrobot.robots.ros2 import _msgs as m
        from heyrobot.robots.ros2._cdr import decode
        from heyrobot.robots.ros2._transport import DEFAULT_QOS, SENSOR_QOS

        self.transport = transport
        self.frame = frame
        self.state = [0.0, 0.0, 0.0]
        self.cmd = (0.0, 0.0)
        self.commands: list[tuple[float, float]] = []
        self.people: list | None = None
        self._odom = transport.writer("/odom", m.Odometry, DEFAULT_QOS)
        self._people = transport.writer("/people", m.People, SENSOR_QOS)
        self._period = period_s
        self._stop = threading.Event()
        self._silent = threading.Event()

        def on_cmd(payload: bytes) -> None:
            twist = decode(m.Twist, payload)
            self.cmd = (twist.linear.x, twist.angular.z)
            self.commands.append(self.cmd)

        transport.reader("/cmd_vel", m.Twist, SENSOR_QOS, on_cmd)
        self._math = math
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def publish_once(self) -> None:
        import time

        from heyrobot.robots import RobotState
        from heyrobot.robots.ros2 import _msgs as m
        from heyrobot.robots.ros2._cdr import encode
        from heyrobot.robots.ros2._convert import header, odometry_out

        x, y, th = self.state
        v, w = self.cmd
        state = RobotState(x=x, y=y, theta=th, v=v, omega=w)
        self._odom.write(encode(odometry_out(state, self.frame, "base_link", time.time())))
        if self.people is not None:
            people = m.People(header=header(self.frame, time.time()), people=tuple(self.people))
            self._people.write(encode(people))

    def _run(self) -> None:
        while not self._stop.wait(self._period):
            v, w = self.cmd
            dt = self._period
            self.state[2] += w * dt
            self.state[0] += v * self._math.cos(self.state[2]) * dt
            self.state[1] += v * self._math.sin(self.state[2]) * dt
            if not self._silent.is_set():
                self.publish_once()

    def silence(self) -> None:
        """Stop publishing (the base process died, say)."""
        self._silent.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


@pytest.fixture
def memory_base():
    """``(bus, base)``: a :class:`FakeBase` on an in-memory bus (no DDS)."""
    from heyrobot.robots.ros2 import MemoryBus

    bus = MemoryBus()
    base = FakeBase(bus.transport())
    yield bus, base
    base.close()


@pytest.fixture
def fake_base_type() -> type[FakeBase]:
    """The :class:`FakeBase` class (to put one on a DDS transport)."""
    return FakeBase
