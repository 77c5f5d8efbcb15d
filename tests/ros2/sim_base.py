# cyclonedds types its IDL annotations (array[float64, 36], sequence[str]) through a mypy
# plugin of its own, which this repository does not load:
# mypy: disable-error-code="type-arg,valid-type,arg-type"
"""A ROS 2 base for the end-to-end tests: heyrobot's simulator behind ROS 2 topics.

Its own process and DDS participant, written with cyclonedds alone: the message types are
declared here as cyclonedds IDL structs (by hand, from the ROS 2 message definitions) and
serialized by cyclonedds itself, as plain CDR, so nothing of heyrobot's ROS 2 code is on this
side of the wire. At 10 Hz it applies the latest ``/cmd_vel`` (speed tracked by the
simulator's acceleration input), steps the simulator and publishes ``/odom`` and ``/people``;
``/map`` (the scenario's walls drawn into an occupancy grid) is published once, transient
local. Each step prints one JSON line: time, pose, speed, smallest gap to a person, contact.

Run: ``python sim_base.py --domain N --scenario goal --seconds 60`` (``CYCLONEDDS_URI`` from
the environment). Stops on SIGTERM or SIGINT, or after ``--seconds``.
"""

import argparse
import json
import math
import signal
import sys
import time
from dataclasses import dataclass

import numpy as np
from cyclonedds.core import Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int8, int32, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from heyrobot import scenarios
from heyrobot.robots import Command


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: array[float64, 36]


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
class Person(IdlStruct, typename="people_msgs::msg::dds_::Person_"):
    name: str
    position: Point
    velocity: Point
    reliability: float64
    tagnames: sequence[str]
    tags: sequence[str]


@dataclass
class People(IdlStruct, typename="people_msgs::msg::dds_::People_"):
    header: Header
    people: sequence[Person]


@dataclass
class MapMetaData(IdlStruct, typename="nav_msgs::msg::dds_::MapMetaData_"):
    map_load_time: Time
    resolution: float32
    width: uint32
    height: uint32
    origin: Pose


@dataclass
class OccupancyGrid(IdlStruct, typename="nav_msgs::msg::dds_::OccupancyGrid_"):
    header: Header
    info: MapMetaData
    data: sequence[int8]


XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
RELIABLE = Qos(
    Policy.Reliability.Reliable(0), Policy.Durability.Volatile, Policy.History.KeepLast(10), XCDR1
)
BEST_EFFORT = Qos(
    Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5), XCDR1
)
LATCHED = Qos(
    Policy.Reliability.Reliable(0),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
    XCDR1,
)


def stamp() -> Time:
    now = time.time()
    return Time(sec=int(now), nanosec=int((now % 1.0) * 1e9))


def header(frame: str) -> Header:
    return Header(stamp=stamp(), frame_id=frame)


def ident() -> Quaternion:
    return Quaternion(0.0, 0.0, 0.0, 1.0)


def occupancy(
    walls: np.ndarray, extent: tuple[float, float, float, float], res: float
) -> OccupancyGrid:
    x0, y0, x1, y1 = extent[0] - 1.0, extent[1] - 1.0, extent[2] + 1.0, extent[3] + 1.0
    width, height = int(math.ceil((x1 - x0) / res)), int(math.ceil((y1 - y0) / res))
    grid = np.zeros((height, width), dtype=np.int8)
    for (ax, ay), (bx, by) in walls.tolist():
        n = max(2, int(math.hypot(bx - ax, by - ay) / (0.5 * res)) + 1)
        xs, ys = np.linspace(ax, bx, n), np.linspace(ay, by, n)
        cols = np.clip(((xs - x0) / res).astype(int), 0, width - 1)
        rows = np.clip(((ys - y0) / res).astype(int), 0, height - 1)
        grid[rows, cols] = 100
    info = MapMetaData(
        map_load_time=stamp(),
        resolution=res,
        width=width,
        height=height,
        origin=Pose(Point(x0, y0, 0.0), ident()),
    )
    return OccupancyGrid(header=header("odom"), info=info, data=grid.reshape(-1).tolist())


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--scenario", default="goal")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--no-people", action="store_true")
    args = parser.parse_args()

    stop = False

    def on_signal(signum: int, frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    sim = scenarios.make(args.scenario, seed=args.seed)
    obs = sim.reset(seed=args.seed)
    dt = float(sim.dt)
    lim = sim.model.limits
    dp = DomainParticipant(args.domain)
    odom_w = DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=RELIABLE)
    people_w = DataWriter(dp, Topic(dp, "rt/people", People), qos=BEST_EFFORT)
    map_w = DataWriter(dp, Topic(dp, "rt/map", OccupancyGrid), qos=LATCHED)
    cmd_r = DataReader(dp, Topic(dp, "rt/cmd_vel", Twist), qos=BEST_EFFORT)
    extent = sim.metadata.extent or (-10.0, -10.0, 10.0, 10.0)
    map_w.write(occupancy(np.asarray(obs.obstacles), extent, 0.05))
    print(json.dumps({"ready": True, "dt": dt}), flush=True)

    v_cmd = omega_cmd = 0.0
    last_cmd = time.monotonic()
    start = time.monotonic()
    next_tick = start
    cov = [0.0] * 36
    while not stop and time.monotonic() - start < args.seconds:
        for sample in cmd_r.take(N=20):
            if isinstance(sample, Twist):
                v_cmd, omega_cmd = sample.linear.x, sample.angular.z
                last_cmd = time.monotonic()
        if time.monotonic() - last_cmd > 0.5:
            v_cmd = omega_cmd = 0.0
        a = min(max((v_cmd - obs.robot.v) / dt, lim.a_min), lim.a_max)
        obs = sim.step(Command(a=a, omega=omega_cmd))
        r = obs.robot
        q = Quaternion(0.0, 0.0, math.sin(r.theta / 2), math.cos(r.theta / 2))
        odom_w.write(
            Odometry(
                header=header("odom"),
                child_frame_id="base_link",
                pose=PoseWithCovariance(Pose(Point(r.x, r.y, 0.0), q), cov),
                twist=TwistWithCovariance(
                    Twist(Vector3(r.v, 0.0, 0.0), Vector3(0.0, 0.0, r.omega)), cov
                ),
            )
        )
        humans = () if args.no_people else obs.humans
        people_w.write(
            People(
                header=header("odom"),
                people=[
                    Person(str(h.id), Point(h.x, h.y, 0.0), Point(h.vx, h.vy, 0.0), 1.0, [], [])
                    for h in humans
                ],
            )
        )
        gap = min(
            (
                math.hypot(h.x - r.x, h.y - r.y) - h.radius - sim.config.robot_radius
                for h in obs.humans
            ),
            default=math.inf,
        )
        line = {
            "t": round(time.monotonic() - start, 3),
            "x": round(r.x, 3),
            "y": round(r.y, 3),
            "v": round(r.v, 3),
            "cmd": [round(v_cmd, 3), round(omega_cmd, 3)],
            "gap": round(gap, 3) if math.isfinite(gap) else None,
            "collision": bool(obs.collision),
        }
        print(json.dumps(line), flush=True)
        next_tick += dt
        delay = next_tick - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            next_tick = time.monotonic()
    return 0


if __name__ == "__main__":
    sys.exit(main())
