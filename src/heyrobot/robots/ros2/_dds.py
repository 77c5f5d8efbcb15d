"""The DDS transport: Eclipse Cyclone DDS (the ``cyclonedds`` package, extra ``ros2``).

ROS 2 talks DDS, and DDS implementations interoperate on the wire (RTPS), so a Cyclone DDS
participant that follows the ROS 2 conventions is a ROS 2 participant: topic ``/cmd_vel``
is DDS topic ``rt/cmd_vel``, type ``geometry_msgs/msg/Twist`` is
``geometry_msgs::msg::dds_::Twist_``, data is plain CDR (XCDR1, data representation 0), and
the QoS are the profiles of :mod:`heyrobot.robots.ros2._transport`.

The DDS types are generated from the message classes (:func:`dds_type`), so their names,
fields and XTypes type information are those of ROS 2; the bytes are not produced by
cyclonedds' own serializer but by :func:`~heyrobot.robots.ros2._cdr.encode`, and incoming
bytes reach the backend raw, to be parsed by the bounded
:func:`~heyrobot.robots.ros2._cdr.decode`. A single reader thread waits on all readers;
writers are reliable with no blocking time, so a write never waits for a slow peer (it
fails and is counted instead).
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable
from typing import Any

from heyrobot.errors import ConfigError, MissingExtraError, RobotError
from heyrobot.robots.ros2._cdr import _per_class, field_specs
from heyrobot.robots.ros2._msgs import BOOL, F32, F64, I8, I32, STRING, U8, U32, Arr, Message, Seq
from heyrobot.robots.ros2._transport import QosProfile, dds_topic_name, dds_type_name

__all__ = ["MAX_DOMAIN_ID", "DdsTransport", "dds_type", "domain_from_env", "loopback_config"]

logger = logging.getLogger(__name__)

MAX_DOMAIN_ID = 232
"""The largest DDS domain id the standard port mapping allows (ROS 2 uses 0..101 and
215..232 on Linux)."""
_TAKE_BATCH = 32
"""Samples taken per reader per wake-up (the reader keeps at most its QoS depth)."""
_WAIT_S = 0.1
"""Longest wait of the reader thread before it checks for close."""


def loopback_config(*, max_participants: int = 30) -> str:
    """A Cyclone DDS configuration that keeps all traffic on this machine's loopback.

    Set it as ``CYCLONEDDS_URI`` (Cyclone reads inline XML there) before the first
    participant is created: the loopback interface only, no multicast, and unicast
    discovery of the peers on ``127.0.0.1`` (participant indices ``0..max_participants``
    are probed).
    """
    return (
        "<CycloneDDS><Domain Id='any'><General><Interfaces>"
        "<NetworkInterface name='lo'/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        f"<MaxAutoParticipantIndex>{int(max_participants)}</MaxAutoParticipantIndex>"
        "<Peers><Peer address='127.0.0.1'/></Peers></Discovery>"
        "</Domain></CycloneDDS>"
    )


def domain_from_env(default: int = 0) -> int:
    """The domain id from ``ROS_DOMAIN_ID`` (as ROS 2 reads it), else ``default``.

    Raises:
        ConfigError: If ``ROS_DOMAIN_ID`` is set but not an integer in ``0..232``.
    """
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not raw:
        return check_domain_id(default)
    try:
        value = int(raw)
    except ValueError:
        raise ConfigError(f"ROS_DOMAIN_ID must be an integer, got {raw!r}") from None
    return check_domain_id(value)


def check_domain_id(value: int) -> int:
    """``value`` if it is a valid domain id (``0..232``).

    Raises:
        ConfigError: If it is not.
    """
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_DOMAIN_ID:
        raise ConfigError(
            f"the DDS domain id must be an integer in 0..{MAX_DOMAIN_ID}, got {value!r}"
        )
    return value


def _cyclonedds() -> Any:
    try:
        import cyclonedds.core
        import cyclonedds.domain
        import cyclonedds.idl
        import cyclonedds.idl.types
        import cyclonedds.pub
        import cyclonedds.qos
        import cyclonedds.sub
        import cyclonedds.topic
        import cyclonedds.util
    except ImportError as exc:
        raise MissingExtraError(
            'the ROS 2 backend needs Cyclone DDS: pip install "heyrobot[ros2]"'
        ) from exc
    return cyclonedds


class _Raw:
    """What a reader hands over: the sample's CDR bytes, not parsed yet."""

    __slots__ = ("payload", "sample_info")

    def __init__(self, payload: bytes) -> None:
        self.payload = payload
        self.sample_info: object = None


