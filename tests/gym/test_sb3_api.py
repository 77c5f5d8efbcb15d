"""MPCPolicy as Stable-Baselines3 users call it: ``predict`` on flat observations, on wrapped
environments and on vector environments."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym tests need heyrobot[gym]")

from gymnasium import ActionWrapper, spaces  # noqa: E402
from gymnasium.wrappers import ClipAction, RescaleAction  # noqa: E402

from heyrobot.errors import ConfigError  # noqa: E402
from heyrobot.gym import HeyRobotEnv, MPCPolicy  # noqa: E402

UNIT_LOW = np.full(2, -1.0, dtype=np.float32)
UNIT_HIGH = np.full(2, 1.0, dtype=np.float32)


def _states(env: Any) -> tuple[float, ...]:
    state = env.unwrapped.robot.state
    return (state.x, state.y, state.theta, state.v)


def _drive(env: Any, steps: int, seed: int) -> tuple[list[np.ndarray], tuple[float, ...]]:
    """``steps`` MPC actions through ``predict``; the actions and the final true state."""
    actions = []
    with MPCPolicy(env) as policy:
        obs, _ = env.reset(seed=seed)
        for _ in range(steps):
            action, state = policy.predict(obs, deterministic=True)
            assert state is None
            assert env.action_space.contains(action)
            actions.append(action)
            obs, *_ = env.step(action)
    return actions, _states(env)


def test_predict_plans_from_the_observation_it_is_given() -> None:
    env = gymnasium.make("heyrobot/Corridor-v0")
    with MPCPolicy(env) as policy, MPCPolicy(env) as other:
        obs, _ = env.reset(seed=1)
        action, state = policy.predict(obs, state=None, episode_start=True, deterministic=True)
        assert state is None and action.shape == (2,) and action.dtype == np.float32
        np.testing.assert_array_equal(action, other.act())  # the same simulator observation
        batch, _ = policy.predict(obs[None, :])  # a batch of one, as SB3 passes it
        assert batch.shape == (1, 2)
        stale = obs.copy()
        obs, *_ = env.step(action)
        # Not the environment's latest: refused, never answered for another state.
        with pytest.raises(ConfigError, match="not the latest"):
            policy.predict(stale)
        changed = obs.copy()
        changed[0] += 0.5
        with pytest.raises(ConfigError, match="not the latest"):
            policy.predict(changed)
        with pytest.raises(ConfigError, match="shape"):
            policy.predict(obs[:10])
        with pytest.raises(ConfigError, match="numbers"):
            policy.predict("forward")
        assert env.action_space.contains(policy.predict(obs)[0])
    env.close()


@pytest.mark.parametrize("wrap", ["rescale", "normalize", "clip"])
def test_actions_are_in_the_wrapped_action_space(wrap: str) -> None:
    raw = gymnasium.make("heyrobot/Corridor-v0")
    expected_actions, expected = _drive(raw, 15, seed=2)
    env: Any
    if wrap == "rescale":
        env = RescaleAction(gymnasium.make("heyrobot/Corridor-v0"), UNIT_LOW, UNIT_HIGH)
    elif wrap == "normalize":
        env = gymnasium.make("heyrobot/Corridor-v0", normalize_actions=True)
    else:
        env = ClipAction(gymnasium.make("heyrobot/Corridor-v0"))
    actions, reached = _drive(env, 15, seed=2)
    if wrap == "clip":
        np.testing.assert_allclose(actions, expected_actions, atol=1e-6)
    else:
        assert all(np.all(np.abs(a) <= 1.0) for a in actions)
        low, high = raw.unwrapped.action_bounds
        unit = [2.0 * (a - low) / (high - low) - 1.0 for a in expected_actions]
        np.testing.assert_allclose(actions, unit, atol=1e-5)  # the physical ones, mapped
        assert max(abs(a[0]) for a in expected_actions) > 1.0  # physical units go beyond 1
    # The same drive as in physical units (float32 round trips aside).
    assert reached == pytest.approx(expected, abs=1e-4)
    raw.close()
    env.close()


def test_an_action_wrapper_it_cannot_invert_is_refused() -> None:
    class Doubled(ActionWrapper[Any, Any, Any]):
        def __init__(self, env: Any) -> None:
            super().__init__(env)
            self.action_space = spaces.Box(-10.0, 10.0, shape=(2,), dtype=np.float32)

        def action(self, action: Any) -> Any:
            return 2.0 * action

    env = Doubled(HeyRobotEnv("corridor"))
    with pytest.raises(ConfigError, match="Doubled"):
        MPCPolicy(env)
    env.close()


def test_a_vector_env_gets_one_mpc_per_sub_env() -> None:
    seeds = [0, 1]
    single = [_drive(HeyRobotEnv("corridor"), 12, seed=s)[1] for s in seeds]

    envs = gymnasium.vector.SyncVectorEnv(
        [lambda: RescaleAction(HeyRobotEnv("corridor"), UNIT_LOW, UNIT_HIGH)] * 2
    )
    with MPCPolicy(envs) as policy:
        assert policy.num_envs == 2
        obs, _ = envs.reset(seed=seeds)
        starts = np.ones(2, dtype=bool)
        for _ in range(12):
            actions, state = policy.predict(obs, episode_start=starts)
            assert state is None and actions.shape == (2, 2)
            assert envs.action_space.contains(actions)  # the rescaled space, [-1, 1]
            obs, _, terminated, truncated, _ = envs.step(actions)
            starts = terminated | truncated
        reached = [_states(sub) for sub in envs.envs]
        assert len(policy.last_plans) == 2 and all(p is not None for p in policy.last_plans)
        with pytest.raises(ConfigError, match=r"\(2, n_obs\)"):
            policy.predict(obs[0])  # one observation for two sub-environments
    for got, want in zip(reached, single, strict=True):
        assert got == pytest.approx(want, abs=1e-4)
    envs.close()


def test_episode_start_resets_that_sub_env_only() -> None:
    envs = gymnasium.vector.SyncVectorEnv([lambda: HeyRobotEnv("corridor")] * 2)
    with MPCPolicy(envs) as policy:
        obs, _ = envs.reset(seed=[3, 4])
        for _ in range(8):
            obs, *_ = envs.step(policy.predict(obs)[0])
        before = policy.last_plans
        # A fresh policy on the same observations: what a reset MPC answers.
        with MPCPolicy(envs) as fresh:
            expected = fresh.act()
        actions, _ = policy.predict(obs, episode_start=[True, False])
        np.testing.assert_allclose(actions[0], expected[0], atol=1e-6)
        assert policy.last_plans[1] is not before[1]
    envs.close()


def test_an_episode_through_autoresets_reaches_the_goal() -> None:
    # The loop SB3's evaluate_policy runs: batched predict, step, episode_start from done.
    envs = gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make("heyrobot/Goal-v0", normalize_actions=True)] * 2
    )
    with MPCPolicy(envs) as policy:
        obs, _ = envs.reset(seed=[0, 1])
        starts = np.ones(2, dtype=bool)
        finished: list[bool] = []
        for _ in range(400):
            actions, _ = policy.predict(obs, episode_start=starts)
            obs, _, terminated, truncated, info = envs.step(actions)
            starts = terminated | truncated
            finished += [bool(s) for s, done in zip(info["success"], starts, strict=True) if done]
            if len(finished) >= 2:
                break
    assert finished[:2] == [True, True]
    envs.close()


def test_a_vector_env_in_other_processes_is_refused() -> None:
    class Remote:  # what AsyncVectorEnv offers: a count, no sub-environments here
        num_envs = 2

    with pytest.raises(ConfigError, match="SyncVectorEnv"):
        MPCPolicy(Remote())


class _SameStepAutoreset:
    """The part of SB3's ``DummyVecEnv`` the policy meets: ``num_envs``, ``envs``, and a
    ``step`` that resets a finished sub-environment at once, returning its first
    observation (``evaluate_policy`` then passes ``episode_start=True`` for it)."""

    def __init__(self, envs: list[Any]) -> None:
        self.envs = envs
        self.num_envs = len(envs)

    def reset(self, seeds: list[int]) -> np.ndarray:
        return np.stack([env.reset(seed=s)[0] for env, s in zip(self.envs, seeds, strict=True)])

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[bool]]:
        rows, dones, successes = [], [], []
        for env, action in zip(self.envs, actions, strict=True):
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if done:
                successes.append(bool(info["success"]))
                obs, _ = env.reset()
            rows.append(obs)
            dones.append(done)
        return np.stack(rows).astype(np.float32), np.array(dones), successes


def test_an_evaluate_policy_loop_with_same_step_autoresets() -> None:
    venv = _SameStepAutoreset(
        [gymnasium.make("heyrobot/Goal-v0", normalize_actions=True) for _ in range(2)]
    )
    with MPCPolicy(venv) as policy:
        obs = venv.reset([0, 1])
        starts = np.ones(2, dtype=bool)
        finished: list[bool] = []
        for _ in range(400):
            actions, state = policy.predict(obs, state=None, episode_start=starts)
            assert state is None
            obs, starts, successes = venv.step(actions)
            finished += successes
            if len(finished) >= 3:
                break
    assert finished[:3] == [True, True, True]
    for env in venv.envs:
        env.close()
