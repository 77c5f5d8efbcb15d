"""Human sources: Kalman filter on a noisy walk, stale tracks, UDP JSON datagrams."""

from __future__ import annotations

import json
import math
import socket
import time

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.robots import HumanState
from heyrobot.robots.tracking import (
    ConstantVelocityTracker,
    HumanSource,
    PoseSource,
    ScriptedHumanSource,
    StaticHumanSource,
    TrackerConfig,
    UdpJsonHumanSource,
)


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_kalman_velocity_error_on_noisy_walk() -> None:
    # A person walks a gentle curve at ~1.2 m/s; a tracker reports positions at 20 Hz with
    # 5 cm noise. After one second the filter's velocity error stays small.
    rng = np.random.default_rng(4)
    clock = FakeClock()
    tracker = ConstantVelocityTracker(TrackerConfig(position_std=0.05), clock=clock)
    dt, n = 0.05, 400
    errors = []
    raw_errors = []
    previous = None
    for k in range(n):
        t = k * dt
        heading = 0.3 + 0.1 * t  # slowly turning
        vx, vy = 1.2 * math.cos(heading), 1.2 * math.sin(heading)
        x = sum(1.2 * math.cos(0.3 + 0.1 * s * dt) * dt for s in range(k))
        y = sum(1.2 * math.sin(0.3 + 0.1 * s * dt) * dt for s in range(k))
        mx, my = x + rng.normal(0, 0.05), y + rng.normal(0, 0.05)
        clock.t = 100.0 + t
        tracker.update(1, mx, my, stamp=t)
        (human,) = tracker.humans()
        if previous is not None and t >= 1.0:
            errors.append(math.hypot(human.vx - vx, human.vy - vy))
            raw = ((mx - previous[0]) / dt, (my - previous[1]) / dt)
            raw_errors.append(math.hypot(raw[0] - vx, raw[1] - vy))
        previous = (mx, my)
    rms = math.sqrt(float(np.mean(np.square(errors))))
    raw_rms = math.sqrt(float(np.mean(np.square(raw_errors))))
    assert rms < 0.2
    assert rms < raw_rms / 4  # far better than differencing the measurements


def test_stationary_person_has_near_zero_velocity() -> None:
    # With the default noise model the steady-state velocity std is ~0.12 m/s per axis.
    rng = np.random.default_rng(1)
    clock = FakeClock()
    tracker = ConstantVelocityTracker(clock=clock)
    velocities = []
    for k in range(200):
        clock.t = 100.0 + 0.05 * k
        tracker.update(2, 1.0 + rng.normal(0, 0.05), -2.0 + rng.normal(0, 0.05))
        (human,) = tracker.humans()
        if k >= 40:
            velocities.append((human.vx, human.vy))
    v = np.array(velocities)
    assert float(np.sqrt(np.mean(np.sum(v**2, axis=1)))) < 0.25
    assert float(np.linalg.norm(v.mean(axis=0))) < 0.05
    assert (human.x, human.y) == pytest.approx((1.0, -2.0), abs=0.06)


def test_stale_tracks_are_dropped_and_fresh_ones_extrapolated() -> None:
    clock = FakeClock()
    tracker = ConstantVelocityTracker(TrackerConfig(stale_after_s=0.5), clock=clock)
    for k in range(40):
        clock.t = 100.0 + 0.05 * k
        tracker.update(1, 1.0 * 0.05 * k, 0.0)
        tracker.update(2, 5.0, 5.0)
    clock.t += 0.2
    one, two = tracker.humans()
    assert one.vx == pytest.approx(1.0, abs=0.1)
    assert one.x == pytest.approx(39 * 0.05 + 0.2, abs=0.05)  # extrapolated 0.2 s
    clock.t += 0.4  # 0.6 s since the last measurement
    assert tracker.humans() == ()
    tracker.update(1, 9.0, 9.0)  # a stale id starts a new track
    (fresh,) = tracker.humans()
    assert (fresh.x, fresh.y, fresh.vx, fresh.vy) == (9.0, 9.0, 0.0, 0.0)


def test_tracker_rejects_bad_input() -> None:
    with pytest.raises(ConfigError):
        TrackerConfig(position_std=0.0)
    with pytest.raises(ConfigError):
        ConstantVelocityTracker().update(1, math.nan, 0.0)


def send(address: tuple[str, int], message: object) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        data = message if isinstance(message, bytes) else json.dumps(message).encode()
        sock.sendto(data, address)


def test_udp_json_source_on_localhost() -> None:
    with UdpJsonHumanSource("127.0.0.1", 0) as source:
        assert isinstance(source, HumanSource)
        host, port = source.address
        assert host == "127.0.0.1" and port > 0
        for k in range(10):
            send(
                source.address,
                {
                    "t": 0.05 * k,
                    "humans": [
                        {"id": 1, "x": 0.05 * k, "y": 1.0},
                        {"id": 4, "x": -1.0, "y": 0.0, "radius": 0.4},
                    ],
                },
            )
            time.sleep(0.005)
        send(source.address, b"not json")
        send(source.address, {"humans": [{"id": "x", "x": 0, "y": 0}]})
        deadline = time.monotonic() + 2.0
        while source.datagrams + source.rejected < 12 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert (source.datagrams, source.rejected) == (10, 2)
        one, four = source.humans()
        assert one.id == 1 and four.id == 4
        assert one.vx == pytest.approx(1.0, abs=0.15)  # sender stamps: 5 cm per 50 ms
        assert four.radius == 0.4 and one.radius == 0.3


def test_static_and_scripted_sources() -> None:
    person = HumanState(id=3, x=1.0, y=0.0, vx=0.5, vy=-0.25)
    assert StaticHumanSource([person]).humans() == (person,)
    assert StaticHumanSource().humans() == ()
    clock = FakeClock()
    scripted = ScriptedHumanSource([person], clock=clock)
    clock.t += 2.0
    (moved,) = scripted.humans()
    assert (moved.x, moved.y) == pytest.approx((2.0, -0.5))
    for source in (StaticHumanSource(), scripted):
        assert isinstance(source, HumanSource)
        source.close()


def test_udp_source_also_localises_the_robot() -> None:
    clock = FakeClock()
    config = TrackerConfig(stale_after_s=0.5)
    with UdpJsonHumanSource("127.0.0.1", 0, config=config, clock=clock) as source:
        assert isinstance(source, PoseSource)
        assert source.pose() is None
        send(source.address, {"robot": {"x": 1.5, "y": -0.5, "theta": 0.25}})
        send(source.address, {"robot": {"x": 1.0, "y": 0.0}})  # no theta: rejected
        deadline = time.monotonic() + 2.0
        while source.datagrams + source.rejected < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert (source.datagrams, source.rejected) == (1, 1)
        assert source.pose() == (1.5, -0.5, 0.25)
        assert source.humans() == ()
        clock.t += 0.6
        assert source.pose() is None  # stale
