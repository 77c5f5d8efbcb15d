"""MPCPolicy: the MPC and the assistants as a policy on the Gymnasium environments."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym tests need heyrobot[gym]")

from gymnasium import Env  # noqa: E402

from heyrobot.errors import ConfigError  # noqa: E402
from heyrobot.gym import HeyRobotEnv, MPCPolicy  # noqa: E402
from heyrobot.robots import HumanState, Observation  # noqa: E402
from heyrobot.robots.sim import SimRobot  # noqa: E402


@pytest.fixture(scope="module")
def corridor() -> Iterator[tuple[Env, MPCPolicy]]:
    env = gymnasium.make("heyrobot/Corridor-v0")
    policy = MPCPolicy(env)
    yield env, policy
    policy.close()
    env.close()


def test_an_mpc_episode_on_the_corridor_makes_progress_without_fault(
    corridor: tuple[Env, MPCPolicy],
) -> None:
    env, policy = corridor
    obs, info = env.reset(seed=1)
    for _ in range(600):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    assert terminated and info["success"]
    assert info["episode_progress"] > 30.0
    assert info["contacts_at_fault"] == 0 and info["wall_contacts"] == 0
    assert policy.last_plan is not None and policy.last_plan.status == "optimal"


def test_actions_are_in_the_action_space(corridor: tuple[Env, MPCPolicy]) -> None:
    env, policy = corridor
    env.reset(seed=4)
    action = policy.act()
    assert action.dtype == np.float32 and env.action_space.contains(action)
    assert action[0] > 0.0  # at rest at the start of the path: it accelerates


def test_a_new_episode_restarts_the_plan(corridor: tuple[Env, MPCPolicy]) -> None:
    env, policy = corridor
    env.reset(seed=2)
    for _ in range(5):
        env.step(policy())
    first_plan = policy.last_plan
    env.reset(seed=2)  # the clock goes back to 0: no warm start from the old episode
    base = env.unwrapped
    assert isinstance(base, HeyRobotEnv)
    explicit = policy.act(base.observation)
    assert isinstance(base.observation, Observation)
    assert policy.last_plan is not first_plan
    assert env.action_space.contains(explicit)


def test_ask_changes_the_behaviour(corridor: tuple[Env, MPCPolicy]) -> None:
    env, policy = corridor
    env.reset(seed=3)
    before = policy.behavior
    slow = policy.ask("Drive slowly and carefully.")
    assert policy.behavior is slow.behavior
    assert slow.behavior.params["v_ref"] < before.params["v_ref"]
    wide = policy.ask("Keep 2 meters away from people.")  # a new cost: a new solver
    assert wide.route == "new_cost"
    assert wide.behavior.spec.structure_key() != slow.behavior.spec.structure_key()
    for _ in range(10):
        env.step(policy())
    assert policy.last_plan is not None and policy.last_plan.status in ("optimal", "fallback")


def test_the_goal_task_drives_to_the_goal() -> None:
    env = gymnasium.make("heyrobot/Goal-v0")
    with MPCPolicy(env) as policy:
        assert "goal" in {term.name for term in policy.behavior.spec.terms}
        env.reset(seed=0)
        for _ in range(20):
            *_, info = env.step(policy())
        assert info["episode_progress"] > 1.0
    env.close()


@pytest.mark.parametrize("scenario", ["corridor", "follow"])
def test_the_policy_drives_as_the_navigator_does(scenario: str) -> None:
    from heyrobot import Navigator, scenarios

    with Navigator(scenarios.make(scenario, seed=0)) as nav:
        for _ in range(25):
            nav.step()
        robot = nav.robot
        assert isinstance(robot, SimRobot)
        expected = robot.state
    env = HeyRobotEnv(scenario)
    with MPCPolicy(env) as policy:
        if scenario == "follow":
            names = {term.name for term in policy.behavior.spec.terms}
            assert "follow_standoff" in names and "contour" not in names
        env.reset(seed=0)
        for _ in range(25):
            env.step(policy())
    state = env.robot.state
    assert (state.x, state.y, state.theta, state.v) == pytest.approx(
        (expected.x, expected.y, expected.theta, expected.v), abs=1e-6
    )
    env.close()


def test_misuse_is_one_clear_error() -> None:
    with pytest.raises(ConfigError, match="heyrobot environment"):
        MPCPolicy(gymnasium.make("CartPole-v1"))
    env = HeyRobotEnv("goal")
    policy = MPCPolicy(env)
    with pytest.raises(ConfigError, match="reset"):
        policy.act()  # the environment was never reset
    policy.close()
    policy.close()  # twice is fine
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="closed"):
        policy.act()
    env.close()


@pytest.mark.parametrize(
    ("person", "status"),
    [
        ({"x": 2e6, "y": 0.0}, "optimal"),  # far beyond the workspace: planned without
        ({"dx": 3.0, "vx": 1e7}, "brake"),  # an absurd velocity near the robot: a fault
        ({"dx": 3.0, "radius": 1e160}, "brake"),
    ],
)
def test_an_implausible_person_is_handled_as_by_the_navigator(
    corridor: tuple[Env, MPCPolicy], person: dict[str, float], status: str
) -> None:
    # It used to raise SolverError out of the policy (MPCContext refuses such positions).
    env, policy = corridor
    env.reset(seed=3)
    base = env.unwrapped
    assert isinstance(base, HeyRobotEnv)
    obs = base.observation
    fields = dict(person)
    fields["x"] = fields.get("x", obs.robot.x + fields.pop("dx", 0.0))
    fields.setdefault("y", obs.robot.y)
    hostile = dataclasses.replace(obs, humans=(*obs.humans, HumanState(id=77, **fields)))
    action = policy.act(hostile)
    assert env.action_space.contains(action)
    assert policy.last_plan is not None and policy.last_plan.status == status
