"""ROS 2 backend: a robot that speaks ROS 2 over DDS (Cyclone DDS, extra ``ros2``).

:class:`Ros2Robot` subscribes to odometry, tracked people, a goal or a path and a map, and
publishes velocity commands; :class:`Ros2Node` publishes the navigator's plan, markers and
status and takes requests in natural language from a topic; :func:`episode_to_mcap` and
:class:`McapRecorder` write MCAP files of ROS 2 messages. The messages and their CDR codec
are pure Python: only the DDS transport (:class:`DdsTransport`) imports ``cyclonedds``, when
it is created, and recordings need only ``mcap``. See docs/ros2.md.
"""

from heyrobot.robots.ros2._bench import bench_bridge, bench_maps
from heyrobot.robots.ros2._dds import DdsTransport, domain_from_env, loopback_config
from heyrobot.robots.ros2._mcap import McapRecorder, check_mcap, episode_to_mcap
from heyrobot.robots.ros2._node import Ros2Node
from heyrobot.robots.ros2._robot import Ros2Robot
from heyrobot.robots.ros2._settings import Ros2Settings, Ros2Topics, load_params
from heyrobot.robots.ros2._transport import MemoryBus, QosProfile, Transport

__all__ = [
    "DdsTransport",
    "McapRecorder",
    "MemoryBus",
    "QosProfile",
    "Ros2Node",
    "Ros2Robot",
    "Ros2Settings",
    "Ros2Topics",
    "Transport",
    "bench_bridge",
    "bench_maps",
    "check_mcap",
    "domain_from_env",
    "episode_to_mcap",
    "load_params",
    "loopback_config",
]
