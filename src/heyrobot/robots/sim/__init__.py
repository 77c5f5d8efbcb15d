"""The simulator backend: a 2-D world with walls, a social-force crowd and a camera.

``SimRobot`` implements :class:`heyrobot.robots.RobotInterface`. Worlds are described by a
:class:`Scene` (walls, furniture, crowd groups with their :class:`PedestrianFlow`, the robot's
start and task); the named scenarios of :mod:`heyrobot.scenarios` build ready-made ones. How
people move is a :class:`CrowdModel` handed to :class:`SimConfig` (``social_force``):
:class:`SocialForceParams` (the default) or :class:`PedsimParams` (libpedsim's laws).
"""

from heyrobot.robots.sim._camera import CameraConfig, render_view
from heyrobot.robots.sim._crowd import Crowd, CrowdModel, Leg, PedestrianFlow, SocialForceParams
from heyrobot.robots.sim._flows import RegionFlow, RouteFlow, StreamFlow
from heyrobot.robots.sim._geometry import WallSet, as_segments, box, polygon
from heyrobot.robots.sim._pedsim import PedsimParams
from heyrobot.robots.sim._plot import plot_top_view
from heyrobot.robots.sim._png import encode_png
from heyrobot.robots.sim._robot import ObservationNoise, SimConfig, SimRobot
from heyrobot.robots.sim._scene import CrowdGroup, Scene, SuccessRule

__all__ = [
    "CameraConfig",
    "Crowd",
    "CrowdGroup",
    "CrowdModel",
    "Leg",
    "ObservationNoise",
    "PedestrianFlow",
    "PedsimParams",
    "RegionFlow",
    "RouteFlow",
    "Scene",
    "SimConfig",
    "SimRobot",
    "SocialForceParams",
    "StreamFlow",
    "SuccessRule",
    "WallSet",
    "as_segments",
    "box",
    "encode_png",
    "plot_top_view",
    "polygon",
    "render_view",
]
