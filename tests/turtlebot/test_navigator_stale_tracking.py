"""The whole stack: when the people tracker goes silent or sends only junk, the Navigator
brakes instead of driving into a room it believes empty."""

from __future__ import annotations

import json
import math
import socket
import threading
import time

from heyrobot.navigator import Navigator
from heyrobot.robots.tracking import UdpJsonHumanSource
from heyrobot.robots.turtlebot import KobukiEmulator, emulated_turtlebot
from heyrobot.task import Task

PERSON = (2.2, 0.0)


def _feed(address: tuple[str, int], stop: threading.Event, good_for_s: float) -> None:
    """A person standing at ``PERSON`` for ``good_for_s``, then only junk datagrams."""
    started = time.monotonic()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        while not stop.is_set():
            now = time.monotonic() - started
            if now < good_for_s:
                body = {"t": now, "humans": [{"id": 7, "x": PERSON[0], "y": PERSON[1]}]}
                sock.sendto(json.dumps(body).encode(), address)
            else:
                sock.sendto(b"[" * 5000, address)  # deep nesting: once killed the receiver
                sock.sendto(json.dumps({"t": 1e100, "humans": []}).encode(), address)
            stop.wait(0.05)


def test_the_robot_brakes_when_tracking_goes_stale_instead_of_driving_onto_a_person() -> None:
    stop = threading.Event()
    with UdpJsonHumanSource() as source:  # default TrackerConfig: stale after 0.5 s
        feeder = threading.Thread(target=_feed, args=(source.address, stop, 1.0), daemon=True)
        feeder.start()
        try:
            with emulated_turtlebot(
                humans=source,
                emulator=KobukiEmulator(),
                feedback_timeout_s=1.0,
            ) as robot:
                # the person stands on the goal
                with Navigator(robot, task=Task(goal=PERSON)) as nav:
                    episode = nav.run(max_time=5.0)
        finally:
            stop.set()
            feeder.join(timeout=5)
        assert source.rejected > 0
    faulty = [t for t in episode.ticks if t.faults]
    assert faulty, "a silent tracker must show as a fault"
    assert any("stale" in f or "no valid" in f for f in faulty[0].faults)
    assert all(t.status == "brake" for t in faulty)
    # The robot never got closer than the person's disc plus its own, and ends at rest.
    radius = nav.mpc_config.robot_radius + 0.3
    closest = min(math.hypot(t.state.x - PERSON[0], t.state.y - PERSON[1]) for t in episode.ticks)
    assert closest > radius
    assert abs(episode.ticks[-1].state.v) < 0.05
