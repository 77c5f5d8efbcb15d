"""One definition of the gap and of a contact, in every report of the same episode.

Regression: ``heyrobot demo --robot kobuki-emulator`` printed "nearest person -0.5 m" and
9 s inside 0.45 m, yet 0 contacts. The Turtlebot's collision flag is its bumper, which
cannot see tracked people, and the metrics counted a contact with a person only where that
flag was set. Now a contact is the discs overlapping (``heyrobot.metrics.free_space`` below
0, swept between samples), whatever a backend flags, in the metrics, the demo's lines, the
gym's reward, the Rerun view and the saved episode's summary.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from heyrobot.cli._demo import _safety_line, _status
from heyrobot.episodes import Episode, saved_metrics
from heyrobot.metrics import free_space, step_contacts
from heyrobot.mpc import MPCConfig
from heyrobot.navigator import Navigator, NavigatorConfig
from heyrobot.robots import HumanState
from heyrobot.robots.tracking import ScriptedHumanSource
from heyrobot.robots.turtlebot import emulated_turtlebot
from heyrobot.task import Task
from heyrobot.viz._rerun_data import ContactWatch


@pytest.mark.slow
def test_a_person_walking_into_the_emulated_turtlebot_is_one_contact_in_every_report(
    tmp_path: Path,
) -> None:
    # The robot holds its goal (where it stands) in a corridor too narrow to step aside
    # (it cannot reverse either); someone walks through it at 1 m/s (the emulated people do
    # not make way). Real parts: the driver, the pty, the Kobuki codec.
    walker = HumanState(id=3, x=2.0, y=0.0, vx=-1.0, vy=0.0)
    started: list[float] = []  # the walker waits for the run to start

    def clock() -> float:
        return time.monotonic() - started[0] if started else 0.0

    walls = [[[-5.0, 0.6], [5.0, 0.6]], [[-5.0, -0.6], [5.0, -0.6]]]
    with emulated_turtlebot(
        humans=ScriptedHumanSource([walker], clock=clock),
        obstacles=walls,
        feedback_timeout_s=1.0,
    ) as robot:
        mpc = MPCConfig(limits=robot.limits)
        config = NavigatorConfig(clock="wall")
        task = Task(goal=(0.0, 0.0))
        with Navigator(robot, mpc=mpc, config=config, task=task) as nav:
            statuses: list[str] = []
            started.append(time.monotonic())
            episode = nav.run(
                max_time=8.0,  # a bound; the run ends once the walker is past
                until=lambda obs: all(h.x < obs.robot.x - 1.0 for h in obs.humans),
                on_tick=lambda _: statuses.append(_status(nav)),
            )
    assert not any(t.collision for t in episode.ticks)  # the bumper saw nothing
    m = episode.metrics()
    assert m.min_distance < -0.2  # they walked right through the robot's disc
    assert (m.at_fault_contacts, m.passive_contacts) == (0, 1)  # standing: passive
    assert m.collisions == 1
    # The demo's lines say the same.
    line = _safety_line(episode)
    assert "0 at-fault contact(s)" in line and "1 passive" in line
    assert f"closest {m.min_distance:.2f} m" in line
    assert any("(in contact)" in s for s in statuses), statuses
    # The Rerun view's contact events (from the ticks, as a replay sees them).
    watch = ContactWatch()
    events = []
    for tick in episode.ticks:
        people = [
            (i, float(p[0]), float(p[1]), float(r))
            for i, p, r in zip(tick.human_ids, tick.humans, tick.human_radii, strict=True)
        ]
        state = np.array([tick.state.x, tick.state.y, tick.state.theta, tick.state.v])
        events += watch.step(state, episode.robot_radius, people)
    assert [(pid, kind) for pid, kind, _ in events] == [(3, "passive")]
    # The saved episode's summary.
    episode.save(tmp_path / "walk.episode.npz")
    stored = saved_metrics(tmp_path / "walk.episode.npz")
    assert stored is not None
    assert (stored["at_fault_contacts"], stored["passive_contacts"]) == (0, 1)
    assert Episode.load(tmp_path / "walk.episode.npz").metrics() == m


def test_the_gap_is_the_centre_distance_minus_both_radii() -> None:
    gaps = free_space((0.0, 0.0), [[1.0, 0.0], [0.0, -0.4], [3.0, 4.0]], [0.3, 0.3, 0.5], 0.3)
    assert gaps.tolist() == pytest.approx([0.4, -0.2, 4.2])
    assert math.isnan(free_space((0.0, 0.0), [[math.nan, 0.0]], 0.3, 0.3)[0])


def test_a_contact_begins_once_and_is_found_between_samples() -> None:
    limit = 0.6
    # Passing through the robot between two samples (1.2 m per step): a contact begins.
    touching, began = step_contacts((0.0, 0.0), (0.0, 0.0), [[0.6, 0.0]], [[-0.6, 0.0]], limit)
    assert touching.tolist() == [True] and began.tolist() == [True]
    # Already overlapping at the step's start: touching, but it does not begin again.
    touching, began = step_contacts((0.0, 0.0), (0.0, 0.0), [[0.3, 0.0]], [[0.2, 0.0]], limit)
    assert touching.tolist() == [True] and began.tolist() == [False]
    # Someone new (no start) appearing on the robot begins one; a jump is not swept.
    _, began = step_contacts((0.0, 0.0), (0.0, 0.0), [[math.nan, math.nan]], [[0.1, 0.0]], limit)
    assert began.tolist() == [True]
    touching, _ = step_contacts((0.0, 0.0), (0.0, 0.0), [[5.0, 0.0]], [[-5.0, 0.0]], limit)
    assert touching.tolist() == [False]
