"""The authors' scenarios: geometry, crowd, limits and end-of-task rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heyrobot.errors import ConfigError, ScenarioError
from heyrobot.robots import Command
from heyrobot.robots.sim import CrowdGroup, PedsimParams, Scene, SimConfig, SimRobot
from heyrobot.scenarios import (
    PAPER_LIMITS,
    FinishRobot,
    PaperCorridorOptions,
    SpawnRegion,
    SpawnRegionFlow,
    make,
    resolve_options,
)
from heyrobot.task import Task


def test_paper_corridor_geometry_and_limits() -> None:
    robot = make("paper_corridor", seed=0)
    assert isinstance(robot, FinishRobot)
    walls = robot.scene.walls
    # hallway_x at x = -3, 46 m long, 6 m wide: walls at y = +-3 from x = 0 to 40, open ends
    assert walls.shape == (2, 2, 2)
    assert sorted(walls[:, :, 1].ravel().tolist()) == [-3.0, -3.0, 3.0, 3.0]
    assert walls[:, :, 0].min() == 0.0 and walls[:, :, 0].max() == 40.0
    cfg = robot.config
    assert cfg.max_time == 30.0 and cfg.robot_radius == 0.325 and cfg.human_radius == 0.3
    assert cfg.limits == PAPER_LIMITS
    assert (PAPER_LIMITS.a_min, PAPER_LIMITS.a_max, PAPER_LIMITS.omega_max) == (-2, 2, 0.8)
    assert robot.scene.start == (0.0, 0.0, 0.0)
    path = robot.scene.task.path
    assert path[0].tolist() == [-10.0, 0.0] and path[-1].tolist() == [50.0, 0.0]


@pytest.mark.parametrize("seed", range(6))
def test_paper_corridor_crowd(seed: int) -> None:
    robot = make("paper_corridor", seed=seed)
    obs = robot.reset()
    assert len(obs.humans) == 8
    goals = robot.human_goals
    assert isinstance(robot.config.social_force, PedsimParams)  # libpedsim's people
    for human, goal in zip(obs.humans, goals, strict=True):
        assert math.hypot(human.x, human.y) >= 5.0  # spawned away from the robot
        assert (human.vx, human.vy) == (0.0, 0.0)  # libpedsim agents start at rest
        if goal[0] > human.x:  # the +x lane: y in [-1, 0], goal 35 m ahead
            assert 3.0 <= human.x <= 15.0 and -1.0 <= human.y <= 0.0
            assert 38.0 <= goal[0] <= 50.0 and -1.0 <= goal[1] <= 0.0
        else:  # the -x lane: y in [0, 1], goal 35 m back
            assert 20.0 <= human.x <= 35.0 and 0.0 <= human.y <= 1.0
            assert -15.0 <= goal[0] <= 0.0 and 0.0 <= goal[1] <= 1.0


def test_both_lanes_are_used() -> None:
    lanes = set()
    for seed in range(4):
        robot = make("paper_corridor", seed=seed)
        obs = robot.reset()
        lanes |= {goal[0] > h.x for h, goal in zip(obs.humans, robot.human_goals, strict=True)}
    assert lanes == {True, False}


@pytest.mark.parametrize("record_after", [0.0, 1.0])
def test_paper_corridor_ends_after_the_robot_passes_x_32(record_after: float) -> None:
    robot = make("paper_corridor", seed=1, humans=0, record_after=record_after)
    robot.reset()
    passed_at = None
    while not robot.done:
        robot.step(Command(a=2.0, omega=0.0))
        if passed_at is None and robot.state.x >= 32.0:
            passed_at = robot.time
            assert robot.success and robot.terminated == (record_after == 0.0)
    assert robot.terminated and robot.success and not robot.truncated
    assert passed_at is not None and robot.time == pytest.approx(passed_at + record_after)
    assert 32.0 + 2.9 * record_after <= robot.state.x < 32.4 + 3.0 * record_after


def test_the_recording_goes_on_one_second_past_the_finish_by_default() -> None:
    options = resolve_options("paper_corridor")
    assert isinstance(options, PaperCorridorOptions) and options.record_after == 1.0
    assert resolve_options("paper_follow").max_time == 20.0
    with pytest.raises(ScenarioError, match="record_after"):
        make("paper_corridor", record_after=-1.0)


def test_paper_corridor_times_out_after_30_s() -> None:
    robot = make("paper_corridor", seed=1, humans=0)
    robot.reset()
    steps = 0
    while not robot.done:
        robot.step(Command(a=0.0, omega=0.0))
        steps += 1
    assert robot.truncated and not robot.success and robot.time == pytest.approx(30.0)
    robot.reset()
    assert _done_and_truncated(robot) == (False, False)


def _done_and_truncated(robot: SimRobot) -> tuple[bool, bool]:
    # Read afresh: a type checker keeps the flags narrowed by the asserts above across reset().
    return robot.done, robot.truncated


def test_speeds_are_libpedsims_normal_draw_not_range_v() -> None:
    """vmax ~ N(1.2, 0.2) (libpedsim), not U(1.14, 1.66) (the file's unused range_v)."""
    region = SpawnRegion(x=(3.0, 15.0), y=(-1.0, 0.0), goal_offset=(35.0, 0.0))
    flow = SpawnRegionFlow(regions=(region,))
    rng = np.random.default_rng(1)
    speeds = np.array([flow.initial(rng).speed for _ in range(4000)])
    assert abs(speeds.mean() - 1.2) < 0.02 and abs(speeds.std() - 0.2) < 0.02
    # 39% of N(1.2, 0.2) lies outside [1.14, 1.66]; a uniform draw there has none.
    outside = np.mean((speeds < 1.14) | (speeds > 1.66))
    assert 0.35 < outside < 0.44


def test_paper_follow_geometry_and_the_person() -> None:
    robot = make("paper_follow", seed=3)
    assert isinstance(robot, FinishRobot) and robot.config.max_time == 20.0
    obs = robot.reset()
    assert len(obs.humans) == 1 and obs.humans[0].id == 0
    person = obs.humans[0]
    assert 12.0 <= person.x <= 14.0 and -5.0 <= person.y <= -2.0
    goal = robot.human_goals[0]
    assert 12.0 <= goal[0] <= 14.0 and goal[1] >= 45.0  # walks up the side hallway
    assert robot.scene.task.follow_id == 0 and len(robot.scene.task.path) >= 2
    walls = robot.scene.walls
    # the junction: the main hallway's walls stop at x = 10 and resume at x = 16
    assert walls.shape == (16, 2, 2)
    side = walls[np.all(np.isclose(walls[:, :, 0], 10.0), axis=1)]
    assert len(side) >= 2  # the side hallway's left wall, up and down
    crowded = make("paper_follow", seed=3, humans=8)
    assert len(crowded.reset().humans) == 9


def test_finish_point_rule() -> None:
    scene = Scene(
        walls=np.zeros((0, 2, 2)),
        task=Task(path=np.array([[0.0, 0.0], [20.0, 0.0]])),
        crowd=(),
    )
    robot = FinishRobot(
        scene, config=SimConfig(max_time=10.0), finish_point=(6.0, 0.0), finish_radius=1.0
    )
    robot.reset(seed=0)
    while not robot.done:
        robot.step(Command(a=1.0, omega=0.0))
    assert robot.success and 5.0 < robot.state.x < 5.5
    with pytest.raises(ConfigError, match="exactly one"):
        FinishRobot(scene, config=SimConfig(), finish_x=3.0, finish_point=(1.0, 1.0))


def test_spawn_region_flow_and_options_validation() -> None:
    flow = SpawnRegionFlow(
        regions=(SpawnRegion(x=(0.0, 2.0), y=(0.0, 1.0), goal_offset=(10.0, 0.0)),),
        keep_clear=(0.0, 0.0),
        clearance=1.0,
    )
    rng = np.random.default_rng(0)
    for _ in range(20):
        leg = flow.initial(rng)
        assert leg.start is not None and math.dist(leg.start, (0.0, 0.0)) >= 1.0
        assert 10.0 <= leg.goal[0] <= 12.0 and leg.speed >= 0.1
    with pytest.raises(ConfigError):
        SpawnRegion(x=(2.0, 1.0), y=(0.0, 1.0), goal_offset=(0.0, 0.0))
    with pytest.raises(ConfigError, match="speed"):
        SpawnRegion(x=(0.0, 1.0), y=(0.0, 1.0), goal_offset=(0.0, 0.0), speed_std=-0.1)
    with pytest.raises(ConfigError):
        SpawnRegionFlow(regions=())
    with pytest.raises(ScenarioError):
        make("paper_corridor", width=1.0)
    with pytest.raises(ScenarioError):
        make("paper_follow", finish_radius=0.0)
    assert resolve_options("paper_corridor").humans == 8
    assert resolve_options("paper_corridor", humans=3).humans == 3
    assert isinstance(CrowdGroup(flow=flow, count=2).flow, SpawnRegionFlow)
