"""The bytes of every ROS 2 message heyrobot sends or reads, against rosbags' CDR serializer
(code nobody here wrote, shipping the standard ROS 2 message definitions), both ways; and the
bounds of the decoder against hostile bytes."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from heyrobot.errors import CdrError
from heyrobot.robots.ros2 import _msgs as m
from heyrobot.robots.ros2._cdr import DecodeLimits, decode, encode, field_specs, schema_text
from heyrobot.robots.ros2._transport import dds_topic_name, dds_type_name

# people_msgs is not a standard package, so rosbags does not ship it: its definitions as
# ros-perception/people has them (Person.msg, People.msg).
PEOPLE_MSGS = {
    "people_msgs/msg/Person": (
        "string name\ngeometry_msgs/Point position\ngeometry_msgs/Point velocity\n"
        "float64 reliability\nstring[] tagnames\nstring[] tags\n"
    ),
    "people_msgs/msg/People": "std_msgs/Header header\npeople_msgs/Person[] people\n",
}


def _store(store: Stores):
    ts = get_typestore(store)
    for name, text in PEOPLE_MSGS.items():
        ts.register(get_types_from_msg(text, name))
    return ts


STORES = {"humble": _store(Stores.ROS2_HUMBLE), "jazzy": _store(Stores.ROS2_JAZZY)}


def _header(frame: str = "odom") -> m.Header:
    return m.Header(stamp=m.Time(sec=1_700_000_123, nanosec=456_789_012), frame_id=frame)


def _pose(x: float, y: float) -> m.Pose:
    return m.Pose(position=m.Point(x=x, y=y, z=0.25), orientation=m.Quaternion(z=0.6, w=0.8))


SAMPLES: list[m.Message] = [
    m.Twist(linear=m.Vector3(x=0.5, y=-0.1, z=0.0), angular=m.Vector3(z=-0.75)),
    m.TwistStamped(header=_header("base_link"), twist=m.Twist(linear=m.Vector3(x=1.25))),
    m.Odometry(
        header=_header(),
        child_frame_id="base_link",
        pose=m.PoseWithCovariance(pose=_pose(1.5, -2.0), covariance=np.arange(36.0) / 7),
        twist=m.TwistWithCovariance(
            twist=m.Twist(linear=m.Vector3(x=0.4), angular=m.Vector3(z=0.2)),
            covariance=np.linspace(-1, 1, 36),
        ),
    ),
    m.PoseStamped(header=_header("map"), pose=_pose(3.0, 4.0)),
    m.PoseArray(header=_header(), poses=(_pose(1, 2), _pose(-3, 4.5), _pose(0, 0))),
    m.Path(
        header=_header(),
        poses=tuple(m.PoseStamped(header=_header(), pose=_pose(0.1 * k, k)) for k in range(5)),
    ),
    m.Path(header=_header()),
    m.OccupancyGrid(
        header=_header("map"),
        info=m.MapMetaData(
            map_load_time=m.Time(sec=5, nanosec=6),
            resolution=0.05,
            width=4,
            height=3,
            origin=_pose(-1.0, -2.0),
        ),
        data=np.array([0, 100, -1, 0, 0, 50, 65, 100, -1, -1, 0, 1], dtype=np.int8),
    ),
    m.People(
        header=_header(),
        people=(
            m.Person(
                name="7",
                position=m.Point(x=1.0, y=2.0),
                velocity=m.Point(x=-0.5, y=0.25),
                reliability=0.9,
                tagnames=("gender",),
                tags=("unknown",),
            ),
            m.Person(name="héloïse", position=m.Point(x=-3.0), reliability=0.5),
        ),
    ),
    m.Marker(
        header=_header(),
        ns="heyrobot",
        id=3,
        type=m.Marker.LINE_STRIP,
        pose=_pose(0, 0),
        scale=m.Vector3(x=0.05),
        color=m.ColorRGBA(r=1.0, g=0.5, b=0.25, a=0.75),
        lifetime=m.Duration(sec=1, nanosec=500),
        frame_locked=True,
        points=(m.Point(x=1.0), m.Point(y=2.0), m.Point(x=3.0, y=3.0)),
        colors=(m.ColorRGBA(r=1.0, a=1.0),),
        text="plan",
        mesh_use_embedded_materials=True,
    ),
    m.MarkerArray(
        markers=(
            m.Marker(header=_header(), action=m.Marker.DELETEALL),
            m.Marker(header=_header(), id=1, type=m.Marker.CYLINDER, pose=_pose(1, 1)),
        )
    ),
    m.TFMessage(
        transforms=(
            m.TransformStamped(
                header=_header(),
                child_frame_id="base_link",
                transform=m.Transform(
                    translation=m.Vector3(x=1.0, y=2.0), rotation=m.Quaternion(z=0.6, w=0.8)
                ),
            ),
        )
    ),
    m.String(data="Drive slowly, please. Ünïcode too."),
    m.String(data=""),
]
IDS = [f"{type(s).__name__}-{k}" for k, s in enumerate(SAMPLES)]


def _to_rosbags(ts, msg: m.Message):
    cls = ts.types[msg.ROS_TYPE]
    args = {}
    for spec in field_specs(type(msg)):
        value = getattr(msg, spec.name)
        if isinstance(value, m.Message):
            value = _to_rosbags(ts, value)
        elif isinstance(value, tuple):
            value = [_to_rosbags(ts, v) if isinstance(v, m.Message) else v for v in value]
        args[spec.name] = value
    return cls(**args)


@pytest.mark.parametrize("store", sorted(STORES))
@pytest.mark.parametrize("msg", SAMPLES, ids=IDS)
def test_heyrobots_bytes_are_rosbags_bytes_both_ways(store: str, msg: m.Message) -> None:
    ts = STORES[store]
    ours = encode(msg)
    theirs = ts.serialize_cdr(_to_rosbags(ts, msg), msg.ROS_TYPE).tobytes()
    assert ours == theirs
    # rosbags reads our bytes back into the same message...
    again = ts.serialize_cdr(ts.deserialize_cdr(ours, msg.ROS_TYPE), msg.ROS_TYPE).tobytes()
    assert again == ours
    # ...and we read theirs, little- and big-endian alike.
    assert encode(decode(type(msg), theirs)) == ours
    big = ts.serialize_cdr(_to_rosbags(ts, msg), msg.ROS_TYPE, little_endian=False).tobytes()
    assert big[:2] == b"\x00\x00"
    assert encode(decode(type(msg), big)) == ours


def test_every_wire_type_is_checked_above() -> None:
    sent_or_read = {
        cls
        for cls in vars(m).values()
        if isinstance(cls, type) and issubclass(cls, m.Message) and cls is not m.Message
    }
    nested = {
        m.Time, m.Duration, m.Header, m.Vector3, m.Point, m.Quaternion, m.Pose,
        m.PoseWithCovariance, m.TwistWithCovariance, m.MapMetaData, m.ColorRGBA,
        m.CompressedImage, m.UVCoordinate, m.MeshFile, m.Person, m.Transform,
        m.TransformStamped,
    }  # fmt: skip
    assert sent_or_read - nested == {type(s) for s in SAMPLES}


@pytest.mark.parametrize("msg", SAMPLES, ids=IDS)
def test_the_mcap_schema_text_defines_the_same_fields_as_rosbags(msg: m.Message) -> None:
    """Our ros2msg text, parsed by rosbags, gives the fields of its standard definitions."""
    text = schema_text(type(msg))
    parsed = get_types_from_msg(text.split("=" * 80)[0], msg.ROS_TYPE)
    ts = STORES["jazzy"]
    standard = ts.fielddefs[msg.ROS_TYPE][1]
    assert [name for name, _ in parsed[msg.ROS_TYPE][1]] == [name for name, _ in standard]


def test_ros2_naming_rules() -> None:
    assert dds_topic_name("/cmd_vel") == "rt/cmd_vel"
    assert dds_topic_name("/heyrobot/query") == "rt/heyrobot/query"
    assert dds_type_name(m.Twist) == "geometry_msgs::msg::dds_::Twist_"
    assert dds_type_name(m.People) == "people_msgs::msg::dds_::People_"


# ---- hostile bytes --------------------------------------------------------------------------
def test_a_message_larger_than_the_limit_is_refused_before_parsing() -> None:
    data = encode(m.String(data="x" * 2000))
    with pytest.raises(CdrError, match="bytes"):
        decode(m.String, data, DecodeLimits(max_bytes=1000))


def test_a_claimed_sequence_longer_than_the_message_is_refused() -> None:
    # A Path header, then a sequence length of 2**31 poses and nothing after it.
    data = bytearray(encode(m.Path(header=_header())))
    data[-4:] = struct.pack("<I", 2**31)
    with pytest.raises(CdrError, match="sequence"):
        decode(m.Path, bytes(data))


def test_a_sequence_beyond_the_limit_is_refused() -> None:
    data = encode(m.PoseArray(poses=tuple(_pose(k, k) for k in range(20))))
    with pytest.raises(CdrError, match="at most 10"):
        decode(m.PoseArray, data, DecodeLimits(max_sequence=10))


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        (b"\x00\x01\x00\x00" + struct.pack("<I", 3) + b"abc", "NUL"),
        (b"\x00\x01\x00\x00" + struct.pack("<I", 3) + b"\xff\xfe\x00", "UTF-8"),
        (b"\x00\x01\x00\x00" + struct.pack("<I", 0), "string of 0"),
        (b"\x00\x01\x00\x00" + struct.pack("<I", 100) + b"ab\x00", "truncated"),
        (b"\x00\x07\x00\x00" + struct.pack("<I", 1) + b"\x00", "encapsulation"),
        (b"\x00\x01", "shorter"),
    ],
)
def test_malformed_strings_and_headers_are_one_error(payload: bytes, match: str) -> None:
    with pytest.raises(CdrError, match=match):
        decode(m.String, payload)


def test_truncated_messages_of_every_type_are_one_error() -> None:
    for msg in SAMPLES:
        data = encode(msg)
        for cut in range(0, len(data), max(1, len(data) // 23)):
            with pytest.raises(CdrError):
                decode(type(msg), data[:cut])
