"""MPCConfig.qp_min_step: hpipm's smallest step length, which stops a QP that cannot be solved
early. It must reach hpipm, be validated, leave solvable problems' plans as they were and
never let a plan through that violates a collision constraint."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from heyrobot.costs import Behavior
from heyrobot.errors import ConfigError
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver
from heyrobot.mpc._problem import _solver_options

from .conftest import CONFIG, closed_loop, inside_a_person

N = CONFIG.horizon
EARLY = replace(CONFIG, qp_min_step=1e-3)


@pytest.mark.parametrize("value", [0.0, 1.0, -1e-3, math.nan, math.inf, "1e-3", True])
def test_a_bad_step_length_is_refused(value: Any) -> None:
    with pytest.raises(ConfigError, match="qp_min_step"):
        MPCConfig(qp_min_step=value)


def test_the_step_length_reaches_hpipm() -> None:
    assert MPCConfig().qp_min_step == 1e-12  # hpipm's own default
    _, options = _solver_options(EARLY, "rti")
    assert options["qpsol_options"]["hpipm"]["alpha_min"] == 1e-3
    assert options["qpsol_options"]["hpipm"]["iter_max"] == EARLY.qp_max_iter


@pytest.fixture(scope="module")
def early_solver(path_behavior: Behavior) -> MPCSolver:
    return MPCSolver(EARLY, path_behavior.spec)


def test_a_problem_that_cannot_be_solved_still_brakes(
    path_solver: MPCSolver, early_solver: MPCSolver, path_behavior: Behavior
) -> None:
    # Every QP of the RTI step is infeasible and now stops early; the iterate is judged as
    # before and refused, and the robot brakes exactly as it did without the early stop.
    plans = []
    for solver in (path_solver, early_solver):
        solver.reset_warm_start()
        plans.append(solver.solve(np.array([0.0, 0.0, 0.0, 1.0]), inside_a_person(), path_behavior))
    assert [plan.status for plan in plans] == ["brake", "brake"]
    assert "collision constraint" in plans[1].message
    np.testing.assert_allclose(plans[1].states, plans[0].states)
    np.testing.assert_allclose(plans[1].inputs, plans[0].inputs)


def test_solvable_problems_plan_as_before(
    path_solver: MPCSolver, early_solver: MPCSolver, path_behavior: Behavior
) -> None:
    # Someone standing beside the path: the robot swerves round them (active constraints).
    humans = np.tile(np.array([5.0, 0.3]), (N + 1, 1, 1))
    context = MPCContext(humans=humans, path=np.array([[0.0, 0.0], [20.0, 0.0]]))
    runs = []
    for solver in (path_solver, early_solver):
        solver.reset_warm_start()
        states, plans = closed_loop(solver, path_behavior, np.zeros(4), 60, lambda k, x: context)
        assert all(plan.status == "optimal" for plan in plans)
        runs.append(states)
    np.testing.assert_allclose(runs[1], runs[0], atol=1e-6)
    assert runs[0][-1, 0] > 8.0  # it went round