def _idl_kind(dds: Any, kind: Any) -> Any:
    types = dds.idl.types
    primitives = {
        F64: types.float64,
        F32: types.float32,
        I32: types.int32,
        U32: types.uint32,
        I8: types.int8,
        U8: types.uint8,
        BOOL: bool,
        STRING: str,
    }
    if isinstance(kind, Seq):
        return types.sequence[_idl_kind(dds, kind.of)]
    if isinstance(kind, Arr):
        return types.array[_idl_kind(dds, kind.of), kind.length]
    if isinstance(kind, type) and issubclass(kind, Message):
        return dds_type(kind)
    return primitives[kind]


def _serialize(
    self: Any, buffer: Any = None, endianness: Any = None, use_version_2: Any = None
) -> bytes:
    payload: bytes = self._heyrobot_payload
    return payload


def _deserialize(cls: Any, data: bytes, has_header: bool = True, use_version_2: Any = None) -> _Raw:
    return _Raw(bytes(data))


@_per_class
def dds_type(cls: type[Message]) -> Any:
    """The Cyclone DDS type of a message class: ROS 2's type name and fields, whose
    serialization is the codec's (``serialize`` returns the bytes handed to the writer,
    ``deserialize`` returns the raw bytes).

    Raises:
        MissingExtraError: If cyclonedds is not installed.
    """
    dds = _cyclonedds()
    fields = {spec.name: _idl_kind(dds, spec.kind) for spec in field_specs(cls)}
    name = cls.ROS_TYPE.rsplit("/", 1)[1] + "_"
    idl_type = dds.idl.make_idl_struct(name, dds_type_name(cls), fields)
    idl_type.serialize = _serialize
    idl_type.deserialize = classmethod(_deserialize)
    return idl_type


def _qos(dds: Any, qos: QosProfile) -> Any:
    policy = dds.qos.Policy
    reliability = (
        policy.Reliability.Reliable(max_blocking_time=0)
        if qos.reliable
        else policy.Reliability.BestEffort
    )
    durability = (
        policy.Durability.TransientLocal if qos.transient_local else policy.Durability.Volatile
    )
    return dds.qos.Qos(
        reliability,
        durability,
        policy.History.KeepLast(qos.depth),
        policy.DataRepresentation(use_cdrv0_representation=True),
    )


class _DdsWriter:
    def __init__(self, transport: DdsTransport, writer: Any, idl_type: Any, topic: str) -> None:
        self._transport = transport
        self._writer = writer
        self._type = idl_type
        self._topic = topic
        self.failures = 0

    def write(self, payload: bytes) -> bool:
        if self._transport.closed:
            return False
        sample = object.__new__(self._type)
        sample._heyrobot_payload = payload
        try:
            self._writer.write(sample)
        except Exception as exc:  # DDSException: a full history with no blocking time
            self.failures += 1
            if self.failures in (1, 10, 100, 1000):
                logger.warning(
                    "write on %s failed (%d so far): %s", self._topic, self.failures, exc
                )
            return False
        return True

    def wait_for_acks(self, timeout_s: float) -> bool:
        dds = _cyclonedds()
        try:
            return bool(self._writer.wait_for_acks(dds.util.duration(seconds=timeout_s)))
        except Exception:
            return False


