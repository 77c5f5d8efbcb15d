"""A courteous robot: it steps out of the way of people walking at it, stops at its goal."""

from __future__ import annotations

import numpy as np
import pytest

from heyrobot import scenarios
from heyrobot.costs import Behavior
from heyrobot.navigator import Episode, FixedLatency, Navigator, NavigatorConfig
from heyrobot.robots.sim import Scene, SimRobot
from heyrobot.task import Task

CONFIG = NavigatorConfig(clock="simulated", latency=FixedLatency(seconds=0.0))


def _run(name: str, max_time: float, **options: object) -> Episode:
    robot = scenarios.make(name, seed=0, **options)
    with Navigator(robot, config=CONFIG, seed=0) as nav:
        return nav.run(max_time=max_time)


def _people(name: str, t: float, **options: object) -> np.ndarray:
    robot = scenarios.make(name, seed=0, **options)
    try:
        robot.reset(seed=0)
        obs = None
        from heyrobot.robots import Command

        for _ in range(int(round(t / robot.dt))):
            obs = robot.step(Command(a=0.0, omega=0.0))
        assert obs is not None
        return np.array([(h.x, h.y) for h in obs.humans])
    finally:
        robot.close()


def test_standing_sends_a_person_straight_through_the_robot() -> None:
    # Nobody making way: a robot that stays where it is gets walked into after ~6 s.
    start = _people("standing", 0.1)
    assert np.allclose(start[:, 1], 0.0) and start[0, 0] > 7.0
    later = _people("standing", 6.5)
    assert abs(later[0, 0]) < 0.5  # at the robot's start


def test_a_robot_at_its_goal_steps_aside_and_comes_back() -> None:
    episode = _run("standing", 14.0)
    m = episode.metrics()
    assert m.collisions == 0 and m.passive_contacts == 0 and m.at_fault_contacts == 0
    offsets = np.hypot(episode.states[:, 0], episode.states[:, 1])
    assert offsets.max() > 0.6  # out of the person's path
    assert offsets[-1] < 0.3  # and back at its goal once they passed


def test_overtaking_catches_up_on_the_robots_line() -> None:
    people = _people("overtaking", 0.1)
    assert np.allclose(people[:, 1], 0.0) and people[0, 0] < -4.0
    assert scenarios.make("overtaking", seed=0).config.limits.v_max < 1.6  # slower than them


def test_a_slow_robot_lets_a_faster_person_pass() -> None:
    episode = _run("overtaking", 9.0)
    m = episode.metrics()
    assert m.collisions == 0 and m.passive_contacts == 0 and m.at_fault_contacts == 0
    # The person walked past it: behind at the start, ahead at the end.
    assert episode.ticks[0].humans[0, 0] < episode.states[0, 0]
    assert episode.ticks[-1].humans[0, 0] > episode.states[-1, 0]


def test_crossing_groups_cross_on_the_path_one_after_the_other() -> None:
    # The group walking across is on the path after 5 s, the head-on one just after.
    at_five = _people("crossing_groups", 5.0)
    assert len(at_five) == 6
    assert np.all(np.abs(at_five[1::2, 1]) < 0.2)  # across, on the path
    assert np.all(at_five[0::2, 0] > 1.5)  # head-on, not yet at the crossing
    later = _people("crossing_groups", 7.0)
    assert np.all(np.abs(later[0::2, 0]) < 0.7)  # head-on, at the crossing
    assert np.all(later[1::2, 1] > 2.0)  # across, gone on


@pytest.mark.parametrize("planner", ["single", "tmpc"])
def test_crossing_groups_are_passed_without_contact(planner: str) -> None:
    from heyrobot.cli._args import planner_factory

    robot = scenarios.make("crossing_groups", seed=0)
    with Navigator(robot, config=CONFIG, seed=0, planner=planner_factory(planner)) as nav:
        episode = nav.run(max_time=12.0)
    m = episode.metrics()
    assert m.success and m.collisions == 0 and m.at_fault_contacts == 0


def test_a_robot_given_a_goal_stops_there_and_stays() -> None:
    # The default goal behaviour tracks v_ref = 2.5 m/s: without the taper the robot
    # reached a goal 2 m ahead at speed and went on past it.
    scene = Scene(start=(0.0, 0.0, 0.0), task=Task(goal=(2.0, 0.0)), success="none")
    with Navigator(SimRobot(scene), config=CONFIG, behavior=Behavior.default("goal")) as nav:
        episode = nav.run(max_time=10.0)
    distance = np.hypot(episode.states[:, 0] - 2.0, episode.states[:, 1])
    settled = episode.times >= 5.0
    assert distance[settled].max() < 0.3
    assert np.abs(episode.states[settled, 3]).max() < 0.1
