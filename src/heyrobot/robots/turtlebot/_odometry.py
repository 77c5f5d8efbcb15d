"""Odometry of the Kobuki base: wheel encoders for distance, the gyro for heading."""

from __future__ import annotations

import math
from collections import deque

from heyrobot.errors import ConfigError
from heyrobot.robots.turtlebot._protocol import (
    TICKS_PER_METER,
    WHEEL_BASE_M,
    BasicSensorData,
    InertialSensorData,
)

__all__ = [
    "Odometry",
    "encoder_delta",
    "timestamp_delta_ms",
    "wrap_angle",
]


def wrap_angle(angle: float) -> float:
    """Wrap an angle [rad] to ``[-pi, pi)``."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def encoder_delta(previous: int, current: int) -> int:
    """Signed tick difference of two uint16 encoder readings, through the wrap-around.

    The shortest way round is taken, as in the reference driver
    (``(short)((current - previous) & 0xffff)``): ``encoder_delta(65530, 4) == 10``.
    """
    diff = (current - previous) & 0xFFFF
    return diff - 0x10000 if diff >= 0x8000 else diff


def timestamp_delta_ms(previous: int, current: int) -> int:
    """Milliseconds between two uint16 firmware timestamps (wraps at 65536)."""
    return encoder_delta(previous, current)


class Odometry:
    """Dead reckoning from Basic Sensor Data and the gyro.

    Distance comes from the mean of both wheels' encoder ticks; heading comes from the gyro
    (relative to its reading at the first update or the last :meth:`reset`), or, when a
    packet carries no gyro data, from the wheel tick difference. Positions integrate with
    the mid-point heading of each interval. The forward speed is the travelled distance over
    the last ``speed_window`` packets divided by the firmware time they span.

    Args:
        ticks_per_meter: Encoder ticks per metre of wheel travel.
        wheel_base: Distance between the wheels [m].
        speed_window: Number of packet intervals the speed estimate averages over.
    """

    def __init__(
        self,
        *,
        ticks_per_meter: float = TICKS_PER_METER,
        wheel_base: float = WHEEL_BASE_M,
        speed_window: int = 5,
    ) -> None:
        if not (ticks_per_meter > 0.0 and wheel_base > 0.0 and speed_window >= 1):
            raise ConfigError(
                "Odometry needs ticks_per_meter > 0, wheel_base > 0 and speed_window >= 1"
            )
        self._ticks_per_meter = ticks_per_meter
        self._wheel_base = wheel_base
        self._window: deque[tuple[int, float]] = deque(maxlen=speed_window + 1)
        self.reset()

    def reset(self, x: float = 0.0, y: float = 0.0, theta: float = 0.0) -> None:
        """Restart at pose ``(x, y, theta)``; the next update re-references encoders and gyro."""
        self.x = x
        self.y = y
        self.theta = wrap_angle(theta)
        self.v = 0.0
        self.omega = 0.0
        self.distance = 0.0
        self._theta0 = self.theta
        self._gyro_offset: float | None = None
        self._last_gyro: float | None = None
        self._last: BasicSensorData | None = None
        self._elapsed_ms = 0
        self._window.clear()

    def set_pose(self, x: float, y: float, theta: float) -> None:
        """Re-anchor the pose (e.g. to an external localisation) without losing the speed.

        Later updates continue from this pose; the gyro heading is re-referenced to it.
        """
        self.x, self.y = x, y
        self.theta = self._theta0 = wrap_angle(theta)
        self._gyro_offset = self._last_gyro

    def update(self, basic: BasicSensorData, inertia: InertialSensorData | None = None) -> None:
        """Advance the pose with one feedback packet."""
        last = self._last
        self._last = basic
        if inertia is not None:
            self.omega = inertia.rate
            self._last_gyro = inertia.heading
        if last is None:
            if inertia is not None:
                self._gyro_offset = inertia.heading
            self._window.append((0, 0.0))
            return
        dl = encoder_delta(last.left_encoder, basic.left_encoder) / self._ticks_per_meter
        dr = encoder_delta(last.right_encoder, basic.right_encoder) / self._ticks_per_meter
        ds = 0.5 * (dl + dr)
        theta_before = self.theta
        if inertia is not None:
            if self._gyro_offset is None:
                self._gyro_offset = inertia.heading - wrap_angle(self.theta - self._theta0)
            theta_after = wrap_angle(self._theta0 + inertia.heading - self._gyro_offset)
        else:
            theta_after = wrap_angle(theta_before + (dr - dl) / self._wheel_base)
        dtheta = wrap_angle(theta_after - theta_before)
        mid = theta_before + 0.5 * dtheta
        self.x += ds * math.cos(mid)
        self.y += ds * math.sin(mid)
        self.theta = theta_after
        self.distance += ds
        dt_ms = timestamp_delta_ms(last.timestamp_ms, basic.timestamp_ms)
        if dt_ms > 0:
            self._elapsed_ms += dt_ms
            self._window.append((self._elapsed_ms, self.distance))
            t0, d0 = self._window[0]
            if self._elapsed_ms > t0:
                self.v = (self.distance - d0) / ((self._elapsed_ms - t0) / 1000.0)
        if inertia is None and dt_ms > 0:
            self.omega = dtheta / (dt_ms / 1000.0)