class DdsTransport:
    """One DDS participant on ``domain_id``, ROS 2 style (see the module docs).

    Readers are served by one thread started by the first :meth:`reader`; each reader's
    ``on_data`` is called there with the raw CDR bytes of each sample (an exception from it
    is logged and counted in :attr:`callback_errors`, never fatal to the thread).

    Args:
        domain_id: The DDS domain (``ROS_DOMAIN_ID``), 0..232.

    Raises:
        MissingExtraError: If cyclonedds is not installed.
        RobotError: If the participant cannot be created.
        ConfigError: For an invalid domain id.
    """

    def __init__(self, domain_id: int) -> None:
        check_domain_id(domain_id)
        dds = _cyclonedds()
        self._dds = dds
        self.domain_id = domain_id
        try:
            self._participant = dds.domain.DomainParticipant(domain_id)
            self._waitset = dds.core.WaitSet(self._participant)
            self._guard = dds.core.GuardCondition(self._participant)
            self._waitset.attach(self._guard)
        except Exception as exc:
            raise RobotError(
                f"cannot create a DDS participant on domain {domain_id}: {exc}"
            ) from exc
        self._topics: dict[str, Any] = {}
        self._readers: list[tuple[Any, Any, Callable[[bytes], None], str]] = []
        self._writers: list[_DdsWriter] = []
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self.closed = False
        self.callback_errors = 0
        """Exceptions raised by ``on_data`` callbacks (each logged)."""

    def _topic(self, topic: str, cls: type[Message]) -> Any:
        name = dds_topic_name(topic)
        known = self._topics.get(name)
        if known is not None:
            return known
        try:
            created = self._dds.topic.Topic(self._participant, name, dds_type(cls))
        except Exception as exc:
            raise RobotError(f"cannot create the DDS topic {name}: {exc}") from exc
        self._topics[name] = created
        return created

    def writer(self, topic: str, cls: type[Message], qos: QosProfile) -> _DdsWriter:
        """A writer on ``topic`` with the ROS 2 QoS ``qos``."""
        dds = self._dds
        try:
            writer = dds.pub.DataWriter(
                self._participant, self._topic(topic, cls), qos=_qos(dds, qos)
            )
        except RobotError:
            raise
        except Exception as exc:
            raise RobotError(f"cannot create a DDS writer on {topic}: {exc}") from exc
        wrapped = _DdsWriter(self, writer, dds_type(cls), topic)
        self._writers.append(wrapped)
        return wrapped

    def reader(
        self,
        topic: str,
        cls: type[Message],
        qos: QosProfile,
        on_data: Callable[[bytes], None],
    ) -> None:
        """Subscribe ``on_data`` to ``topic`` (raw CDR bytes, from the reader thread)."""
        dds = self._dds
        try:
            reader = dds.sub.DataReader(
                self._participant, self._topic(topic, cls), qos=_qos(dds, qos)
            )
            condition = dds.core.ReadCondition(
                reader,
                dds.core.SampleState.Any | dds.core.ViewState.Any | dds.core.InstanceState.Any,
            )
        except RobotError:
            raise
        except Exception as exc:
            raise RobotError(f"cannot create a DDS reader on {topic}: {exc}") from exc
        with self._lock:
            self._waitset.attach(condition)
            self._readers.append((reader, condition, on_data, topic))
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._run, name="heyrobot-dds-reader", daemon=True
                )
                self._thread.start()

    def matched(self, writer: _DdsWriter) -> int:
        """How many readers a writer has matched (for tests and status lines)."""
        try:
            return len(writer._writer.get_matched_subscriptions())
        except Exception:
            return 0

    def _is_closed(self) -> bool:
        return self.closed

    def _run(self) -> None:
        duration = self._dds.util.duration(seconds=_WAIT_S)
        while not self.closed:
            try:
                self._waitset.wait(duration)
            except Exception:  # pragma: no cover - the waitset is gone: closing
                if self._is_closed():
                    return
                time.sleep(_WAIT_S)
            with self._lock:
                readers = list(self._readers)
            for reader, condition, on_data, topic in readers:
                if self._is_closed():
                    return
                try:
                    samples = reader.take(N=_TAKE_BATCH, condition=condition)
                except Exception as exc:
                    self.callback_errors += 1
                    logger.warning("taking samples on %s failed: %s", topic, exc)
                    continue
                for sample in samples:
                    payload = getattr(sample, "payload", None)
                    if payload is None:  # an invalid sample (a writer went away)
                        continue
                    try:
                        on_data(payload)
                    except Exception:
                        self.callback_errors += 1
                        logger.exception("the handler of %s failed", topic)

    def close(self) -> None:
        """Stop the reader thread and delete the participant. Safe to call twice."""
        if self.closed:
            return
        self.closed = True
        try:
            self._guard.set(True)
        except Exception:  # pragma: no cover
            pass
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)
        self._readers.clear()
        self._writers.clear()
        self._topics.clear()
        participant, self._participant = self._participant, None
        del participant  # the C participant (and everything in it) goes with the last reference
