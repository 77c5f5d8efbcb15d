"""Shared fixtures of the MPC tests: built solvers are reused across tests of a module."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray

from heyrobot.costs import Behavior
from heyrobot.dynamics import UnicycleModel
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver, Plan

FloatArray = NDArray[np.float64]

CONFIG = MPCConfig(horizon=15, dt=0.1, n_humans=2, n_halfspaces=4)


@pytest.fixture(scope="session")
def path_behavior() -> Behavior:
    return Behavior.default("path")


@pytest.fixture(scope="session")
def goal_behavior() -> Behavior:
    return Behavior.default("goal")


@pytest.fixture(scope="session")
def path_solver(path_behavior: Behavior) -> MPCSolver:
    return MPCSolver(CONFIG, path_behavior.spec)


@pytest.fixture(scope="session")
def goal_solver(goal_behavior: Behavior) -> MPCSolver:
    return MPCSolver(CONFIG, goal_behavior.spec)


Run = Callable[..., tuple[FloatArray, list[Plan]]]


def closed_loop(
    solver: MPCSolver,
    behavior: Behavior,
    x0: FloatArray,
    steps: int,
    make_context: Callable[[int, FloatArray], MPCContext],
) -> tuple[FloatArray, list[Plan]]:
    """Drive the unicycle with the solver's commands; returns states (steps + 1, 4) and plans."""
    model = UnicycleModel(limits=solver.config.limits)
    solver.reset_warm_start()
    x = np.asarray(x0, dtype=float)
    states = [x]
    plans: list[Plan] = []
    for k in range(steps):
        plan = solver.solve(x, make_context(k, x), behavior)
        plans.append(plan)
        x = model.step(x, np.array([plan.command.a, plan.command.omega]), solver.config.dt)
        states.append(x)
    return np.array(states), plans


def inside_a_person(horizon: int = CONFIG.horizon) -> MPCContext:
    """A context in which a robot at the origin stands inside a person's disc (0.1 m ahead):
    no plan can satisfy the collision constraint."""
    humans = np.tile(np.array([0.1, 0.0]), (horizon + 1, 1, 1))
    return MPCContext(humans=humans, path=np.array([[0.0, 0.0], [10.0, 0.0]]))
