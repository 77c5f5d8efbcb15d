"""Closed loop with a safe flight corridor recomputed around the previous plan every tick."""

from __future__ import annotations

import numpy as np

from heyrobot.costs import Behavior
from heyrobot.dynamics import UnicycleModel
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver, safe_flight_corridor
from heyrobot.mpc.corridor import obstacle_segments


def _distance_to_segments(point: np.ndarray, segments: np.ndarray) -> float:
    a = segments[:, 0]
    d = segments[:, 1] - a
    t = np.clip(np.sum((point - a) * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
    return float(np.min(np.linalg.norm(point - (a + t[:, None] * d), axis=1)))


def test_drives_past_a_box_to_the_goal_keeping_its_clearance() -> None:
    config = MPCConfig(horizon=15, n_humans=1, n_halfspaces=8)
    behavior = Behavior.default("goal").with_params({"v_ref": 1.0})
    solver = MPCSolver(config, behavior.spec)
    box = np.array([[2.0, -0.6], [3.0, -0.6], [3.0, 0.4], [2.0, 0.4]])
    walls = obstacle_segments(polygons=[box])
    model = UnicycleModel(limits=config.limits)
    goal = (5.5, 1.2)  # the straight line passes 0.05-0.25 m above the box
    n = config.horizon
    x = np.zeros(4)
    seeds = np.tile(x[:2], (n + 1, 1))
    closest = np.inf
    nearest_goal = np.inf
    for _ in range(90):
        halfspaces = safe_flight_corridor(
            seeds, segments=walls, n_halfspaces=8, clearance=config.wall_clearance
        )
        context = MPCContext(humans=np.zeros((n + 1, 0, 2)), halfspaces=halfspaces, goal=goal)
        plan = solver.solve(x, context, behavior)
        assert plan.status == "optimal"
        # Nodes keep the clearance (robot radius + margin) up to a few millimetres: the
        # robot's real state after an RTI step can be that much off its plan, and a robot
        # inside its clearance is only asked not to get closer.
        for node in plan.states[1:, :2]:
            assert _distance_to_segments(node, walls) >= config.wall_clearance - 5e-3
        x = model.step(x, np.array([plan.command.a, plan.command.omega]), config.dt)
        closest = min(closest, _distance_to_segments(x[:2], walls))
        nearest_goal = min(nearest_goal, float(np.hypot(x[0] - goal[0], x[1] - goal[1])))
        seeds = np.vstack([plan.states[1:, :2], plan.states[-1:, :2]])
    assert closest >= config.robot_radius  # never touched the box
    assert nearest_goal < 0.3  # got past it to the goal
