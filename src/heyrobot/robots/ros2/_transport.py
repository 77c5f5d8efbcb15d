"""How the ROS 2 backend reaches its peers: the :class:`Transport` protocol, the ROS 2 naming
rules and QoS profiles, and an in-memory bus for unit tests.

A transport moves serialized messages (CDR bytes, see :mod:`heyrobot.robots.ros2._cdr`):
``writer(...).write(payload)`` never blocks on a peer, and ``reader(...)`` calls ``on_data``
with each payload from a thread of the transport's own. The DDS transport is
:class:`~heyrobot.robots.ros2._dds.DdsTransport` (Cyclone DDS, extra ``ros2``);
:class:`MemoryBus` connects transports inside one process, with no DDS at all.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from heyrobot.errors import ConfigError
from heyrobot.robots.ros2._msgs import Message

__all__ = [
    "DEFAULT_QOS",
    "LATCHED_QOS",
    "SENSOR_QOS",
    "MemoryBus",
    "MemoryTransport",
    "QosProfile",
    "Transport",
    "Writer",
    "dds_topic_name",
    "dds_type_name",
]


@dataclass(frozen=True, kw_only=True)
class QosProfile:
    """The QoS policies ROS 2 sets on a topic (the rest stay at their DDS defaults)."""

    reliable: bool = True
    """Reliable (``True``) or best effort."""
    transient_local: bool = False
    """Transient local durability (late joiners get the last ``depth`` messages) or
    volatile."""
    depth: int = 10
    """History: keep the last ``depth`` messages."""

    def __post_init__(self) -> None:
        if not (isinstance(self.depth, int) and 1 <= self.depth <= 1000):
            raise ConfigError(f"QoS depth must be an integer in 1..1000, got {self.depth!r}")


DEFAULT_QOS = QosProfile()
"""ROS 2's default profile (``rmw_qos_profile_default``): reliable, volatile, keep last 10."""
SENSOR_QOS = QosProfile(reliable=False, depth=5)
"""``rmw_qos_profile_sensor_data``: best effort, volatile, keep last 5. A best-effort reader
matches reliable and best-effort publishers alike."""
LATCHED_QOS = QosProfile(transient_local=True, depth=1)
"""What a map server uses for ``/map``: reliable, transient local, keep last 1."""


def dds_topic_name(topic: str) -> str:
    """The DDS topic of a ROS 2 topic: ``/cmd_vel`` -> ``rt/cmd_vel`` (as rmw_cyclonedds).

    Raises:
        ConfigError: If ``topic`` is not an absolute ROS 2 name (``/`` and then letters,
            digits, ``_`` and ``/``, not starting with a digit, no ``//``, no trailing ``/``).
    """
    check_topic_name(topic)
    return "rt" + topic


def check_topic_name(topic: str) -> str:
    """``topic`` if it is a valid absolute ROS 2 topic name.

    Raises:
        ConfigError: If it is not.
    """
    ok = (
        isinstance(topic, str)
        and 2 <= len(topic) <= 200
        and topic.startswith("/")
        and not topic.endswith("/")
        and "//" not in topic
        and all(c.isascii() and (c.isalnum() or c in "_/") for c in topic)
        and all(part and not part[0].isdigit() for part in topic[1:].split("/"))
    )
    if not ok:
        raise ConfigError(
            f"{topic!r} is not an absolute ROS 2 topic name (e.g. /cmd_vel, /heyrobot/status)"
        )
    return topic


def dds_type_name(cls: type[Message]) -> str:
    """The DDS type name ROS 2 uses: ``geometry_msgs/msg/Twist`` ->
    ``geometry_msgs::msg::dds_::Twist_``."""
    package, sub, name = cls.ROS_TYPE.split("/")
    return f"{package}::{sub}::dds_::{name}_"


@runtime_checkable
class Writer(Protocol):
    """Publishes the serialized messages of one topic."""

    def write(self, payload: bytes) -> bool:
        """Send one message; ``False`` if it could not be sent now (never waits on a peer)."""
        ...


@runtime_checkable
class Transport(Protocol):
    """Moves serialized messages between this process and its peers."""

    def writer(self, topic: str, cls: type[Message], qos: QosProfile) -> Writer:
        """A writer for ``topic`` of type ``cls``."""
        ...

    def reader(
        self,
        topic: str,
        cls: type[Message],
        qos: QosProfile,
        on_data: Callable[[bytes], None],
    ) -> None:
        """Call ``on_data(payload)`` for each message on ``topic`` (from a transport thread;
        ``on_data`` must be quick and must not raise)."""
        ...

    def close(self) -> None:
        """Stop delivering and release everything. Safe to call twice."""
        ...


class MemoryBus:
    """Topics inside one process: transports made with :meth:`transport` talk to each
    other with no DDS (unit tests, examples). Delivery is synchronous, in the writer's
    thread; a transient-local topic keeps its last message for late readers."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._readers: dict[str, list[tuple[MemoryTransport, Callable[[bytes], None]]]] = {}
        self._latched: dict[str, bytes] = {}
        self.sent: dict[str, list[bytes]] = {}
        """Every payload written per topic, oldest first (for tests to inspect)."""

    def transport(self) -> MemoryTransport:
        """A new participant on this bus."""
        return MemoryTransport(self)

    def _subscribe(
        self, transport: MemoryTransport, topic: str, qos: QosProfile, fn: Callable[[bytes], None]
    ) -> None:
        with self._lock:
            self._readers.setdefault(topic, []).append((transport, fn))
            latched = self._latched.get(topic) if qos.transient_local else None
        if latched is not None:
            fn(latched)

    def _publish(self, topic: str, qos: QosProfile, payload: bytes) -> None:
        with self._lock:
            self.sent.setdefault(topic, []).append(payload)
            if qos.transient_local:
                self._latched[topic] = payload
            targets = [fn for t, fn in self._readers.get(topic, ()) if not t.closed]
        for fn in targets:
            fn(payload)


class _MemoryWriter:
    def __init__(self, transport: MemoryTransport, topic: str, qos: QosProfile) -> None:
        self._transport = transport
        self._topic = topic
        self._qos = qos

    def write(self, payload: bytes) -> bool:
        if self._transport.closed:
            return False
        self._transport.bus._publish(self._topic, self._qos, payload)
        return True


class MemoryTransport:
    """One participant on a :class:`MemoryBus`."""

    def __init__(self, bus: MemoryBus) -> None:
        self.bus = bus
        self.closed = False

    def writer(self, topic: str, cls: type[Message], qos: QosProfile) -> Writer:
        """A writer for ``topic`` (``cls`` is not checked: the bytes are what travel)."""
        check_topic_name(topic)
        return _MemoryWriter(self, topic, qos)

    def reader(
        self,
        topic: str,
        cls: type[Message],
        qos: QosProfile,
        on_data: Callable[[bytes], None],
    ) -> None:
        """Deliver every later message on ``topic`` (and a latched one) to ``on_data``."""
        check_topic_name(topic)
        self.bus._subscribe(self, topic, qos, on_data)

    def close(self) -> None:
        """Stop delivering."""
        self.closed = True
