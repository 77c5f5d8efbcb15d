"""Robot backends and the types they speak.

``RobotInterface`` is the protocol every backend implements and ``Robot`` a base class that
writes its lifecycle once; ``SimRobot`` and ``TurtlebotRobot`` live in their own subpackages
(``heyrobot.robots.sim``, ``heyrobot.robots.turtlebot``). What the robot is asked to do is a
:class:`~heyrobot.task.Task`, given to the controller.
"""

from heyrobot.robots._types import (
    Command,
    HumanState,
    Observation,
    Robot,
    RobotInterface,
    RobotMetadata,
    RobotState,
    robot_metadata,
)

__all__ = [
    "Command",
    "HumanState",
    "Observation",
    "Robot",
    "RobotInterface",
    "RobotMetadata",
    "RobotState",
    "robot_metadata",
]
