"""The default reward: its terms, the contact split (at fault / passive), walls, termination."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the gym tests need heyrobot[gym]")

from heyrobot.errors import ConfigError
from heyrobot.gym import HeyRobotEnv, RewardWeights

ONLY = dict.fromkeys(f.name for f in dataclasses.fields(RewardWeights))


def only(**weights: float) -> RewardWeights:
    """Every weight 0 except the given ones."""
    return RewardWeights(**{**dict.fromkeys(ONLY, 0.0), **weights})


def test_weights_are_validated() -> None:
    for bad in (-1.0, math.nan, math.inf, True, "1"):
        with pytest.raises(ConfigError, match="RewardWeights.progress"):
            RewardWeights(progress=bad)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        RewardWeights(1.0)  # type: ignore[call-arg]  # keyword-only
    weights = RewardWeights()
    with pytest.raises(dataclasses.FrozenInstanceError):
        weights.progress = 2.0  # type: ignore[misc]


def _speed_action(env: HeyRobotEnv, speed: float, omega: float = 0.0) -> np.ndarray:
    return np.array([2.0 * (speed - env.robot.state.v), omega], dtype=np.float32)


def test_progress_along_the_path_is_the_distance_driven() -> None:
    env = HeyRobotEnv("corridor", scenario_options={"humans": 0}, reward=only(progress=1.0))
    env.reset(seed=0)
    x0 = env.robot.state.x
    total = 0.0
    for _ in range(40):
        _, reward, _, _, info = env.step(_speed_action(env, 1.5))
        assert reward == pytest.approx(info["progress"])
        total += float(reward)
    assert total == pytest.approx(env.robot.state.x - x0)
    assert info["episode_progress"] == pytest.approx(total)
    assert total > 3.0
    env.close()


def test_progress_towards_a_goal_is_the_distance_gained() -> None:
    env = HeyRobotEnv("goal", scenario_options={"humans": 0}, reward=only(progress=2.0))
    env.reset(seed=0)
    goal = np.array(env.robot.scene.task.goal)
    start = np.hypot(*(goal - [env.robot.state.x, env.robot.state.y]))
    total = sum(float(env.step(_speed_action(env, 1.0, 0.3))[1]) for _ in range(20))
    now = np.hypot(*(goal - [env.robot.state.x, env.robot.state.y]))
    assert total == pytest.approx(2.0 * (start - now))
    env.close()


def test_success_is_paid_once_and_terminates() -> None:
    env = HeyRobotEnv("corridor", scenario_options={"humans": 0})
    env.reset(seed=0)
    paid = 0.0
    for _ in range(400):
        _, _, terminated, truncated, info = env.step(_speed_action(env, 3.0))
        paid += info["reward_terms"]["success"]
        if terminated:
            break
    assert terminated and not truncated and info["success"]
    assert info["reward_terms"]["success"] == 10.0
    env.step(_speed_action(env, 3.0))  # stepping on does not pay again
    assert paid == 10.0
    env.close()


def test_effort_term() -> None:
    env = HeyRobotEnv("corridor", reward=only(effort=0.05))
    env.reset(seed=0)
    _, reward, _, _, _ = env.step(np.array([1.0, 0.75], dtype=np.float32))
    assert reward == pytest.approx(-0.05 * 0.1 * ((1.0 / 3.0) ** 2 + (0.75 / 1.5) ** 2))
    env.close()


def _walk_into(env: HeyRobotEnv, speed: float) -> list[dict[str, Any]]:
    """Run until the person has passed the robot; the infos of every step."""
    env.reset(seed=0)
    infos = []
    for _ in range(160):
        *_, info = env.step(_speed_action(env, speed))
        infos.append(info)
    return infos


# The head-on scenario with one person: it walks straight at the robot at 1 m/s and
# neither makes way nor stops.
HEADON = {"humans": 1}


def test_a_person_walking_into_a_robot_standing_still_is_a_passive_contact() -> None:
    env = HeyRobotEnv("headon", scenario_options=HEADON, reward=only(contact_passive=1.0))
    infos = _walk_into(env, speed=0.0)
    last = infos[-1]
    assert (last["contacts_passive"], last["contacts_at_fault"]) == (1, 0)
    began = [i for i in infos if i["reward_terms"]["contact_passive"] != 0.0]
    assert len(began) == 1 and began[0]["reward_terms"]["contact_passive"] == -1.0
    assert began[0]["collision"]  # the simulator saw the same contact
    env.close()


def test_driving_into_a_person_is_the_robots_fault() -> None:
    env = HeyRobotEnv("headon", scenario_options=HEADON, reward=only(contact_at_fault=10.0))
    infos = _walk_into(env, speed=1.0)
    assert (infos[-1]["contacts_at_fault"], infos[-1]["contacts_passive"]) == (1, 0)
    began = [i for i in infos if i["reward_terms"]["contact_at_fault"] != 0.0]
    assert len(began) == 1 and began[0]["reward_terms"]["contact_at_fault"] == -10.0
    assert infos[-1]["episode_min_gap"] < 0.0
    env.close()


def test_creeping_towards_a_person_is_the_robots_fault_too() -> None:
    env = HeyRobotEnv("headon", scenario_options=HEADON)
    infos = _walk_into(env, speed=0.08)  # below 0.1 m/s, but closing on the person
    assert (infos[-1]["contacts_at_fault"], infos[-1]["contacts_passive"]) == (1, 0)
    # Closing more slowly than 0.05 m/s is standing (what a robot at rest measures): the
    # same rule as every report's (heyrobot.metrics.FAULT_CLOSING_THRESHOLD).
    infos = _walk_into(env, speed=0.03)
    assert (infos[-1]["contacts_at_fault"], infos[-1]["contacts_passive"]) == (0, 1)
    env.close()


def test_terminate_on_contact_ends_at_the_robots_fault_only() -> None:
    env = HeyRobotEnv("headon", scenario_options=HEADON, terminate_on_contact=True)
    env.reset(seed=0)
    for _ in range(160):
        *_, terminated, truncated, info = env.step(_speed_action(env, 0.0))
        assert not terminated  # passive contacts never end the episode
    assert info["contacts_passive"] == 1
    env.reset(seed=0)
    for _ in range(160):
        *_, terminated, truncated, info = env.step(_speed_action(env, 1.0))
        if terminated:
            break
    assert terminated and not truncated and info["contacts_at_fault"] == 1
    assert not info["success"]
    env.close()


def test_discomfort_inside_the_intimate_zone() -> None:
    env = HeyRobotEnv("headon", scenario_options=HEADON, reward=only(discomfort=1.0))
    env.reset(seed=0)
    seen = []
    for _ in range(160):
        _, reward, _, _, info = env.step(_speed_action(env, 0.0))
        intrusion = min(max((0.45 - info["min_gap"]) / 0.45, 0.0), 1.0)
        assert reward == pytest.approx(-0.1 * intrusion)
        seen.append(intrusion)
    assert max(seen) == 1.0 and min(seen) == 0.0
    assert any(0.0 < value < 1.0 for value in seen)
    env.close()


def test_wall_contacts_are_counted_and_can_terminate() -> None:
    for terminate in (False, True):
        env = HeyRobotEnv(
            "corridor",
            scenario_options={"humans": 0},
            reward=only(wall_contact=10.0),
            terminate_on_contact=terminate,
        )
        env.reset(seed=0)
        rewards = []
        for k in range(80):
            turning = k < 10  # a quarter turn to the left, then straight into the wall
            action = _speed_action(env, 0.0 if turning else 1.0, 1.5 if turning else 0.0)
            _, reward, terminated, _, info = env.step(action)
            rewards.append(float(reward))
            if terminated:
                break
        assert info["wall_contacts"] == 1
        assert rewards.count(-10.0) == 1 and sum(rewards) == -10.0
        assert terminated is terminate
        env.close()
