"""SimRobot: the contract, determinism, collisions, episodes and the crowd's safety rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heyrobot.errors import ConfigError, RobotError
from heyrobot.robots import Command, RobotInterface
from heyrobot.robots.sim import (
    CrowdGroup,
    ObservationNoise,
    RouteFlow,
    Scene,
    SimConfig,
    SimRobot,
    SocialForceParams,
    polygon,
)
from heyrobot.scenarios import make, names
from heyrobot.task import Task
from heyrobot.testing import check_robot


@pytest.mark.parametrize("name", names())
def test_every_scenario_passes_the_contract_checker(name: str) -> None:
    check_robot(make(name, seed=3))


def test_sim_robot_is_a_robot_interface() -> None:
    assert isinstance(make("corridor"), RobotInterface)


def _run(robot: SimRobot, steps: int, *, seed: int | None = None) -> np.ndarray:
    robot.reset(seed=seed)
    rows = []
    for k in range(steps):
        obs = robot.step(Command(a=0.8 if k < 20 else 0.0, omega=0.1 * math.sin(0.1 * k)))
        rows.append([obs.robot.x, obs.robot.y] + [c for h in obs.humans for c in (h.x, h.y, h.vx)])
    return np.array(rows)


@pytest.mark.parametrize("name", ["corridor", "open_crowd", "crossing", "follow", "goal"])
def test_same_seed_gives_the_same_run(name: str) -> None:
    first = _run(make(name, seed=11), 80)
    second = _run(make(name, seed=11), 80)
    np.testing.assert_array_equal(first, second)


def test_different_seeds_give_different_crowds() -> None:
    a = make("corridor", seed=1).reset()
    b = make("corridor", seed=2).reset()
    assert [(h.x, h.y) for h in a.humans] != [(h.x, h.y) for h in b.humans]


def test_reset_with_a_seed_repeats_and_without_continues() -> None:
    robot = make("open_crowd", seed=5)
    first = _run(robot, 30)
    again = _run(robot, 30, seed=5)
    np.testing.assert_array_equal(first, again)
    following = _run(robot, 30)
    assert not np.array_equal(again[:, 2:], following[:, 2:])


def test_step_before_reset_after_close_and_bad_commands_raise() -> None:
    robot = make("corridor", seed=0)
    with pytest.raises(RobotError, match="reset"):
        robot.step(Command.zero())
    robot.reset()
    with pytest.raises(RobotError, match="finite"):
        robot.step(Command(a=math.nan, omega=0.0))
    robot.close()
    robot.close()
    with pytest.raises(RobotError, match="closed"):
        robot.reset()


def test_robot_follows_the_shared_unicycle_model_with_limits() -> None:
    robot = make("corridor", seed=0, humans=0)
    obs = robot.reset()
    x = obs.robot.as_array()
    for _ in range(5):
        obs = robot.step(Command(a=10.0, omega=0.0))  # clipped to a_max = 2
        x = robot.model.step(x, np.array([10.0, 0.0]), robot.dt)
    np.testing.assert_allclose(obs.robot.as_array(), x)
    assert obs.robot.v == pytest.approx(1.0)
    assert obs.time == pytest.approx(0.5)


def test_corridor_matches_the_paper() -> None:
    robot = make("corridor", seed=0)
    obs = robot.reset()
    path = robot.scene.task.path
    length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    assert length == pytest.approx(35.0)
    assert np.allclose(path[:, 1], 0.0)
    assert (obs.robot.x, obs.robot.y, obs.robot.v) == (path[0, 0], path[0, 1], 0.0)
    assert len(obs.humans) == 10
    directions = {np.sign(h.vx) for h in obs.humans}
    assert directions == {-1.0, 1.0}  # people walk both ways
    # At the start, the two long walls and the near end wall are within 8 m.
    assert obs.obstacles.shape == (3, 2, 2)


def test_driving_to_the_end_of_the_empty_corridor_succeeds() -> None:
    robot = make("corridor", seed=0, humans=0)
    robot.reset()
    while not robot.done:
        robot.step(Command(a=2.0, omega=0.0))
    assert robot.success and robot.terminated and not robot.truncated
    assert robot.collisions == 0
    # 1.5 s to reach 3 m/s (2.25 m), then 3 m/s until 1 m before the end of 35 m.
    assert robot.time == pytest.approx(1.5 + (35.0 - 1.0 - 2.25) / 3.0, abs=0.11)


def test_time_limit_truncates_the_episode() -> None:
    robot = make("corridor", seed=0, max_time=1.0)
    robot.reset()
    for _ in range(10):
        robot.step(Command.zero())
    assert robot.done and robot.truncated and not robot.success


def test_driving_into_a_wall_is_recorded_not_prevented() -> None:
    robot = make("corridor", seed=0, humans=0)
    robot.reset()
    for _ in range(11):
        robot.step(Command(a=0.0, omega=1.5))  # turn to face the wall at y = 2.25
    flags = [robot.step(Command(a=2.0, omega=0.0)).collision for _ in range(30)]
    assert any(flags)
    assert robot.collisions == 1  # one contact event, however many steps it lasts
    assert robot.state.y > 2.25  # the simulator does not stop the robot


def test_a_person_walking_into_the_robot_is_a_collision() -> None:
    scene = Scene(
        walls=polygon([(-10, -5), (10, -5), (10, 5), (-10, 5)]),
        start=(0.0, 0.0, 0.0),
        crowd=(CrowdGroup(flow=RouteFlow(waypoints=((5.0, 0.0), (-5.0, 0.0))), count=1),),
    )
    blind = SimConfig(social_force=SocialForceParams(robot_strength=0.0, fluctuation_std=0.0))
    robot = SimRobot(scene, config=blind, seed=0)
    robot.reset()
    hits = [robot.step(Command.zero()).collision for _ in range(60)]
    assert any(hits) and robot.collisions == 1
    # With the robot's repulsion the same person walks around it.
    polite = SimRobot(scene, config=SimConfig(), seed=0)
    polite.reset()
    assert not any(polite.step(Command.zero()).collision for _ in range(100))


def test_pedestrians_stay_inside_the_walls_and_apart() -> None:
    robot = make("corridor", seed=4, humans=30)
    robot.reset()
    length, half = 40.0, 2.25
    worst_gap = math.inf
    for k in range(400):
        robot.step(Command(a=0.5 if k < 10 else 0.0, omega=0.0))
        pos = np.array([(h.x, h.y) for h in robot.humans])
        r = robot.config.human_radius
        assert np.all(np.abs(pos[:, 1]) <= half - r + 1e-9)
        assert np.all((pos[:, 0] >= r - 1e-9) & (pos[:, 0] <= length - r + 1e-9))
        gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1)) - 2 * r
        np.fill_diagonal(gaps, np.inf)
        worst_gap = min(worst_gap, float(gaps.min()))
    assert worst_gap > -0.01


def test_pedestrians_never_pass_through_furniture() -> None:
    robot = make("goal", seed=2, humans=12)
    robot.reset()
    boxes = [(4.0, 3.0, 1.6, 1.0), (7.5, 7.0, 1.2, 1.2), (10.0, 3.5, 1.0, 2.0)]
    boxes.append((4.5, 7.0, 0.8, 0.8))
    for _ in range(300):
        robot.step(Command.zero())
        for h in robot.humans:
            for cx, cy, w, d in boxes:
                assert not (abs(h.x - cx) < w / 2 and abs(h.y - cy) < d / 2)
            assert 0.3 - 1e-9 <= h.x <= 13.7 + 1e-9 and 0.3 - 1e-9 <= h.y <= 9.7 + 1e-9


def test_pedestrians_reach_their_goals_and_re_enter() -> None:
    robot = make("corridor", seed=6)
    robot.reset()
    seen: set[int] = set()
    for _ in range(500):
        seen |= {h.id for h in robot.step(Command.zero()).humans}
    # A person who reaches an end re-enters as a new track: ids beyond the first ten appear,
    # while the density stays at ten people.
    assert len(robot.humans) == 10
    assert len(seen) >= 15


def test_wandering_pedestrians_reach_their_goals() -> None:
    robot = make("open_crowd", seed=3)
    robot.reset()
    goals = robot.human_goals
    for _ in range(300):
        robot.step(Command.zero())
    changed = np.any(robot.human_goals != goals, axis=1)
    # In 30 s most of the 20 people reached at least one goal 3-25 m away at about 1.1 m/s.
    assert changed.mean() > 0.7
    assert robot.arrivals >= int(changed.sum())


def test_the_person_to_follow_walks_its_route_and_stops() -> None:
    robot = make("follow", seed=1, humans=0)
    obs = robot.reset()
    assert robot.scene.task.follow_id == 0
    for _ in range(450):
        obs = robot.step(Command.zero())
    leader = next(h for h in obs.humans if h.id == 0)
    assert math.hypot(leader.x - 21.0, leader.y + 3.0) < 0.6
    assert math.hypot(leader.vx, leader.vy) < 0.2


def test_follow_succeeds_next_to_the_stopped_person() -> None:
    robot = make("follow", seed=1, humans=0)
    robot.reset()
    for _ in range(450):
        robot.step(Command.zero())
    assert not robot.success  # the robot stayed at the start
    robot._state[:2] = (20.0, -2.0)  # teleport next to the person to test the rule
    robot.step(Command.zero())
    assert robot.success


def test_observation_noise_changes_what_is_seen_not_the_world() -> None:
    clean = make("corridor", seed=9)
    noisy = make("corridor", seed=9, noise=ObservationNoise(human_position_std=0.1))
    a, b = clean.reset(), noisy.reset()
    for _ in range(20):
        a, b = clean.step(Command.zero()), noisy.step(Command.zero())
    np.testing.assert_array_equal(
        [(h.x, h.y) for h in clean.humans], [(h.x, h.y) for h in noisy.humans]
    )
    error = np.array([(p.x - q.x, p.y - q.y) for p, q in zip(a.humans, b.humans, strict=True)])
    assert 0.03 < float(np.std(error)) < 0.3


def test_obstacles_are_walls_within_the_radius() -> None:
    robot = make("goal", seed=0, obstacle_radius=3.0)
    obs = robot.reset()
    starts_and_ends = obs.obstacles.reshape(-1, 2, 2)
    for segment in starts_and_ends:
        a, b = segment
        t = np.clip(np.dot((1.0, 1.0) - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        assert np.hypot(*((1.0, 1.0) - (a + t * (b - a)))) < 3.0
    # From the start (1, 1): two room walls and the near two sides of the table whose
    # corner (3.2, 2.5) is 2.66 m away; its far corners are more than 3 m away.
    assert len(obs.obstacles) == 2 + 2


def test_sensing_radius_limits_the_observed_people() -> None:
    far = make("open_crowd", seed=0).reset()
    near = make("open_crowd", seed=0, sensing_radius=6.0).reset()
    assert len(near.humans) < len(far.humans)
    assert all(math.hypot(h.x - near.robot.x, h.y - near.robot.y) < 6.0 for h in near.humans)


def test_invalid_configuration_raises_config_error() -> None:
    with pytest.raises(ConfigError, match="dt"):
        SimConfig(dt=0.0)
    with pytest.raises(ConfigError, match="path_end"):
        Scene(success="path_end", task=Task())
    with pytest.raises(ConfigError, match=">= 0"):
        ObservationNoise(human_position_std=-1.0)


def test_obstacles_follow_the_robot() -> None:
    robot = make("corridor", seed=0, obstacle_radius=5.0)
    obs = robot.reset()
    for _ in range(60):
        obs = robot.step(Command(a=1.0, omega=0.0))
    x = obs.robot.x
    # The two long walls are always near; the end walls at x = 0 and x = 40 only within 5 m.
    expected = 2 + (x < 5.0) + (x > 35.0)
    assert len(obs.obstacles) == expected
    segments = robot.scene.all_segments
    a, b = segments[:, 0], segments[:, 1]
    p = np.array([obs.robot.x, obs.robot.y])
    t = np.clip(np.einsum("mi,mi->m", p - a, b - a) / np.einsum("mi,mi->m", b - a, b - a), 0, 1)
    near = np.hypot(*(p - (a + t[:, None] * (b - a))).T) < 5.0
    np.testing.assert_array_equal(obs.obstacles, segments[near])
