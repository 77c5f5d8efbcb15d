"""A learner trains on the environment: reward rises within a few thousand steps (a linear
policy and the cross-entropy method, numpy only), and Stable-Baselines3's own checker accepts
the environment when SB3 is installed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym tests need heyrobot[gym]")

from gymnasium.wrappers import TimeLimit  # noqa: E402

from heyrobot.gym import HeyRobotEnv  # noqa: E402

FEATURES = ("v", "heading_sin", "goal_y")


def _episode(env: Any, theta: np.ndarray, index: list[int]) -> tuple[float, int]:
    """Return and length of one episode of ``tanh(W @ [1, features])``."""
    weights = theta.reshape(2, len(index) + 1)
    obs, _ = env.reset(seed=0)
    total, steps = 0.0, 0
    while True:
        features = np.concatenate(([1.0], obs[index] / np.array([3.0, 1.0, 8.0])))
        action = np.tanh(weights @ features).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        steps += 1
        if terminated or truncated:
            return total, steps


def test_the_cross_entropy_method_learns_to_drive_to_the_goal(hall_scenario: str) -> None:
    # The empty hall, the goal 8 m ahead; 4 s episodes in [-1, 1] actions. All-zero weights
    # mean a = (a_min + a_max) / 2 < 0: the robot backs into the wall behind it.
    base = HeyRobotEnv(hall_scenario, normalize_actions=True)
    env = TimeLimit(base, max_episode_steps=40)
    index = [base.layout.index(name) for name in FEATURES]
    rng = np.random.default_rng(0)
    size = 2 * (len(index) + 1)
    mean, std = np.zeros(size), np.ones(size)
    start, _ = _episode(env, mean, index)
    steps, history = 0, [start]
    for _ in range(6):
        population = mean + std * rng.standard_normal((12, size))
        results = [_episode(env, theta, index) for theta in population]
        steps += sum(length for _, length in results)
        returns = np.array([value for value, _ in results])
        elite = population[np.argsort(returns)[-3:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05
        history.append(_episode(env, mean, index)[0])
    env.close()
    assert 1000 <= steps <= 3000
    assert start < 0.0  # the wall behind it
    # Learned: 8 m of progress and the success bonus (10), less effort.
    assert history[-1] > 15.0 and history[-1] > start + 20.0


def test_stable_baselines3_check_env_accepts_the_env() -> None:
    env_checker = pytest.importorskip(
        "stable_baselines3.common.env_checker",
        reason="Stable-Baselines3 is not installed (pip install stable-baselines3)",
    )
    env = HeyRobotEnv("corridor", normalize_actions=True)
    env_checker.check_env(env, warn=True)
    env.close()
