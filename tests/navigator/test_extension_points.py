"""The parts a contributor hands in as values: a planner defined here (no CasADi), a task and
a task check, and a robot backend written on the ``Robot`` base class."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heyrobot import scenarios
from heyrobot.costs import CostLimits, CostSpec, WeightedCost
from heyrobot.errors import ConfigError
from heyrobot.mpc import MPCConfig, MPCContext, Plan, Planner, WarmStart
from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig
from heyrobot.robots import Command, Observation, Robot, RobotMetadata, RobotState
from heyrobot.state import RobotState as State
from heyrobot.task import ReachedTarget, Task
from heyrobot.testing import check_robot


class ConstantSpeedPlanner:
    """Drives straight at a fixed speed along its heading: no optimisation, no cost."""

    label = "constant"

    def __init__(self, config: MPCConfig, *, speed: float = 0.5) -> None:
        self._config = config
        self.speed = speed
        self.build_time_s = 0.0
        self.built_for: list[str] = []
        self.solves = 0
        self.closed = False

    @property
    def config(self) -> MPCConfig:
        return self._config

    @property
    def diagnostics(self) -> dict[str, int]:
        return {"solves": self.solves}

    def solve(self, state: object, context: MPCContext, behavior: WeightedCost) -> Plan:
        self.solves += 1
        s = state if isinstance(state, State) else None
        v = 0.0 if s is None else s.v
        a = float(np.clip((self.speed - v) / self._config.dt, -1.0, 1.0))
        n = self._config.horizon
        return Plan(
            command=Command(a=a, omega=0.0),
            states=np.zeros((n + 1, 4)),
            inputs=np.zeros((n, 2)),
            status="optimal",
            cost=0.0,
            iterations=0,
            solve_time_s=0.0,
            message="constant speed",
        )

    def rebuild(
        self, cost_spec: CostSpec, *, cost_limits: CostLimits | None = None
    ) -> ConstantSpeedPlanner:
        new = ConstantSpeedPlanner(self._config, speed=self.speed)
        new.built_for = [*self.built_for, cost_spec.structure_key()]
        return new

    def warm_start(self) -> WarmStart:
        return WarmStart(horizon=self._config.horizon)

    def set_warm_start(self, warm_start: WarmStart) -> None:
        pass

    def reset_warm_start(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True


def test_a_planner_of_our_own_drives_through_the_navigator() -> None:
    prototype = ConstantSpeedPlanner(MPCConfig(horizon=5), speed=0.8)
    assert isinstance(prototype, Planner)
    robot = scenarios.make("corridor", seed=0, humans=0)
    config = NavigatorConfig(latency=FixedLatency(seconds=0.0))
    with Navigator(robot, planner=prototype, config=config) as nav:
        driving = nav.planner
        assert isinstance(driving, ConstantSpeedPlanner) and driving is not prototype
        assert nav.mpc_config is prototype.config  # the planner's problem, horizon 5
        episode = nav.run(max_time=3.0)
        assert driving.solves == len(episode.ticks) == 30
        assert abs(episode.ticks[-1].state.v - 0.8) < 0.05  # it drove as it planned
        # A request for another cost structure is rebuilt through the protocol.
        nav.ask("Follow the closest human.").result(timeout=30)
        nav.step()
        assert nav.planner is not driving and driving.closed
        assert isinstance(nav.planner, ConstantSpeedPlanner)
        assert len(nav.planner.built_for) == 2
    assert not prototype.closed  # the prototype is the caller's: not solved with, not closed
    assert prototype.solves == 0


def test_a_planner_that_raises_brakes_the_robot_instead_of_killing_the_loop() -> None:
    class Broken(ConstantSpeedPlanner):
        def solve(self, state: object, context: MPCContext, behavior: WeightedCost) -> Plan:
            raise ZeroDivisionError("a bug in a contributed planner")

        def rebuild(self, cost_spec: CostSpec, *, cost_limits: CostLimits | None = None) -> Broken:
            return Broken(self.config)

    with Navigator(
        scenarios.make("corridor", seed=0, humans=0), planner=Broken(MPCConfig())
    ) as nav:
        record = nav.step()
        assert record.status == "brake" and record.command.a <= 0.0
        assert nav.last_plan is not None and "ZeroDivisionError" in nav.last_plan.message


def test_a_planner_argument_that_is_no_planner_is_refused() -> None:
    robot = scenarios.make("corridor", seed=0, humans=0)
    with pytest.raises(ConfigError, match="Planner"):
        Navigator(robot, planner="tmpc")  # type: ignore[arg-type]


def test_the_task_is_given_to_the_navigator_and_changed_while_driving() -> None:
    robot = scenarios.make("goal", seed=0, humans=0)
    config = NavigatorConfig(latency=FixedLatency(seconds=0.0))
    scene_goal = robot.scene.task.goal
    assert scene_goal is not None
    with Navigator(robot, config=config) as nav:
        assert nav.task == robot.scene.task  # the scenario's own task by default
        nav.run(max_time=1.0)
        # A goal back where the robot came from (free space), the scenario's is ahead.
        new_goal = (robot.scene.start[0], robot.scene.start[1])
        nav.set_task(Task(goal=new_goal))
        assert nav.task.goal == scene_goal  # picked up at the next tick, not before
        nav.step()
        assert nav.task.goal == new_goal
        assert nav.history == ()  # same kind of task: the behaviour is kept
        nav.run(max_time=4.0)
        end = nav.observation.robot
        # it turned round and drove back to the new goal
        assert math.hypot(end.x - new_goal[0], end.y - new_goal[1]) < 0.8
        with pytest.raises(ConfigError, match="Task"):
            nav.set_task((1.0, 2.0))  # type: ignore[arg-type]


def test_an_empty_task_holds_position_and_a_new_kind_sets_its_behaviour() -> None:
    robot = scenarios.make("goal", seed=0, humans=0)
    config = NavigatorConfig(latency=FixedLatency(seconds=0.0))
    with Navigator(robot, task=Task(), config=config) as nav:
        start = nav.observation.robot
        nav.run(max_time=2.0)
        held = nav.observation.robot
        assert math.hypot(held.x - start.x, held.y - start.y) < 0.05
        target = (start.x + 3.0, start.y)
        nav.set_task(Task(path=np.array([[start.x, start.y], target])))
        nav.run(max_time=1.0)
        assert nav.task.kind == "path"
        assert [r.status for r in nav.history] == ["applied"]
        assert nav.history[0].text == "set by hand: task: path"
        assert nav.behavior.spec.terms[0].template == "contour"


def test_a_new_kind_of_task_keeps_what_the_user_asked() -> None:
    # "Drive slowly" before the first goal still holds once the goal arrives.
    robot = scenarios.make("goal", seed=0, humans=0)
    config = NavigatorConfig(latency=FixedLatency(seconds=0.0))
    with Navigator(robot, task=Task(), config=config) as nav:
        nav.ask("Drive slowly.").result(timeout=30)
        nav.step()
        slow = nav.behavior.params["v_ref"]
        assert slow < 2.0
        nav.set_task(Task(path=np.array([[1.0, 1.0], [6.0, 1.0]])))
        nav.run(max_time=0.5)
        assert nav.task.kind == "path" and nav.behavior.spec.terms[0].template == "contour"
        assert nav.behavior.params["v_ref"] == slow


def test_a_task_check_of_our_own_ends_the_run() -> None:
    robot = scenarios.make("goal", seed=0, humans=0)
    goal = robot.scene.task.goal
    assert goal is not None
    check = ReachedTarget(tolerance=1.5, max_time=30.0)
    with Navigator(robot, check=check) as nav:
        episode = nav.run()
        end = nav.observation.robot
        assert math.hypot(end.x - goal[0], end.y - goal[1]) < 1.5
        assert episode.success is True
    with pytest.raises(ConfigError, match="check"):
        Navigator(scenarios.make("goal", seed=0, humans=0), check=object())  # type: ignore[arg-type]


class LineRobot(Robot):
    """A point robot on a line, written on the base class: only dt, reset and step."""

    metadata = RobotMetadata(clock="simulated", task=Task(goal=(2.0, 0.0)))

    def __init__(self) -> None:
        self._x = 0.0
        self._v = 0.0
        self._t = 0.0
        self.released = 0

    @property
    def dt(self) -> float:
        return 0.1

    def reset(self, *, seed: int | None = None) -> Observation:
        self._check_open()
        self._x, self._v, self._t = 0.0, 0.0, 0.0
        return self._observe()

    def step(self, command: Command) -> Observation:
        self._check_open()
        self._v = float(np.clip(self._v + command.a * self.dt, 0.0, 1.0))
        self._x += self._v * self.dt
        self._t += self.dt
        return self._observe()

    def _observe(self) -> Observation:
        return Observation(time=self._t, robot=RobotState(x=self._x, y=0.0, theta=0.0, v=self._v))

    def _release(self) -> None:
        self.released += 1


def test_a_backend_on_the_base_class_passes_the_contract_and_drives() -> None:
    check_robot(LineRobot(), steps=3)
    robot = LineRobot()
    with robot as same:
        assert same is robot
    robot.close()
    assert robot.closed and robot.released == 1  # close() is idempotent
    with pytest.raises(ConfigError, match="closed"):
        robot.reset()
    with Navigator(LineRobot(), check=ReachedTarget(tolerance=0.3, max_time=20.0)) as nav:
        assert nav.task.goal == (2.0, 0.0)  # the world's own task, as it declares it
        episode = nav.run()
        assert episode.success is True and nav.observation.robot.x > 1.6


def test_a_long_running_navigator_keeps_a_bounded_window_of_ticks() -> None:
    config = NavigatorConfig(latency=FixedLatency(seconds=0.0), keep_ticks=5)
    with Navigator(scenarios.make("corridor", seed=0, humans=0), config=config) as nav:
        nav.run(max_time=2.0)
        ticks = nav.episode().ticks
        assert [t.index for t in ticks] == [15, 16, 17, 18, 19]  # the last five of twenty
    with pytest.raises(ConfigError, match="keep_ticks"):
        NavigatorConfig(keep_ticks=0)
