"""Turtlebot 2 (Kobuki base) backend: serial protocol, odometry, robot and emulator.

``TurtlebotRobot`` needs the ``serial`` extra (``pip install "heyrobot[serial]"``); the
protocol, odometry and ``KobukiEmulator`` do not. Its serial driver (command resend,
command timeout, bumper/cliff/wheel-drop stop, link watchdog) runs in a process of its own,
out of reach of anything that holds the calling process's GIL.
"""

from heyrobot.robots.turtlebot._emulator import KobukiEmulator
from heyrobot.robots.turtlebot._protocol import frame
from heyrobot.robots.turtlebot._robot import (
    KOBUKI_LIMITS,
    TurtlebotRobot,
    emulated_turtlebot,
)

__all__ = [
    "KOBUKI_LIMITS",
    "KobukiEmulator",
    "TurtlebotRobot",
    "emulated_turtlebot",
    "frame",
]
