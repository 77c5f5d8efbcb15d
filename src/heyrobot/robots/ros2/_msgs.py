"""The ROS 2 messages heyrobot sends and reads: one definition of each wire type.

Each message is a frozen dataclass whose fields carry their ROS 2 wire type in an
``Annotated`` marker (:data:`F64`, :data:`STRING`, :class:`Seq`, :class:`Arr`, ...); a field
typed with another message class is that message, nested. Everything else is derived from
these classes: the CDR codec (:mod:`heyrobot.robots.ros2._cdr`), the ``ros2msg`` schema text
of MCAP recordings (:func:`~heyrobot.robots.ros2._cdr.schema_text`) and the Cyclone DDS
types (:mod:`heyrobot.robots.ros2._dds`). Field names, order, types and array bounds follow
the ROS 2 message definitions (``ros2/common_interfaces``, ``ros2/rcl_interfaces`` for
``builtin_interfaces``, ``ros2/geometry2`` for ``tf2_msgs``, ``ros-perception/people`` for
``people_msgs``); identical in Humble and Jazzy for every type here.

Python values: numbers as ``float``/``int``/``bool``, strings as ``str``, arrays and
sequences of numbers as numpy arrays, sequences of strings or messages as tuples.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, ClassVar

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "BOOL",
    "F32",
    "F64",
    "I8",
    "I32",
    "STRING",
    "U8",
    "U32",
    "Arr",
    "ColorRGBA",
    "CompressedImage",
    "Duration",
    "Header",
    "MapMetaData",
    "Marker",
    "MarkerArray",
    "MeshFile",
    "Message",
    "OccupancyGrid",
    "Odometry",
    "Path",
    "People",
    "Person",
    "Point",
    "Pose",
    "PoseArray",
    "PoseStamped",
    "PoseWithCovariance",
    "Prim",
    "Quaternion",
    "Seq",
    "String",
    "TFMessage",
    "Time",
    "Transform",
    "TransformStamped",
    "Twist",
    "TwistStamped",
    "TwistWithCovariance",
    "UVCoordinate",
    "Vector3",
]


@dataclass(frozen=True)
class Prim:
    """A primitive ROS 2 type: its name in ``.msg`` files, ``struct`` code and size."""

    name: str
    """The ``.msg`` name, e.g. ``float64``."""
    code: str
    """The ``struct`` format character (``""`` for ``string``)."""
    size: int
    """Size and CDR alignment [bytes] (1 for ``string``, whose length prefix aligns to 4)."""
    dtype: str
    """The numpy dtype of arrays of it (``""`` for ``string``)."""


F64 = Prim("float64", "d", 8, "f8")
"""``float64``."""
F32 = Prim("float32", "f", 4, "f4")
"""``float32``."""
I32 = Prim("int32", "i", 4, "i4")
"""``int32``."""
U32 = Prim("uint32", "I", 4, "u4")
"""``uint32``."""
I8 = Prim("int8", "b", 1, "i1")
"""``int8``."""
U8 = Prim("uint8", "B", 1, "u1")
"""``uint8``."""
BOOL = Prim("bool", "?", 1, "?")
"""``bool``."""
STRING = Prim("string", "", 1, "")
"""``string`` (unbounded, UTF-8)."""


@dataclass(frozen=True)
class Seq:
    """An unbounded sequence (``T[]``) of a primitive or of a message class."""

    of: Prim | type[Message]
    """The element type."""


@dataclass(frozen=True)
class Arr:
    """A fixed-size array (``T[n]``) of a primitive."""

    of: Prim
    """The element type."""
    length: int
    """The number of elements."""


class Message:
    """Base of every message class; ``ROS_TYPE`` is its full name, ``pkg/msg/Name``."""

    __slots__ = ()
    ROS_TYPE: ClassVar[str] = ""


def _zeros(n: int, dtype: str) -> NDArray[np.generic]:
    array: NDArray[np.generic] = np.zeros(n, dtype=dtype)
    return array


def _f64_zeros36() -> NDArray[np.float64]:
    return np.zeros(36, dtype=np.float64)


def _empty_i8() -> NDArray[np.int8]:
    return np.zeros(0, dtype=np.int8)


def _empty_u8() -> NDArray[np.uint8]:
    return np.zeros(0, dtype=np.uint8)


F64Array = NDArray[np.float64]
"""A numpy array of ``float64``."""


# ---- builtin_interfaces, std_msgs ---------------------------------------------------------
@dataclass(frozen=True, slots=True, eq=False)
class Time(Message):
    """``builtin_interfaces/msg/Time``."""

    ROS_TYPE: ClassVar[str] = "builtin_interfaces/msg/Time"
    sec: Annotated[int, I32] = 0
    nanosec: Annotated[int, U32] = 0


@dataclass(frozen=True, slots=True, eq=False)
class Duration(Message):
    """``builtin_interfaces/msg/Duration``."""

    ROS_TYPE: ClassVar[str] = "builtin_interfaces/msg/Duration"
    sec: Annotated[int, I32] = 0
    nanosec: Annotated[int, U32] = 0


@dataclass(frozen=True, slots=True, eq=False)
class Header(Message):
    """``std_msgs/msg/Header``."""

    ROS_TYPE: ClassVar[str] = "std_msgs/msg/Header"
    stamp: Time = field(default_factory=Time)
    frame_id: Annotated[str, STRING] = ""


@dataclass(frozen=True, slots=True, eq=False)
class String(Message):
    """``std_msgs/msg/String``."""

    ROS_TYPE: ClassVar[str] = "std_msgs/msg/String"
    data: Annotated[str, STRING] = ""


@dataclass(frozen=True, slots=True, eq=False)
class ColorRGBA(Message):
    """``std_msgs/msg/ColorRGBA``."""

    ROS_TYPE: ClassVar[str] = "std_msgs/msg/ColorRGBA"
    r: Annotated[float, F32] = 0.0
    g: Annotated[float, F32] = 0.0
    b: Annotated[float, F32] = 0.0
    a: Annotated[float, F32] = 0.0


# ---- geometry_msgs ---------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, eq=False)
class Vector3(Message):
    """``geometry_msgs/msg/Vector3``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Vector3"
    x: Annotated[float, F64] = 0.0
    y: Annotated[float, F64] = 0.0
    z: Annotated[float, F64] = 0.0


