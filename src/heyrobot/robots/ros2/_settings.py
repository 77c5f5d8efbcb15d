"""What the ROS 2 backend is configured with, and the parameter file that sets it.

:class:`Ros2Topics` names the topics, :class:`Ros2Settings` holds everything else (frame,
rate, limits, timeouts, map handling, input bounds). :func:`load_params` reads a YAML
parameter file written the way Nav2 users write theirs (``heyrobot: ros__parameters:``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError, MissingExtraError
from heyrobot.robots.ros2._transport import check_topic_name

__all__ = ["PeopleType", "Ros2Settings", "Ros2Topics", "load_params"]

PeopleType = Literal["people_msgs/msg/People", "geometry_msgs/msg/PoseArray"]
"""The message type of the tracked people: ``people_msgs/People`` (positions, velocities,
names as track ids) or ``geometry_msgs/PoseArray`` (positions only: heyrobot associates them
frame to frame and estimates the velocities)."""

MAX_PARAMS_BYTES = 64 * 1024
"""Largest parameter file read [bytes]."""

ROS2_LIMITS = UnicycleLimits(v_min=0.0, v_max=0.8, a_min=-1.0, a_max=0.5, omega_max=1.5)
"""Default limits of a ROS 2 base: forward only, 0.8 m/s, gentle accelerations."""


@dataclass(frozen=True, kw_only=True)
class Ros2Topics:
    """The topics the backend speaks (absolute ROS 2 names; ``""`` turns an input off)."""

    odom: str = "/odom"
    """``nav_msgs/Odometry`` in: pose and speed of the robot."""
    people: str = "/people"
    """Tracked people in (type: :attr:`Ros2Settings.people_type`); ``""``: nobody tracked."""
    goal: str = "/goal_pose"
    """``geometry_msgs/PoseStamped`` in: a goal (RViz's goal tool); ``""``: none."""
    path: str = "/plan"
    """``nav_msgs/Path`` in: a reference path (e.g. Nav2's planner); ``""``: none."""
    map: str = "/map"
    """``nav_msgs/OccupancyGrid`` in (transient local): static obstacles; ``""``: open space."""
    cmd_vel: str = "/cmd_vel"
    """``geometry_msgs/Twist`` (or ``TwistStamped``) out, at the control rate."""
    plan: str = "/heyrobot/plan"
    """``nav_msgs/Path`` out: the MPC's plan."""
    markers: str = "/heyrobot/markers"
    """``visualization_msgs/MarkerArray`` out: predictions, free-space corridor, people."""
    status: str = "/heyrobot/status"
    """``std_msgs/String`` out: one JSON object per tick (behaviour, last query, faults)."""
    query: str = "/heyrobot/query"
    """``std_msgs/String`` in: requests in natural language."""
    query_result: str = "/heyrobot/query_result"
    """``std_msgs/String`` out: one JSON answer per request."""

    def __post_init__(self) -> None:
        optional = ("people", "goal", "path", "map")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in optional and value == "":
                continue
            check_topic_name(value)


@dataclass(frozen=True, kw_only=True)
class Ros2Settings:
    """How :class:`~heyrobot.robots.ros2.Ros2Robot` runs. Defaults: a robot without a map
    server (fixed frame ``odom``)."""

    topics: Ros2Topics = field(default_factory=Ros2Topics)
    """The topic names."""
    fixed_frame: str = "odom"
    """The one frame of odometry, people, goal, path and map; a message in another frame is
    refused (with a fault line), never transformed."""
    base_frame: str = "base_link"
    """The robot's body frame (``child_frame_id`` of the ``/tf`` in recordings)."""
    people_type: PeopleType = "people_msgs/msg/People"
    """The message type on :attr:`Ros2Topics.people`."""
    behavior: Literal["path", "goal"] = "path"
    """The cost the node starts with: ``"path"`` follows the path (or the straight line to
    the goal) at the reference speed; ``"goal"`` heads for the goal. Requests change it."""
    cmd_vel_stamped: bool = False
    """Publish ``geometry_msgs/TwistStamped`` instead of ``Twist`` (Nav2 Jazzy's
    ``enable_stamped_cmd_vel``)."""
    control_rate_hz: float = 10.0
    """Control rate [Hz]: one ``/cmd_vel`` per tick."""
    limits: UnicycleLimits = ROS2_LIMITS
    """Speed, acceleration and turn-rate limits of the commands."""
    odom_timeout_s: float = 0.5
    """No odometry for this long is a fault: zero velocity is published [s]."""
    people_timeout_s: float = 0.5
    """Once people messages arrived, none for this long is a fault [s]."""
    command_timeout_s: float = 0.5
    """If no ``step`` comes for this long, a watchdog publishes zero velocity [s]."""
    connect_timeout_s: float = 10.0
    """How long ``reset`` waits for the first odometry [s]."""
    workspace_half_m: float = 100.0
    """The robot works within this distance of the fixed frame's origin, along x and y [m]:
    requested costs are checked to be defined over that square."""
    person_radius: float = 0.3
    """Radius of a tracked person's disc [m] (the people messages carry none)."""
    goal_tolerance_m: float = 0.25
    """A goal within this distance is reached: the robot stops and waits for the next."""
    occupied_threshold: int = 65
    """A map cell at or above this occupancy (0..100) is an obstacle (map_server's
    ``occupied_thresh`` 0.65)."""
    unknown_is_obstacle: bool = False
    """Whether unknown map cells (-1) are obstacles."""
    obstacle_radius_m: float = 6.0
    """Wall segments within this distance of the robot are handed to the MPC [m]."""
    max_obstacles: int = 64
    """At most this many wall segments (the nearest) per tick."""
    max_map_cells: int = 16_000_000
    """Largest map accepted (width x height cells); a larger one is refused."""
    max_message_bytes: int = 4 << 20
    """Largest message accepted on any input but the map [bytes]."""
    max_people: int = 64
    """Most people kept from one message (the nearest)."""
    max_path_points: int = 10_000
    """Longest path accepted (poses)."""
    max_query_chars: int = 2000
    """Longest request accepted on the query topic [characters]."""

    def __post_init__(self) -> None:
        positive = (
            "control_rate_hz",
            "odom_timeout_s",
            "people_timeout_s",
            "command_timeout_s",
            "connect_timeout_s",
            "person_radius",
            "workspace_half_m",
            "goal_tolerance_m",
            "obstacle_radius_m",
        )
        for name in positive:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"{name} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number, got {value!r}")
        if not 0.5 <= self.control_rate_hz <= 100.0:
            raise ConfigError(f"control_rate_hz must be in 0.5..100, got {self.control_rate_hz}")
        counts = {
            "occupied_threshold": (1, 100),
            "max_obstacles": (0, 10_000),
            "max_map_cells": (1, 100_000_000),
            "max_message_bytes": (1024, 1 << 30),
            "max_people": (0, 1000),
            "max_path_points": (2, 1_000_000),
            "max_query_chars": (1, 100_000),
        }
        for name, (low, high) in counts.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ConfigError(f"{name} must be an integer in {low}..{high}, got {value!r}")
        for name in ("fixed_frame", "base_frame"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value or len(value) > 200 or value.startswith("/"):
                raise ConfigError(
                    f"{name} must be a frame name like 'odom' or 'map', got {value!r}"
                )
        if self.people_type not in ("people_msgs/msg/People", "geometry_msgs/msg/PoseArray"):
            raise ConfigError(
                "people_type must be people_msgs/msg/People or geometry_msgs/msg/PoseArray, "
                f"got {self.people_type!r}"
            )
        if self.behavior not in ("path", "goal"):
            raise ConfigError(f"behavior must be 'path' or 'goal', got {self.behavior!r}")
        if not isinstance(self.limits, UnicycleLimits):
            raise ConfigError(f"limits must be UnicycleLimits, got {self.limits!r}")
        if not isinstance(self.topics, Ros2Topics):
            raise ConfigError(f"topics must be Ros2Topics, got {self.topics!r}")

    @property
    def dt(self) -> float:
        """The control period [s]."""
        return 1.0 / self.control_rate_hz


_SCALARS = {
    "fixed_frame": str,
    "base_frame": str,
    "people_type": str,
    "behavior": str,
    "cmd_vel_stamped": bool,
    "control_rate_hz": float,
    "odom_timeout_s": float,
    "people_timeout_s": float,
    "command_timeout_s": float,
    "connect_timeout_s": float,
    "person_radius": float,
    "workspace_half_m": float,
    "goal_tolerance_m": float,
    "occupied_threshold": int,
    "unknown_is_obstacle": bool,
    "obstacle_radius_m": float,
    "max_obstacles": int,
    "max_map_cells": int,
    "max_message_bytes": int,
    "max_people": int,
    "max_path_points": int,
    "max_query_chars": int,
}
_ALIASES = {"controller_frequency": "control_rate_hz", "enable_stamped_cmd_vel": "cmd_vel_stamped"}
_LIMITS = ("v_min", "v_max", "a_min", "a_max", "omega_max")


def _typed(name: str, value: Any, kind: type) -> Any:
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ConfigError(f"parameter {name}: expected {kind.__name__}, got {value!r}")
    return value


def settings_from_params(params: dict[str, Any]) -> Ros2Settings:
    """Settings from a ``ros__parameters`` mapping.

    Raises:
        ConfigError: For an unknown parameter, a wrong type or a value out of range.
    """
    kwargs: dict[str, Any] = {}
    for raw_key, value in params.items():
        key = _ALIASES.get(str(raw_key), str(raw_key))
        if key in _SCALARS:
            kwargs[key] = _typed(key, value, _SCALARS[key])
        elif key == "topics":
            if not isinstance(value, dict):
                raise ConfigError(f"parameter topics: expected a mapping, got {value!r}")
            names = {f.name for f in dataclasses.fields(Ros2Topics)}
            unknown = sorted(str(k) for k in value if k not in names)
            if unknown:
                raise ConfigError(f"unknown topic(s) {unknown}; known: {sorted(names)}")
            kwargs["topics"] = Ros2Topics(
                **{k: _typed(f"topics.{k}", v, str) for k, v in value.items()}
            )
        elif key == "limits":
            if not isinstance(value, dict):
                raise ConfigError(f"parameter limits: expected a mapping, got {value!r}")
            unknown = sorted(str(k) for k in value if k not in _LIMITS)
            if unknown:
                raise ConfigError(f"unknown limit(s) {unknown}; known: {list(_LIMITS)}")
            given = {k: _typed(f"limits.{k}", v, float) for k, v in value.items()}
            base = ROS2_LIMITS
            merged = {k: given.get(k, getattr(base, k)) for k in _LIMITS}
            try:
                kwargs["limits"] = UnicycleLimits(**merged)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"parameter limits: {exc}") from exc
        else:
            known = sorted([*_SCALARS, *_ALIASES, "topics", "limits"])
            raise ConfigError(f"unknown parameter {raw_key!r}; known: {', '.join(known)}")
    return Ros2Settings(**kwargs)


