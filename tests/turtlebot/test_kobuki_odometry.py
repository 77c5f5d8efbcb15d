"""Odometry from 16-bit wheel encoders and the gyro."""

from __future__ import annotations

import math

import pytest

from heyrobot.robots.turtlebot._odometry import Odometry, encoder_delta, wrap_angle
from heyrobot.robots.turtlebot._protocol import TICKS_PER_METER, BasicSensorData, InertialSensorData


def basic(t_ms: int, left: int, right: int) -> BasicSensorData:
    return BasicSensorData(
        timestamp_ms=t_ms & 0xFFFF, left_encoder=left & 0xFFFF, right_encoder=right & 0xFFFF
    )


def gyro(deg: float) -> InertialSensorData:
    cdeg = round(math.degrees(wrap_angle(math.radians(deg))) * 100)
    return InertialSensorData(angle_cdeg=cdeg, angle_rate_cdeg_s=0)


def test_ticks_per_meter_matches_driver_constants() -> None:
    assert TICKS_PER_METER == pytest.approx(11724.4, abs=0.1)


def test_encoder_delta_wraps() -> None:
    assert encoder_delta(65530, 4) == 10
    assert encoder_delta(4, 65530) == -10
    assert encoder_delta(100, 100) == 0
    assert encoder_delta(0, 32767) == 32767
    assert encoder_delta(0, 32768) == -32768


def test_straight_run_through_encoder_wraparound() -> None:
    odo = Odometry()
    start = 65000  # both encoders wrap after ~45 packets
    step = 117  # ticks per 20 ms packet: ~0.5 m/s
    for k in range(101):
        odo.update(basic(65500 + 20 * k, start + step * k, start + step * k), gyro(30.0))
    expected = 100 * step / TICKS_PER_METER
    assert odo.x == pytest.approx(expected, rel=1e-9)
    assert odo.y == pytest.approx(0.0, abs=1e-12)
    assert odo.theta == pytest.approx(0.0, abs=1e-12)  # heading relative to the first gyro reading
    assert odo.v == pytest.approx(step / TICKS_PER_METER / 0.02, rel=1e-9)


def test_reverse_through_wraparound() -> None:
    odo = Odometry()
    for k in range(50):
        odo.update(basic(20 * k, 100 - 50 * k, 100 - 50 * k), gyro(0.0))
    assert odo.x == pytest.approx(-49 * 50 / TICKS_PER_METER)
    assert odo.v < 0.0


def test_quarter_circle_with_gyro_heading_crossing_180_degrees() -> None:
    # Drive a quarter circle of radius 1 m counter-clockwise, starting with the gyro at 135 deg
    # so its reading wraps through +-180 deg on the way.
    odo = Odometry()
    radius, n = 1.0, 400
    half = 0.115
    left = right = 0.0
    for k in range(n + 1):
        phi = 0.5 * math.pi * k / n
        left = (radius - half) * phi * TICKS_PER_METER
        right = (radius + half) * phi * TICKS_PER_METER
        odo.update(basic(20 * k, round(left), round(right)), gyro(135.0 + math.degrees(phi)))
    assert odo.theta == pytest.approx(math.pi / 2, abs=2e-4)
    assert odo.x == pytest.approx(1.0, abs=2e-3)
    assert odo.y == pytest.approx(1.0, abs=2e-3)


def test_heading_from_wheels_when_no_gyro() -> None:
    odo = Odometry()
    ticks = round(0.5 * math.pi * 0.115 * TICKS_PER_METER)  # quarter turn on the spot
    odo.update(basic(0, 0, 0))
    for k in range(1, 11):
        odo.update(basic(20 * k, -(ticks * k // 10), ticks * k // 10))
    assert odo.theta == pytest.approx(math.pi / 2, abs=1e-3)
    assert math.hypot(odo.x, odo.y) == pytest.approx(0.0, abs=1e-9)


def test_reset_to_initial_pose() -> None:
    odo = Odometry()
    odo.reset(2.0, -1.0, math.pi / 2)
    for k in range(11):
        odo.update(basic(20 * k, 1000 * k, 1000 * k), gyro(-10.0))
    assert odo.x == pytest.approx(2.0, abs=1e-12)
    assert odo.y == pytest.approx(-1.0 + 10_000 / TICKS_PER_METER)
    assert odo.theta == pytest.approx(math.pi / 2)