@dataclass(frozen=True, slots=True, eq=False)
class Point(Message):
    """``geometry_msgs/msg/Point``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Point"
    x: Annotated[float, F64] = 0.0
    y: Annotated[float, F64] = 0.0
    z: Annotated[float, F64] = 0.0


@dataclass(frozen=True, slots=True, eq=False)
class Quaternion(Message):
    """``geometry_msgs/msg/Quaternion`` (the identity by default)."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Quaternion"
    x: Annotated[float, F64] = 0.0
    y: Annotated[float, F64] = 0.0
    z: Annotated[float, F64] = 0.0
    w: Annotated[float, F64] = 1.0


@dataclass(frozen=True, slots=True, eq=False)
class Pose(Message):
    """``geometry_msgs/msg/Pose``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Pose"
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass(frozen=True, slots=True, eq=False)
class PoseStamped(Message):
    """``geometry_msgs/msg/PoseStamped`` (what RViz's goal tool sends)."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseStamped"
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass(frozen=True, slots=True, eq=False)
class PoseArray(Message):
    """``geometry_msgs/msg/PoseArray``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseArray"
    header: Header = field(default_factory=Header)
    poses: Annotated[tuple[Pose, ...], Seq(Pose)] = ()


@dataclass(frozen=True, slots=True, eq=False)
class PoseWithCovariance(Message):
    """``geometry_msgs/msg/PoseWithCovariance``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseWithCovariance"
    pose: Pose = field(default_factory=Pose)
    covariance: Annotated[F64Array, Arr(F64, 36)] = field(default_factory=_f64_zeros36)


@dataclass(frozen=True, slots=True, eq=False)
class Twist(Message):
    """``geometry_msgs/msg/Twist``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Twist"
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass(frozen=True, slots=True, eq=False)
class TwistStamped(Message):
    """``geometry_msgs/msg/TwistStamped``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/TwistStamped"
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass(frozen=True, slots=True, eq=False)
class TwistWithCovariance(Message):
    """``geometry_msgs/msg/TwistWithCovariance``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/TwistWithCovariance"
    twist: Twist = field(default_factory=Twist)
    covariance: Annotated[F64Array, Arr(F64, 36)] = field(default_factory=_f64_zeros36)


@dataclass(frozen=True, slots=True, eq=False)
class Transform(Message):
    """``geometry_msgs/msg/Transform``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Transform"
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass(frozen=True, slots=True, eq=False)
class TransformStamped(Message):
    """``geometry_msgs/msg/TransformStamped``."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/TransformStamped"
    header: Header = field(default_factory=Header)
    child_frame_id: Annotated[str, STRING] = ""
    transform: Transform = field(default_factory=Transform)


# ---- nav_msgs -------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, eq=False)
class Odometry(Message):
    """``nav_msgs/msg/Odometry``: pose in ``header.frame_id``, twist in ``child_frame_id``."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/Odometry"
    header: Header = field(default_factory=Header)
    child_frame_id: Annotated[str, STRING] = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass(frozen=True, slots=True, eq=False)
class Path(Message):
    """``nav_msgs/msg/Path``."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/Path"
    header: Header = field(default_factory=Header)
    poses: Annotated[tuple[PoseStamped, ...], Seq(PoseStamped)] = ()


@dataclass(frozen=True, slots=True, eq=False)
class MapMetaData(Message):
    """``nav_msgs/msg/MapMetaData``."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/MapMetaData"
    map_load_time: Time = field(default_factory=Time)
    resolution: Annotated[float, F32] = 0.0
    width: Annotated[int, U32] = 0
    height: Annotated[int, U32] = 0
    origin: Pose = field(default_factory=Pose)


@dataclass(frozen=True, slots=True, eq=False)
class OccupancyGrid(Message):
    """``nav_msgs/msg/OccupancyGrid``: row-major, 0 free .. 100 occupied, -1 unknown."""

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/OccupancyGrid"
    header: Header = field(default_factory=Header)
    info: MapMetaData = field(default_factory=MapMetaData)
    data: Annotated[NDArray[np.int8], Seq(I8)] = field(default_factory=_empty_i8)


# ---- visualization_msgs (and the types Marker nests) ------------------------------------------
@dataclass(frozen=True, slots=True, eq=False)
class CompressedImage(Message):
    """``sensor_msgs/msg/CompressedImage`` (nested in ``Marker``; left empty)."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/CompressedImage"
    header: Header = field(default_factory=Header)
    format: Annotated[str, STRING] = ""
    data: Annotated[NDArray[np.uint8], Seq(U8)] = field(default_factory=_empty_u8)


@dataclass(frozen=True, slots=True, eq=False)
class UVCoordinate(Message):
    """``visualization_msgs/msg/UVCoordinate``."""

    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/UVCoordinate"
    u: Annotated[float, F32] = 0.0
    v: Annotated[float, F32] = 0.0


@dataclass(frozen=True, slots=True, eq=False)
class MeshFile(Message):
    """``visualization_msgs/msg/MeshFile`` (nested in ``Marker``; left empty)."""

    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/MeshFile"
    filename: Annotated[str, STRING] = ""
    data: Annotated[NDArray[np.uint8], Seq(U8)] = field(default_factory=_empty_u8)


@dataclass(frozen=True, slots=True, eq=False)
class Marker(Message):
    """``visualization_msgs/msg/Marker``."""

    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/Marker"
    ARROW: ClassVar[int] = 0
    CUBE: ClassVar[int] = 1
    SPHERE: ClassVar[int] = 2
    CYLINDER: ClassVar[int] = 3
    LINE_STRIP: ClassVar[int] = 4
    LINE_LIST: ClassVar[int] = 5
    SPHERE_LIST: ClassVar[int] = 7
    TEXT_VIEW_FACING: ClassVar[int] = 9
    ADD: ClassVar[int] = 0
    DELETE: ClassVar[int] = 2
    DELETEALL: ClassVar[int] = 3
    header: Header = field(default_factory=Header)
    ns: Annotated[str, STRING] = ""
    id: Annotated[int, I32] = 0
    type: Annotated[int, I32] = 0
    action: Annotated[int, I32] = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: Annotated[bool, BOOL] = False
    points: Annotated[tuple[Point, ...], Seq(Point)] = ()
    colors: Annotated[tuple[ColorRGBA, ...], Seq(ColorRGBA)] = ()
    texture_resource: Annotated[str, STRING] = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: Annotated[tuple[UVCoordinate, ...], Seq(UVCoordinate)] = ()
    text: Annotated[str, STRING] = ""
    mesh_resource: Annotated[str, STRING] = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: Annotated[bool, BOOL] = False


@dataclass(frozen=True, slots=True, eq=False)
class MarkerArray(Message):
    """``visualization_msgs/msg/MarkerArray``."""

    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/MarkerArray"
    markers: Annotated[tuple[Marker, ...], Seq(Marker)] = ()


# ---- tf2_msgs, people_msgs ------------------------------------------------------------------
@dataclass(frozen=True, slots=True, eq=False)
class TFMessage(Message):
    """``tf2_msgs/msg/TFMessage``."""

    ROS_TYPE: ClassVar[str] = "tf2_msgs/msg/TFMessage"
    transforms: Annotated[tuple[TransformStamped, ...], Seq(TransformStamped)] = ()


@dataclass(frozen=True, slots=True, eq=False)
class Person(Message):
    """``people_msgs/msg/Person`` (ros-perception/people): ``name`` is the track id."""

    ROS_TYPE: ClassVar[str] = "people_msgs/msg/Person"
    name: Annotated[str, STRING] = ""
    position: Point = field(default_factory=Point)
    velocity: Point = field(default_factory=Point)
    reliability: Annotated[float, F64] = 0.0
    tagnames: Annotated[tuple[str, ...], Seq(STRING)] = ()
    tags: Annotated[tuple[str, ...], Seq(STRING)] = ()


@dataclass(frozen=True, slots=True, eq=False)
class People(Message):
    """``people_msgs/msg/People``."""

    ROS_TYPE: ClassVar[str] = "people_msgs/msg/People"
    header: Header = field(default_factory=Header)
    people: Annotated[tuple[Person, ...], Seq(Person)] = ()
