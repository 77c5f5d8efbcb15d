"""The scenario registry and the public surface of the simulator packages."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from typing import Any

import pytest

import heyrobot.scenarios as scenarios
from heyrobot.errors import ScenarioError
from heyrobot.robots import Command
from heyrobot.robots.sim import CrowdGroup, RegionFlow, Scene, polygon
from heyrobot.scenarios import ScenarioOptions, make, names, options_of, register
from heyrobot.task import Task


def test_builtin_scenarios_are_registered() -> None:
    assert names() == (
        "corridor",
        "crossing",
        "crossing_groups",
        "follow",
        "goal",
        "headon",
        "open_crowd",
        "overtaking",
        "paper_corridor",
        "paper_follow",
        "standing",
    )
    assert all(scenarios.describe()[name] for name in names())


def test_unknown_scenario_lists_the_valid_ones() -> None:
    with pytest.raises(
        ScenarioError,
        match="corridor, crossing, crossing_groups, follow, goal, headon, open_crowd, "
        "overtaking, paper_corridor, paper_follow, standing",
    ):
        make("hallway")


def test_unknown_option_lists_the_valid_ones() -> None:
    with pytest.raises(ScenarioError, match=r"unknown option\(s\) wdith.*valid options: .*width"):
        make("corridor", wdith=3.0)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("corridor", {"humans": -1}),
        ("corridor", {"width": 0.5}),
        ("corridor", {"dt": -0.1}),
        ("goal", {"goal": (50.0, 0.0)}),
        ("open_crowd", {"humans": "many"}),
    ],
)
def test_invalid_option_values_raise_scenario_error(name: str, options: dict[str, Any]) -> None:
    with pytest.raises(ScenarioError):
        make(name, **options)


def test_options_are_applied() -> None:
    robot = make("corridor", humans=4, width=3.0, dt=0.05, max_time=5.0)
    obs = robot.reset()
    assert len(obs.humans) == 4 and robot.dt == 0.05 and robot.config.max_time == 5.0
    assert max(abs(h.y) for h in obs.humans) < 1.5
    assert "humans" in options_of("goal") and "width" not in options_of("goal")


def test_register_a_custom_scenario() -> None:
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class SquareOptions(ScenarioOptions):
        side: float = 8.0
        """Side of the square room [m]."""

    def build(opts: SquareOptions) -> Scene:
        s = opts.side
        return Scene(
            name="square",
            walls=polygon([(0, 0), (s, 0), (s, s), (0, s)]),
            start=(1.0, 1.0, 0.0),
            task=Task(goal=(s - 1.0, s - 1.0)),
            crowd=(
                CrowdGroup(flow=RegionFlow(bounds=(1.0, s - 1, 1.0, s - 1)), count=opts.humans),
            ),
            success="goal",
        )

    register("test_square", build, options=SquareOptions, description="a square room")
    try:
        robot = make("test_square", seed=1, side=10.0, humans=3)
        obs = robot.reset()
        assert robot.scene.task.goal == (9.0, 9.0) and len(obs.humans) == 3
        robot.step(Command.zero())
        with pytest.raises(ScenarioError, match="already registered"):
            register("test_square", build, options=SquareOptions)
        with pytest.raises(ScenarioError, match="identifier"):
            register("not a name", build)
    finally:
        scenarios._registry._REGISTRY.pop("test_square", None)


def test_importing_the_simulator_does_not_import_matplotlib() -> None:
    code = (
        "import sys, heyrobot.scenarios, heyrobot.metrics, heyrobot.testing;"
        "import heyrobot.cli._bench.sim;"
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
