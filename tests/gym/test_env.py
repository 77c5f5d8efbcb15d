"""The Gymnasium environments: registration, API conformance, determinism, spaces, rendering."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym tests need heyrobot[gym]")

from gymnasium import Env  # noqa: E402
from gymnasium.spaces import Box  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import heyrobot.gym as hg  # noqa: E402
from heyrobot import scenarios  # noqa: E402
from heyrobot.errors import ConfigError, MissingExtraError, ScenarioError  # noqa: E402
from heyrobot.gym import HeyRobotEnv, ObservationLayout, env_id, env_ids  # noqa: E402

IDS = sorted(env_ids())

# What check_env may say about these environments: it is handed gymnasium.make's wrapped env
# (as users do), and the actions are in physical units (RescaleAction gives [-1, 1]).
EXPECTED_WARNINGS = (
    "is different from the unwrapped version",
    "we recommend using a symmetric and normalized space",
)


def _check(env: Env) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)  # also builds and renders an env in every declared render mode
    unexpected = [
        str(w.message) for w in caught if not any(t in str(w.message) for t in EXPECTED_WARNINGS)
    ]
    assert unexpected == []


def test_every_scenario_has_an_env() -> None:
    assert set(env_ids().values()) == set(scenarios.names())
    assert "heyrobot/Corridor-v0" in IDS
    assert "heyrobot/OpenCrowd-v0" in IDS


def test_ids_are_the_names_in_camel_case() -> None:
    assert env_id("corridor") == "heyrobot/Corridor-v0"
    assert env_id("open_crowd") == "heyrobot/OpenCrowd-v0"
    assert env_id("my_big_hall2") == "heyrobot/MyBigHall2-v0"


def test_register_envs_is_idempotent() -> None:
    assert hg.register_envs() == ()
    assert sorted(env_ids()) == IDS


def test_make_with_the_module_prefix_imports_heyrobot_gym() -> None:
    env = gymnasium.make("heyrobot.gym:heyrobot/Goal-v0")
    assert isinstance(env.unwrapped, HeyRobotEnv)
    env.close()


@pytest.mark.parametrize("gym_id", IDS)
def test_check_env_passes(gym_id: str) -> None:
    env = gymnasium.make(gym_id)
    _check(env)
    env.close()


def test_a_scenario_registered_later_gets_an_env(hall_scenario: str) -> None:
    added = hg.register_envs()
    assert added == (env_id(hall_scenario),) == ("heyrobot/GymTestHall-v0",)
    env = gymnasium.make("heyrobot/GymTestHall-v0")
    _check(env)
    obs, info = env.reset(seed=0)
    layout = env.unwrapped.layout
    assert obs[layout.blocks["people"]].tolist() == [0.0] * 6 * layout.n_people  # nobody there
    assert math.isinf(info["min_gap"])
    env.close()


@pytest.mark.parametrize("gym_id", IDS)
def test_random_policy_runs_200_steps(gym_id: str) -> None:
    env = gymnasium.make(gym_id)
    env.action_space.seed(7)
    obs, info = env.reset(seed=7)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert math.isfinite(float(reward))
        assert sum(info["reward_terms"].values()) == pytest.approx(reward)
        if terminated or truncated:
            obs, info = env.reset()
    env.close()


def _rollout(gym_id: str, seed: int, steps: int = 60) -> tuple[np.ndarray, list[float]]:
    env = gymnasium.make(gym_id)
    actions = np.random.default_rng(3).uniform(
        env.action_space.low, env.action_space.high, size=(steps, 2)
    )
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for action in actions.astype(np.float32):
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(float(reward))
    env.close()
    return np.array(observations), rewards


@pytest.mark.parametrize("gym_id", ["heyrobot/Corridor-v0", "heyrobot/Follow-v0"])
def test_same_seed_same_episode(gym_id: str) -> None:
    obs_a, rewards_a = _rollout(gym_id, seed=11)
    obs_b, rewards_b = _rollout(gym_id, seed=11)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert rewards_a == rewards_b
    obs_c, _ = _rollout(gym_id, seed=12)
    assert not np.array_equal(obs_a, obs_c)


def test_seeded_reset_is_the_scenario_with_that_seed() -> None:
    env = gymnasium.make("heyrobot/Crossing-v0")
    env.reset(seed=5)
    robot = scenarios.make("crossing", seed=5)
    robot.reset()
    mine = [(h.x, h.y, h.vx, h.vy) for h in env.unwrapped.observation.humans]
    assert mine == [(h.x, h.y, h.vx, h.vy) for h in robot.observe().humans]
    env.close()


def test_unseeded_resets_continue_a_reproducible_stream() -> None:
    env = gymnasium.make("heyrobot/Corridor-v0")
    first, _ = env.reset(seed=3)
    second, _ = env.reset()
    again_first, _ = env.reset(seed=3)
    again_second, _ = env.reset()
    np.testing.assert_array_equal(first, again_first)
    np.testing.assert_array_equal(second, again_second)
    assert not np.array_equal(first, second)
    env.close()


def test_sync_vector_env_steps_and_autoresets() -> None:
    def make() -> Env:
        # A 1 s time limit: the sub-environments truncate and reset during the run.
        return gymnasium.make("heyrobot/Corridor-v0", scenario_options={"max_time": 1.0})

    envs = gymnasium.vector.SyncVectorEnv([make, make, make])
    obs, info = envs.reset(seed=[0, 1, 2])
    assert obs.shape == (3, *envs.single_observation_space.shape)
    assert not np.array_equal(obs[0], obs[1])
    envs.action_space.seed(0)
    truncations = 0
    for _ in range(25):
        obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert obs.shape[0] == rewards.shape[0] == 3
        assert envs.observation_space.contains(obs)
        truncations += int(np.count_nonzero(truncated))
        assert info["contacts_at_fault"].shape == (3,)
    assert truncations >= 3  # every sub-environment reached its time limit at least once
    envs.close()


# --- spaces and the observation layout -------------------------------------------------------


def test_action_space_is_the_actuator_limits() -> None:
    env = HeyRobotEnv("corridor")
    limits = env.robot.config.limits
    assert isinstance(env.action_space, Box)
    assert env.action_space.low.tolist() == [limits.a_min, -limits.omega_max]
    assert env.action_space.high.tolist() == [limits.a_max, limits.omega_max]
    assert env.action_space.dtype == np.float32
    env.close()


def test_layout_names_and_blocks() -> None:
    layout = ObservationLayout(n_people=3, lookahead=(1.0, 3.0))
    assert layout.size == 7 + 6 * 3 + 2 * 2 + 3 + 3 == len(set(layout.names))
    assert layout.names[:7] == (
        "v",
        "omega",
        "heading_sin",
        "heading_cos",
        "lateral",
        "to_go",
        "time_fraction",
    )
    assert layout.names[layout.blocks["people"]][:6] == tuple(
        f"person0_{f}" for f in ("x", "y", "vx", "vy", "radius", "present")
    )
    assert layout.names[layout.blocks["path"]] == (
        "lookahead0_x",
        "lookahead0_y",
        "lookahead1_x",
        "lookahead1_y",
    )
    assert layout.names[layout.blocks["goal"]] == ("goal_x", "goal_y", "goal_present")
    assert layout.names[layout.blocks["wall"]] == ("wall_x", "wall_y", "wall_present")
    assert layout.index("goal_x") == layout.blocks["goal"].start


@pytest.mark.parametrize(
    ("n_people", "lookahead"),
    [(-1, (1.0,)), (65, (1.0,)), (True, (1.0,)), (6, (0.0,)), (6, (math.nan,)), (6, "ab")],
)
def test_layout_rejects_bad_sizes(n_people: object, lookahead: object) -> None:
    with pytest.raises(ConfigError):
        ObservationLayout(n_people=n_people, lookahead=lookahead)  # type: ignore[arg-type]


def test_corridor_features_at_the_start() -> None:
    env = HeyRobotEnv("corridor", n_people=20)
    obs, _ = env.reset(seed=2)
    layout = env.layout
    f = dict(zip(layout.names, obs.tolist(), strict=True))
    # The robot stands at the start of the straight path, facing along it.
    assert (f["v"], f["heading_sin"], f["heading_cos"], f["lateral"]) == (0.0, 0.0, 1.0, 0.0)
    assert f["to_go"] == pytest.approx(35.0)
    assert (f["lookahead0_x"], f["lookahead0_y"]) == pytest.approx((1.0, 0.0))
    assert (f["lookahead3_x"], f["lookahead3_y"]) == pytest.approx((8.0, 0.0))
    assert (f["goal_x"], f["goal_y"], f["goal_present"]) == pytest.approx((35.0, 0.0, 1.0))
    # The nearest wall (the side walls, 2.25 m away) is reported.
    assert f["wall_present"] == 1.0
    assert math.hypot(f["wall_x"], f["wall_y"]) == pytest.approx(2.25)
    # Ten people: ten slots present, nearest first, in the robot's frame.
    humans = env.observation.humans
    present = [f[f"person{i}_present"] for i in range(20)]
    assert present == [1.0] * len(humans) + [0.0] * (20 - len(humans))
    distances = [math.hypot(f[f"person{i}_x"], f[f"person{i}_y"]) for i in range(len(humans))]
    assert distances == sorted(distances)
    start = env.robot.scene.start
    nearest = min(humans, key=lambda h: math.hypot(h.x - start[0], h.y - start[1]))
    assert (f["person0_x"], f["person0_y"]) == pytest.approx(
        (nearest.x - start[0], nearest.y - start[1]), abs=1e-5
    )
    assert (f["person0_vx"], f["person0_vy"]) == pytest.approx((nearest.vx, nearest.vy), abs=1e-5)
    env.close()


def test_follow_features_point_at_the_person() -> None:
    env = HeyRobotEnv("follow")
    obs, _ = env.reset(seed=0)
    leader = next(h for h in env.observation.humans if h.id == 0)
    robot = env.observation.robot
    layout = env.layout
    goal = obs[layout.blocks["goal"]]
    c, s = math.cos(robot.theta), math.sin(robot.theta)
    dx, dy = leader.x - robot.x, leader.y - robot.y
    assert goal.tolist() == pytest.approx([c * dx + s * dy, -s * dx + c * dy, 1.0], abs=1e-5)
    assert env.task_mode == "follow"
    env.close()


def test_observation_property_needs_a_reset() -> None:
    env = HeyRobotEnv("goal")
    with pytest.raises(ConfigError, match="reset"):
        env.observation  # noqa: B018
    env.reset(seed=0)
    assert env.observation.time == 0.0
    env.close()


# --- actions and options ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "action", [[math.nan, 0.0], [0.0, math.inf], [1.0], [1.0, 2.0, 3.0], "fast", None]
)
def test_a_bad_action_is_one_clear_error(action: object) -> None:
    env = HeyRobotEnv("corridor")
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        env.step(action)  # type: ignore[arg-type]
    env.close()


def test_actions_beyond_the_limits_are_clipped() -> None:
    env = HeyRobotEnv("corridor")
    env.reset(seed=0)
    env.step(np.array([100.0, 0.0], dtype=np.float32))
    assert env.robot.state.v == pytest.approx(env.robot.config.limits.a_max * env.robot.dt)
    env.close()


def test_unknown_reset_options_and_arguments_are_rejected() -> None:
    env = HeyRobotEnv("corridor")
    with pytest.raises(ConfigError, match="unknown reset option"):
        env.reset(options={"humans": 3})
    env.reset(options={})
    env.close()
    with pytest.raises(ScenarioError):
        HeyRobotEnv("hallway")
    with pytest.raises(ScenarioError):
        HeyRobotEnv("corridor", scenario_options={"wdith": 3.0})
    with pytest.raises(ConfigError, match="render_mode"):
        HeyRobotEnv("corridor", render_mode="ascii")
    with pytest.raises(ConfigError, match="RewardWeights"):
        HeyRobotEnv("corridor", reward={"progress": 1.0})  # type: ignore[arg-type]


def test_scenario_options_reach_the_simulator() -> None:
    env = gymnasium.make("heyrobot/Corridor-v0", scenario_options={"humans": 3})
    env.reset(seed=0)
    assert len(env.unwrapped.observation.humans) == 3
    env.close()


# --- rendering -------------------------------------------------------------------------------


def test_rgb_array_is_a_top_view() -> None:
    env = gymnasium.make("heyrobot/Goal-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert max(frame.shape[:2]) == 480
    view = env.unwrapped._view
    state = env.unwrapped.robot.state
    col, row = view._pixel(state.x - 0.15, state.y)  # inside the robot's disc, off the heading
    assert frame[int(row), int(col)].tolist() == [20, 20, 20]
    for _ in range(5):
        env.step(np.array([2.0, 0.0], dtype=np.float32))
    assert not np.array_equal(env.render(), frame)  # the robot and the people moved
    env.close()


def test_no_render_mode_renders_nothing() -> None:
    env = HeyRobotEnv("corridor")
    env.reset(seed=0)
    assert env.render() is None
    env.close()


def test_human_mode_draws_into_a_matplotlib_figure() -> None:
    pytest.importorskip("matplotlib", reason="the human render mode needs heyrobot[plot]")
    import matplotlib.pyplot as plt

    env = gymnasium.make("heyrobot/Corridor-v0", render_mode="human")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env.render() is None
    figure = env.unwrapped._figure
    assert figure is not None and plt.fignum_exists(figure.number)
    env.close()
    assert not plt.fignum_exists(figure.number)
    env.close()  # twice is fine


def test_human_mode_without_matplotlib_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(MissingExtraError, match=r'pip install "heyrobot\[plot\]"'):
        HeyRobotEnv("corridor", render_mode="human")
