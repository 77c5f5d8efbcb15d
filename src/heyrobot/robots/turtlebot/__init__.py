"""Turtlebot 2 (Kobuki base) backend: serial protocol, odometry, robot and emulator.

``TurtlebotRobot`` needs the ``serial`` extra (``pip install "heyrobot[serial]"``); the
protocol, odometry and ``KobukiEmulator`` do not. Its serial driver (command resend,
command timeout, bumper/cliff/wheel-drop stop, link watchdog) runs in a process of its own,
out of reach of anything that holds the calling process's GIL.
"""

from heyrobot.robots.turtlebot._emulator import EmulatorState as EmulatorState
from heyrobot.robots.turtlebot._emulator import KobukiEmulator
from heyrobot.robots.turtlebot._emulator import RecordedCommand as RecordedCommand
from heyrobot.robots.turtlebot._odometry import Odometry as Odometry
from heyrobot.robots.turtlebot._odometry import encoder_delta as encoder_delta
from heyrobot.robots.turtlebot._odometry import wrap_angle as wrap_angle
from heyrobot.robots.turtlebot._protocol import BAUDRATE as BAUDRATE
from heyrobot.robots.turtlebot._protocol import TICKS_PER_METER as TICKS_PER_METER
from heyrobot.robots.turtlebot._protocol import WHEEL_BASE_M as WHEEL_BASE_M
from heyrobot.robots.turtlebot._protocol import BaseControl as BaseControl
from heyrobot.robots.turtlebot._protocol import BasicSensorData as BasicSensorData
from heyrobot.robots.turtlebot._protocol import InertialSensorData as InertialSensorData
from heyrobot.robots.turtlebot._protocol import PacketFinder as PacketFinder
from heyrobot.robots.turtlebot._protocol import (
    base_control_speed_radius as base_control_speed_radius,
)
from heyrobot.robots.turtlebot._protocol import decode_commands as decode_commands
from heyrobot.robots.turtlebot._protocol import decode_feedback as decode_feedback
from heyrobot.robots.turtlebot._protocol import encode_velocity as encode_velocity
from heyrobot.robots.turtlebot._protocol import frame
from heyrobot.robots.turtlebot._protocol import (
    velocity_from_base_control as velocity_from_base_control,
)
from heyrobot.robots.turtlebot._robot import IMAGE_SHAPE as IMAGE_SHAPE
from heyrobot.robots.turtlebot._robot import (
    KOBUKI_LIMITS,
    TurtlebotRobot,
    emulated_turtlebot,
)
from heyrobot.robots.turtlebot._robot import StopReason as StopReason

__all__ = [
    "KOBUKI_LIMITS",
    "KobukiEmulator",
    "TurtlebotRobot",
    "emulated_turtlebot",
    "frame",
]
