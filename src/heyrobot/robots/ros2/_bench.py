"""What the ROS 2 bridge costs, over real DDS on loopback (``heyrobot bench ros2``).

A base runs in a process of its own (``python -m heyrobot.robots.ros2._bench --base``): a unicycle
that follows ``/cmd_vel`` and publishes ``/odom`` at the control rate, walkers on
``/people`` and an office map on ``/map``. This process runs the navigator on
:class:`~heyrobot.robots.ros2.Ros2Robot` with the :class:`~heyrobot.robots.ros2.Ros2Node`
publishing plan, markers and status, driving down the office's corridor. Reported:

- the bridge's own cost per tick on the control thread (``Ros2Robot.step`` without its wait
  for the period: the command out, the observation in, the map query; plus the node's
  ``tick``), median and p99 (target: 1 ms median), and the node's publisher thread per frame;
- odometry-in to command-out latency across processes, measured by the base: from sending an
  odometry message to receiving the command that answers it (target: the MPC step + 2 ms
  median), after the first :data:`WARMUP_TICKS` answers (the node's start-up, reported apart);
- what maps cost: conversion (off the control thread) and the per-tick query, by map size.

DDS stays on loopback: ``CYCLONEDDS_URI`` is set to
:func:`~heyrobot.robots.ros2.loopback_config` for both processes, on a domain from the
process id.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np

from heyrobot.robots.ros2 import _msgs as m

__all__ = ["WARMUP_TICKS", "base_main", "bench_bridge", "bench_maps", "office_map"]

WARMUP_TICKS = 10
"""Answers at the start (one second at 10 Hz) left out of the latency figures."""


def office_map(size_m: float, *, resolution: float = 0.05) -> m.OccupancyGrid:
    """A square office map: a corridor along ``y = 0`` (5 m wide) with rooms on both sides
    (walls every 5 m, 1 m doors), outer walls, in frame ``odom`` centred on the origin."""
    n = int(round(size_m / resolution))
    grid = np.zeros((n, n), dtype=np.int8)

    def cell(v: float) -> int:
        return int(round((v + size_m / 2) / resolution))

    grid[[0, -1], :] = 100
    grid[:, [0, -1]] = 100
    for y in (-2.5, 2.5):  # corridor walls, a door every 5 m
        row = cell(y)
        grid[row, :] = 100
        for x in np.arange(-size_m / 2 + 2.5, size_m / 2, 5.0):
            grid[row, cell(x) : cell(x + 1.0)] = 0
    for x in np.arange(-size_m / 2 + 5.0, size_m / 2, 5.0):  # room walls
        col = cell(x)
        grid[: cell(-2.5), col] = 100
        grid[cell(2.5) :, col] = 100
    half = size_m / 2
    info = m.MapMetaData(
        resolution=resolution,
        width=n,
        height=n,
        origin=m.Pose(position=m.Point(x=-half, y=-half)),
    )
    return m.OccupancyGrid(header=m.Header(frame_id="odom"), info=info, data=grid.reshape(-1))


def bench_maps(sizes_m: tuple[float, ...] = (20.0, 100.0, 200.0)) -> list[dict[str, float]]:
    """Conversion time [s] and per-tick query time [ms] of office maps of the given sizes [m]."""
    from heyrobot.robots.ros2._map import SegmentIndex, grid_segments

    rows = []
    for size in sizes_m:
        grid = office_map(size)
        started = time.perf_counter()
        segments = grid_segments(grid, max_cells=100_000_000)
        index = SegmentIndex(segments)
        convert = time.perf_counter() - started
        rng = np.random.default_rng(0)
        times = []
        for x in rng.uniform(-size / 2 + 2, size / 2 - 2, 200):
            t = time.perf_counter()
            index.near(float(x), 0.0, 6.0, 64)
            times.append(time.perf_counter() - t)
        rows.append(
            {
                "size_m": size,
                "cells": float(grid.info.width * grid.info.height),
                "segments": float(len(segments)),
                "convert_s": convert,
                "query_ms_median": 1e3 * float(np.median(times)),
            }
        )
    return rows


def _stats(values: Any) -> tuple[float, float]:
    array = np.asarray(list(values), dtype=float)
    if not len(array):
        return math.nan, math.nan
    return 1e3 * float(np.median(array)), 1e3 * float(np.percentile(array, 99))


def bench_bridge(*, seconds: float = 15.0, map_m: float = 60.0, people: int = 4) -> dict[str, Any]:
    """Run the base and the navigator for ``seconds`` and return the figures (see the module
    docs): the control thread's, the publisher's, the latency's and the solve's median and
    p99 [ms], and the tick counts.

    Args:
        seconds: Wall time to drive [s].
        map_m: Side of the office map [m].
        people: Walkers the base publishes.
    """
    from heyrobot._heap import frozen_heap
    from heyrobot.costs import Behavior, CostLimits
    from heyrobot.mpc import MPCConfig
    from heyrobot.navigator import Navigator, NavigatorConfig
    from heyrobot.robots.ros2._cdr import encode
    from heyrobot.robots.ros2._convert import header
    from heyrobot.robots.ros2._dds import loopback_config
    from heyrobot.robots.ros2._node import Ros2Node
    from heyrobot.robots.ros2._robot import Ros2Robot
    from heyrobot.robots.ros2._settings import Ros2Settings
    from heyrobot.robots.ros2._transport import DEFAULT_QOS

    os.environ["CYCLONEDDS_URI"] = loopback_config()
    domain = 10 + (os.getpid() * 31) % 200
    base = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "heyrobot.robots.ros2._bench_base",
            "--base",
            "--domain",
            str(domain),
        ]
        + ["--map-m", str(map_m), "--people", str(people)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        settings = Ros2Settings(connect_timeout_s=30.0)
        robot = Ros2Robot(settings, domain_id=domain)
        node = Ros2Node(robot)
        mpc = MPCConfig(limits=settings.limits)
        limits = CostLimits.from_unicycle(
            settings.limits, clearance=mpc.robot_radius + mpc.human_radius
        )
        nav = Navigator(
            robot,
            mpc=mpc,
            config=NavigatorConfig(clock="wall"),
            recorder=node,
            behavior=Behavior.default("path", limits=limits),
        )
        with nav:
            node.bind(nav)
            goal = robot.transport.writer(settings.topics.goal, m.PoseStamped, DEFAULT_QOS)
            pose = m.Pose(position=m.Point(x=map_m / 2 - 3.0, y=0.0))
            goal.write(encode(m.PoseStamped(header=header("odom", time.time()), pose=pose)))
            with frozen_heap():  # as `heyrobot ros2` runs
                nav.run(max_time=seconds)
            episode = nav.episode()
            bridge = list(robot.bridge_times_s)
            reaction = list(robot.reaction_times_s)
            ticks = list(node.tick_times_s)
            publish = list(node.publish_times_s)
            segments = robot.obstacle_count
    finally:
        base.send_signal(signal.SIGTERM)
        out, _ = base.communicate(timeout=30)
    report = json.loads(out.strip().splitlines()[-1])
    # The first second of answers is the node's start-up (first calls into the solver and
    # the codecs, the first solves from a cold guess): reported apart, as its maximum.
    answers = np.asarray(report["latency_s"], dtype=float)
    latency, startup = answers[WARMUP_TICKS:], answers[:WARMUP_TICKS]
    reaction = reaction[WARMUP_TICKS:]
    solve = episode.solve_times_s
    moving = [t for t in episode.ticks if t.state.v > 0.05]
    bridge_med, bridge_p99 = _stats(bridge)
    tick_med, tick_p99 = _stats(ticks)
    pub_med, pub_p99 = _stats(publish)
    lat_med, lat_p99 = _stats(latency)
    react_med, react_p99 = _stats(reaction)
    control = [b + t for b, t in zip(bridge[-len(ticks) :], ticks, strict=False)]
    control_med, control_p99 = _stats(control)
    return {
        "ticks": len(episode.ticks),
        "ticks_moving": len(moving),
        "map_segments": segments,
        "bridge_ms_median": bridge_med,
        "bridge_ms_p99": bridge_p99,
        "node_tick_ms_median": tick_med,
        "node_tick_ms_p99": tick_p99,
        "control_thread_ms_median": control_med,
        "control_thread_ms_p99": control_p99,
        "publisher_ms_median": pub_med,
        "publisher_ms_p99": pub_p99,
        "solve_ms_median": 1e3 * float(np.median(solve)),
        "solve_ms_p99": 1e3 * float(np.percentile(solve, 99)),
        "latency_ms_median": lat_med,
        "latency_ms_p99": lat_p99,
        "latency_samples": int(len(latency)),
        "reaction_ms_median": react_med,
        "reaction_ms_p99": react_p99,
        "warmup_ticks": WARMUP_TICKS,
        "startup_ms_max": 1e3 * float(startup.max()) if len(startup) else math.nan,
    }


# ---- the base process ---------------------------------------------------------------------
def _base(argv: list[str]) -> int:
    """The bench's base: see the module docs. Prints one JSON line of latencies at the end."""
    from heyrobot.robots import RobotState
    from heyrobot.robots.ros2._cdr import decode, encode
    from heyrobot.robots.ros2._convert import header, odometry_out
    from heyrobot.robots.ros2._dds import DdsTransport
    from heyrobot.robots.ros2._transport import DEFAULT_QOS, LATCHED_QOS, SENSOR_QOS

    parser = argparse.ArgumentParser()
    parser.add_argument("--base", action="store_true")
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--map-m", type=float, default=60.0)
    parser.add_argument("--people", type=int, default=4)
    parser.add_argument("--rate", type=float, default=10.0)
    args = parser.parse_args(argv)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    transport = DdsTransport(args.domain)
    odom = transport.writer("/odom", m.Odometry, DEFAULT_QOS)
    people = transport.writer("/people", m.People, SENSOR_QOS)
    transport.writer("/map", m.OccupancyGrid, LATCHED_QOS).write(encode(office_map(args.map_m)))
    state = [-args.map_m / 2 + 3.0, 0.0, 0.0]
    cmd = [0.0, 0.0]
    sent = [math.nan]
    latency: list[float] = []
    lock = threading.Lock()

    def on_cmd(payload: bytes) -> None:
        now = time.monotonic()
        twist = decode(m.Twist, payload)
        with lock:
            cmd[:] = [twist.linear.x, twist.angular.z]
            if math.isfinite(sent[0]):
                latency.append(now - sent[0])
                sent[0] = math.nan  # one answer per odometry message

    transport.reader("/cmd_vel", m.Twist, SENSOR_QOS, on_cmd)
    dt = 1.0 / args.rate
    next_tick = time.monotonic()
    t = 0.0
    while not stop.is_set():
        with lock:
            v, w = cmd
        state[2] += w * dt
        state[0] += v * math.cos(state[2]) * dt
        state[1] += v * math.sin(state[2]) * dt
        t += dt
        walkers = tuple(
            m.Person(
                name=str(k + 1),
                position=m.Point(x=state[0] + 4.0 + 3.0 * k, y=(-1.5 if k % 2 else 1.5)),
                velocity=m.Point(x=0.4),
                reliability=1.0,
            )
            for k in range(args.people)
        )
        people.write(encode(m.People(header=header("odom", time.time()), people=walkers)))
        robot = RobotState(x=state[0], y=state[1], theta=state[2], v=v, omega=w)
        payload = encode(odometry_out(robot, "odom", "base_link", time.time()))
        with lock:
            sent[0] = time.monotonic()
        odom.write(payload)
        next_tick += dt
        delay = next_tick - time.monotonic()
        if delay > 0:
            stop.wait(delay)
        else:
            next_tick = time.monotonic()
    transport.close()
    sys.stdout.write(json.dumps({"latency_s": latency}) + "\n")
    sys.stdout.flush()
    return 0


def base_main(argv: list[str]) -> int:
    """The base process of :func:`bench_bridge` (``python -m heyrobot.robots.ros2._bench_base``)."""
    return _base(argv)
