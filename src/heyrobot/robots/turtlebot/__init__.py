"""Turtlebot 2 (Kobuki base) backend: serial protocol, odometry, robot and emulator."""

from heyrobot.robots.turtlebot._odometry import Odometry, encoder_delta, wrap_angle
from heyrobot.robots.turtlebot._protocol import (
    BAUDRATE,
    TICKS_PER_METER,
    WHEEL_BASE_M,
    PacketFinder,
    base_control_speed_radius,
    decode_commands,
    decode_feedback,
    encode_velocity,
    velocity_from_base_control,
)

__all__ = [
    "BAUDRATE",
    "TICKS_PER_METER",
    "WHEEL_BASE_M",
    "Odometry",
    "PacketFinder",
    "base_control_speed_radius",
    "decode_commands",
    "decode_feedback",
    "encode_velocity",
    "encoder_delta",
    "velocity_from_base_control",
    "wrap_angle",
]
