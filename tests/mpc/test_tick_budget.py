"""The tick's deadline, the RTI steps per tick, the deferred converging fallback, and the
options the paper preset uses (terminal stop, clearance between nodes, braking)."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from heyrobot.costs import Behavior
from heyrobot.errors import ConfigError, SolverError
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver

CONFIG = MPCConfig(horizon=15, dt=0.1, n_humans=2, n_halfspaces=4)
PATH = np.array([[0.0, 0.0], [40.0, 0.0]])


def _ahead(config: MPCConfig, y: float = 0.2) -> MPCContext:
    t = config.dt * np.arange(config.horizon + 1)
    start = np.array([[3.0, y], [6.0, -1.0]])
    humans = start[None] + np.array([-1.0, 0.0])[None, None] * t[:, None, None]
    return MPCContext(humans=humans, path=PATH)


def _on_top(config: MPCConfig) -> MPCContext:
    """A person right in front of a fast robot, walking into it: nothing is collision-free."""
    t = config.dt * np.arange(config.horizon + 1)
    humans = np.array([[0.5, 0.0]])[None] + np.array([-1.0, 0.0])[None, None] * t[:, None, None]
    return MPCContext(humans=humans, path=PATH)


def test_a_past_deadline_stops_the_rti_steps_and_starts_no_converging_solver(
    path_behavior: Behavior,
) -> None:
    solver = MPCSolver(replace(CONFIG, rti_iterations=10), path_behavior.spec)
    x = np.array([0.0, 0.0, 0.0, 1.5])
    # A cold start iterates RTI up to 10 steps, then fatrop: with the deadline already
    # passed, one RTI step is all there is.
    plan = solver.solve(x, _on_top(CONFIG), path_behavior, deadline=time.perf_counter())
    assert plan.status in ("fallback", "brake")
    assert "deadline" in plan.message
    assert plan.iterations <= 1
    assert math.isfinite(plan.command.a) and plan.command.a < 0.0


def test_more_rti_steps_converge_further_and_stop_when_the_plan_settles(
    path_behavior: Behavior,
) -> None:
    one = MPCSolver(CONFIG, path_behavior.spec)
    many = MPCSolver(replace(CONFIG, rti_iterations=10), path_behavior.spec)
    x = np.array([0.0, 0.0, 0.0, 1.0])
    context = _ahead(CONFIG)
    for solver in (one, many):
        solver.solve(x, context, path_behavior)  # cold start
    warm_one = one.solve(x, context, path_behavior)
    warm_many = many.solve(x, context, path_behavior)
    assert warm_one.status == warm_many.status == "optimal"
    assert warm_one.iterations == 1
    assert 1 < warm_many.iterations <= 10
    # Once converged, a tick on the same problem takes few steps: the plan hardly moves.
    settled = many.solve(x, context, path_behavior)
    assert settled.status == "optimal" and settled.iterations < warm_many.iterations + 1
    assert warm_many.cost <= warm_one.cost + 1e-6


def test_a_deferred_converging_fallback_runs_only_when_asked(path_behavior: Behavior) -> None:
    solver = MPCSolver(CONFIG, path_behavior.spec)  # rti, then fatrop
    x = np.array([0.0, 0.0, 0.0, 2.0])
    context = _on_top(CONFIG)
    provisional = solver.solve(x, context, path_behavior, defer_converging=True)
    assert provisional.status == "brake" and provisional.solver == "none"
    assert provisional.message.startswith("failed (") and "fatrop" not in provisional.message
    plan = solver.finish_deferred()
    assert plan.status in ("fallback", "brake") and "fatrop" in plan.message
    with pytest.raises(SolverError, match="nothing deferred"):
        solver.finish_deferred()
    solver.solve(x, context, path_behavior, defer_converging=True)
    solver.drop_deferred()
    with pytest.raises(SolverError, match="nothing deferred"):
        solver.finish_deferred()


def test_without_the_terminal_stop_the_problem_has_no_terminal_rows(
    path_behavior: Behavior,
) -> None:
    with_stop = MPCSolver(CONFIG, path_behavior.spec)
    without = MPCSolver(replace(CONFIG, terminal_stop=False), path_behavior.spec)
    assert with_stop._problem.terminal_check is not None
    assert without._problem.terminal_check is None
    rows = with_stop._problem.lbg.shape[0] - without._problem.lbg.shape[0]
    assert rows > 0
    plan = without.solve(np.array([0.0, 0.0, 0.0, 1.0]), _ahead(CONFIG), path_behavior)
    assert plan.status == "optimal"


def test_the_clearance_between_nodes_can_be_left_out(path_behavior: Behavior) -> None:
    inflated = MPCSolver(CONFIG, path_behavior.spec)
    nodes = MPCSolver(replace(CONFIG, inflate_between_nodes=False), path_behavior.spec)
    x = np.array([0.0, 0.0, 0.0, 1.5])
    for solver in (inflated, nodes):
        solver.solve(x, _ahead(CONFIG), path_behavior)
    r = CONFIG.robot_radius + CONFIG.safety_margin + CONFIG.human_radius
    np.testing.assert_allclose(nodes._people.inv_r2[:, :2], 1.0 / r**2)
    assert np.all(inflated._people.inv_r2[1:, :2] < 1.0 / r**2)


def test_braking_harder_than_the_bound_and_straight(path_behavior: Behavior) -> None:
    config = replace(CONFIG, brake_deceleration=3.0, brake_turns=False)
    assert config.braking == 3.0 and CONFIG.braking == -CONFIG.limits.a_min
    solver = MPCSolver(config, path_behavior.spec)
    x = np.array([0.0, 0.0, 0.0, 2.0])
    for _ in range(3):
        plan = solver.solve(x, _on_top(config), path_behavior)
    assert plan.status == "brake"
    assert plan.command.a == pytest.approx(-3.0) and plan.command.omega == 0.0
    assert np.all(plan.inputs[:, 1] == 0.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("brake_deceleration", 0.0),
        ("brake_deceleration", math.inf),
        ("brake_deceleration", "3"),
        ("terminal_stop", 1),
        ("inflate_between_nodes", None),
        ("brake_turns", "yes"),
    ],
)
def test_bad_options_are_config_errors(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=field):
        MPCConfig(**{field: value})  # type: ignore[arg-type]