def _loader() -> Any:
    try:
        import yaml
    except ImportError as exc:
        raise MissingExtraError(
            'reading a parameter file needs PyYAML: pip install "heyrobot[ros2]"'
        ) from exc

    class NoAliasLoader(yaml.SafeLoader):  # type: ignore[misc]
        """A safe loader that refuses anchors and aliases (no exponential expansion)."""

        def compose_node(self, parent: Any, index: Any) -> Any:
            if self.check_event(yaml.AliasEvent):
                raise ConfigError("the parameter file uses a YAML alias (*name); write values out")
            return super().compose_node(parent, index)

    return yaml, NoAliasLoader


def load_params(path: str | Path, *, node_name: str = "heyrobot") -> Ros2Settings:
    """Read a Nav2-style parameter file: ``<node_name>: ros__parameters: {...}``.

    A file whose top level is the parameters themselves is accepted too. ``topics`` and
    ``limits`` are nested mappings; Nav2's ``controller_frequency`` and
    ``enable_stamped_cmd_vel`` are accepted for ``control_rate_hz`` and ``cmd_vel_stamped``.

    Raises:
        ConfigError: If the file is too large, not YAML, or holds an unknown or invalid
            parameter.
        MissingExtraError: If PyYAML is not installed.
        OSError: If the file cannot be read.
    """
    yaml, loader = _loader()
    file = Path(path)
    with file.open("rb") as handle:
        raw = handle.read(MAX_PARAMS_BYTES + 1)
    if len(raw) > MAX_PARAMS_BYTES:
        raise ConfigError(f"{file}: larger than {MAX_PARAMS_BYTES} bytes; not a parameter file")
    try:
        document = yaml.load(raw.decode("utf-8"), Loader=loader)
    except ConfigError:
        raise
    except (yaml.YAMLError, UnicodeDecodeError, RecursionError) as exc:
        raise ConfigError(f"{file}: not a YAML parameter file: {exc}") from None
    if document is None:
        document = {}
    if not isinstance(document, dict):
        raise ConfigError(f"{file}: expected a mapping at the top level")
    if node_name in document:
        section = document[node_name]
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ConfigError(f"{file}: expected '{node_name}: ros__parameters: {{...}}'")
        document = section["ros__parameters"]
    elif "ros__parameters" in document:
        document = document["ros__parameters"]
    if not isinstance(document, dict):
        raise ConfigError(f"{file}: ros__parameters must be a mapping")
    try:
        return settings_from_params(document)
    except ConfigError as exc:
        raise ConfigError(f"{file}: {exc}") from None
