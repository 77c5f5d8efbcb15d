"""ROS 2 backend: a robot that speaks ROS 2 over DDS (Cyclone DDS, extra ``ros2``).

:class:`Ros2Robot` subscribes to odometry, tracked people, a goal or a path and a map, and
publishes velocity commands; :class:`Ros2Node` publishes the navigator's plan, markers and
status and takes requests in natural language from a topic. The messages
(:mod:`heyrobot.robots.ros2._msgs`) and their CDR codec (:mod:`heyrobot.robots.ros2._cdr`)
are pure Python: only the DDS transport (:class:`DdsTransport`) imports ``cyclonedds``,
when it is created. See docs/ros2.md.
"""

from heyrobot.robots.ros2._cdr import DecodeLimits as DecodeLimits
from heyrobot.robots.ros2._cdr import decode as decode
from heyrobot.robots.ros2._cdr import encode as encode
from heyrobot.robots.ros2._cdr import schema_text as schema_text
from heyrobot.robots.ros2._dds import DdsTransport, domain_from_env, loopback_config
from heyrobot.robots.ros2._node import Ros2Node
from heyrobot.robots.ros2._robot import IMAGE_SHAPE as IMAGE_SHAPE
from heyrobot.robots.ros2._robot import Ros2Robot
from heyrobot.robots.ros2._settings import PeopleType as PeopleType
from heyrobot.robots.ros2._settings import Ros2Settings, Ros2Topics, load_params
from heyrobot.robots.ros2._transport import DEFAULT_QOS as DEFAULT_QOS
from heyrobot.robots.ros2._transport import LATCHED_QOS as LATCHED_QOS
from heyrobot.robots.ros2._transport import SENSOR_QOS as SENSOR_QOS
from heyrobot.robots.ros2._transport import MemoryBus, QosProfile, Transport

__all__ = [
    "DdsTransport",
    "MemoryBus",
    "QosProfile",
    "Ros2Node",
    "Ros2Robot",
    "Ros2Settings",
    "Ros2Topics",
    "Transport",
    "domain_from_env",
    "load_params",
    "loopback_config",
]
