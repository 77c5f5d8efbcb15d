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
