"""MPCSolver: closed-loop behaviour, constraints, bounds, failure contract and misuse."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from heyrobot.costs import Behavior, reference_spec
from heyrobot.dynamics import UnicycleModel
from heyrobot.errors import ConfigError, SolverError
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver
from heyrobot.mpc._safety import brake_inputs, rollout
from heyrobot.state import RobotState

from .conftest import CONFIG, closed_loop, inside_a_person

N = CONFIG.horizon
NO_HUMANS = np.zeros((N + 1, 0, 2))


def test_reaches_goal_in_free_space(goal_solver: MPCSolver, goal_behavior: Behavior) -> None:
    goal = (6.0, 3.0)
    context = MPCContext(humans=NO_HUMANS, goal=goal)
    # A speed reference of 0 makes the velocity term a damper, so the robot stops there.
    behavior = goal_behavior.with_params({"v_ref": 0.0}).with_ratings({"goal": 10, "velocity": 5})
    states, plans = closed_loop(goal_solver, behavior, np.zeros(4), 120, lambda k, x: context)
    final = states[-1]
    assert math.hypot(final[0] - goal[0], final[1] - goal[1]) < 0.3
    assert abs(final[3]) < 0.3
    assert all(plan.status == "optimal" for plan in plans)


def test_follows_straight_path_with_small_contour_error(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    path = np.array([[0.0, 1.0], [30.0, 1.0]])
    context = MPCContext(humans=NO_HUMANS, path=path)
    states, plans = closed_loop(path_solver, path_behavior, np.zeros(4), 80, lambda k, x: context)
    # Starting 1 m off the path, the robot converges onto it and keeps moving along it.
    assert np.all(np.abs(states[40:, 1] - 1.0) < 0.05)
    assert states[-1, 0] > 12.0
    assert all(plan.status == "optimal" for plan in plans)
    assert plans[-1].progress.shape == (N + 1,)


def test_never_enters_static_human_disc(path_solver: MPCSolver, path_behavior: Behavior) -> None:
    human = np.array([5.0, 0.1])
    humans = np.tile(human, (N + 1, 1, 1))
    context = MPCContext(humans=humans, path=np.array([[0.0, 0.0], [20.0, 0.0]]))
    states, plans = closed_loop(path_solver, path_behavior, np.zeros(4), 70, lambda k, x: context)
    cfg = path_solver.config
    r = cfg.robot_radius + cfg.human_radius
    for plan in plans:
        assert plan.status == "optimal"
        d = np.hypot(*(plan.states[1:, :2] - human).T)
        assert np.all(d >= r + cfg.safety_margin - 1e-3)
    assert np.all(np.hypot(*(states[:, :2] - human).T) >= r)
    assert states[-1, 0] > 8.0  # it went around


def test_respects_input_and_state_bounds(path_solver: MPCSolver, path_behavior: Behavior) -> None:
    # A sharp corner forces large turning and braking.
    path = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 8.0]])
    context = MPCContext(humans=NO_HUMANS, path=path)
    states, plans = closed_loop(path_solver, path_behavior, np.zeros(4), 60, lambda k, x: context)
    lim = path_solver.config.limits
    tol = 1e-6
    for plan in plans:
        assert np.all(plan.inputs[:, 0] >= lim.a_min - tol)
        assert np.all(plan.inputs[:, 0] <= lim.a_max + tol)
        assert np.all(np.abs(plan.inputs[:, 1]) <= lim.omega_max + tol)
        assert np.all(plan.states[:, 3] >= lim.v_min - 1e-3)
        assert np.all(plan.states[:, 3] <= lim.v_max + 1e-3)
    assert states[-1, 1] > 1.0  # it turned the corner


def test_higher_velocity_weight_and_reference_is_faster_without_rebuild(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    context = MPCContext(humans=NO_HUMANS, path=np.array([[0.0, 0.0], [50.0, 0.0]]))
    slow = path_behavior.with_params({"v_ref": 1.0}).with_ratings({"velocity": 2})
    fast = path_behavior.with_params({"v_ref": 2.8}).with_ratings({"velocity": 10})
    solver_id = id(path_solver)
    build_time = path_solver.build_time_s
    slow_states, _ = closed_loop(path_solver, slow, np.zeros(4), 40, lambda k, x: context)
    fast_states, _ = closed_loop(path_solver, fast, np.zeros(4), 40, lambda k, x: context)
    assert id(path_solver) == solver_id and path_solver.build_time_s == build_time
    assert fast_states[-1, 0] > slow_states[-1, 0] + 2.0
    assert abs(slow_states[-1, 3] - 1.0) < 0.2


def test_infeasible_start_brakes_without_raising(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    context = inside_a_person()
    path_solver.reset_warm_start()
    plan = path_solver.solve(np.array([0.0, 0.0, 0.0, 1.0]), context, path_behavior)
    assert plan.status == "brake"
    # Full deceleration, straight or turning away while braking (whichever keeps clearest).
    assert abs(plan.command.omega) <= path_solver.config.limits.omega_max
    assert plan.command.a == pytest.approx(path_solver.config.limits.a_min)
    assert plan.states.shape == (N + 1, 4) and plan.inputs.shape == (N, 2)
    assert np.all(np.diff(plan.states[:, 3]) <= 1e-12)
    assert plan.states[-1, 3] == pytest.approx(0.0)


def test_failed_solve_falls_back_to_the_shifted_plan_or_brakes(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    # fatrop capped at one iteration cannot converge: every solve fails numerically.
    weak = MPCSolver(
        replace(CONFIG, nlp_solver="fatrop", fallback_nlp_solver=None, max_iter=1),
        path_behavior.spec,
    )
    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    context = MPCContext(humans=NO_HUMANS, path=path)
    path_solver.reset_warm_start()
    first = path_solver.solve(np.array([0.0, 0.0, 0.0, 1.0]), context, path_behavior)
    assert first.status == "optimal"
    weak.copy_warm_start_from(path_solver)
    x1 = first.states[1]
    plan = weak.solve(x1, context, path_behavior)
    assert plan.status == "fallback" and plan.solver == "shifted"
    np.testing.assert_allclose(plan.inputs[:-1], first.inputs[1:])
    np.testing.assert_allclose(plan.states[0], x1)
    # A person standing on the shifted plan: not clear any more, so brake.
    weak.copy_warm_start_from(path_solver)
    humans = np.tile(first.states[6, :2], (N + 1, 1, 1))
    blocked = MPCContext(humans=humans, path=path)
    plan = weak.solve(x1, blocked, path_behavior)
    assert plan.status == "brake" and plan.solver == "brake"
    assert plan.command.a == CONFIG.limits.a_min
    assert plan.states[-1, 3] == pytest.approx(0.0)
    # The stop turns away from the person if that keeps it clearer than a straight one.
    model = UnicycleModel(limits=CONFIG.limits)
    straight = rollout(model, x1, brake_inputs(model, float(x1[3]), N, CONFIG.dt), CONFIG.dt)
    person = humans[0, 0]
    chosen = np.hypot(*(plan.states[:, :2] - person).T).min()
    assert chosen >= np.hypot(*(straight[:, :2] - person).T).min() - 1e-9


def test_accepts_robot_state_and_reports_timing(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    context = MPCContext(humans=NO_HUMANS, path=np.array([[0.0, 0.0], [20.0, 0.0]]))
    plan = path_solver.solve(RobotState(x=0.0, y=0.0, theta=0.0, v=0.5), context, path_behavior)
    assert plan.status == "optimal"
    assert plan.solve_time_s > 0.0 and plan.iterations >= 1 and math.isfinite(plan.cost)
    assert path_solver.build_time_s > 0.0


def test_more_people_than_slots_keeps_the_closest(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    people = np.array([[30.0, 5.0], [2.0, 0.5], [-20.0, 0.0], [3.0, -0.6]])
    humans = np.tile(people, (N + 1, 1, 1))
    context = MPCContext(humans=humans, path=np.array([[0.0, 0.0], [20.0, 0.0]]))
    path_solver.reset_warm_start()
    plan = path_solver.solve(np.zeros(4), context, path_behavior)
    assert plan.status == "optimal"
    layout = path_solver.layout
    first_stage = path_solver.parameters[layout.stages_start :][: layout.stride]
    slots = first_stage[layout.human_xy].reshape(-1, 2)
    assert {tuple(row) for row in slots} == {(2.0, 0.5), (3.0, -0.6)}


def test_misuse_raises_solver_errors(path_solver: MPCSolver, path_behavior: Behavior) -> None:
    good = MPCContext(humans=NO_HUMANS, path=np.array([[0.0, 0.0], [5.0, 0.0]]))
    with pytest.raises(SolverError, match="state"):
        path_solver.solve(np.zeros(3), good, path_behavior)
    with pytest.raises(SolverError, match="stages"):
        path_solver.solve(np.zeros(4), MPCContext(humans=np.zeros((3, 0, 2))), path_behavior)
    with pytest.raises(SolverError, match="n_halfspaces"):
        many = np.zeros((N + 1, 9, 3))
        path_solver.solve(np.zeros(4), MPCContext(humans=NO_HUMANS, halfspaces=many), path_behavior)
    with pytest.raises(SolverError, match="shape"):
        MPCContext(humans=np.zeros((N + 1, 2)))
    with pytest.raises(SolverError, match="rebuild"):
        other = Behavior.from_spec(reference_spec("hf"))
        path_solver.solve(np.zeros(4), good, other)


def test_config_validation() -> None:
    with pytest.raises(TypeError, match="planner"):
        MPCConfig(planner="tmpc")  # type: ignore[call-arg]  # the planner is a value now
    with pytest.raises(ConfigError, match="horizon"):
        MPCConfig(horizon=1)
    with pytest.raises(ConfigError, match="solver"):
        MPCConfig(nlp_solver="osqp")  # type: ignore[arg-type]


def test_rebuild_keeps_warm_start_and_reports_build_time(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    context = MPCContext(humans=NO_HUMANS, path=np.array([[0.0, 0.0], [20.0, 0.0]]))
    path_solver.solve(np.zeros(4), context, path_behavior)
    spec = reference_spec("hmax")
    new = path_solver.rebuild(spec)
    assert new.build_time_s > 0.0
    behavior = Behavior.from_spec(spec)
    plan = new.solve(np.zeros(4), context, behavior)
    assert plan.status == "optimal"
    assert plan.solver == new.config.nlp_solver  # warm: the primary solver ran directly


def test_repeated_infeasible_ticks_run_the_fallback_every_third_tick(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    humans = np.tile(np.array([0.1, 0.0]), (N + 1, 1, 1))
    context = MPCContext(humans=humans, path=np.array([[0.0, 0.0], [10.0, 0.0]]))
    path_solver.reset_warm_start()
    messages = []
    for _ in range(4):
        plan = path_solver.solve(np.array([0.0, 0.0, 0.0, 0.0]), context, path_behavior)
        assert plan.status == "brake"
        messages.append(plan.message)
    uses_fallback = ["fatrop" in message for message in messages]
    assert uses_fallback == [True, False, False, True]


def test_robot_already_too_close_to_a_wall_backs_off_instead_of_braking(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    # Wall along y = -1 (free space y >= -1); the robot stands 0.2 m from it, facing it,
    # closer than its clearance of robot_radius + safety_margin.
    cfg = path_solver.config
    x0 = np.array([0.0, -0.8, -1.2, 0.0])
    wall = np.tile(np.array([0.0, -1.0, 1.0]), (N + 1, 1, 1))  # -y <= 1
    context = MPCContext(
        humans=NO_HUMANS, halfspaces=wall, path=np.array([[0.0, 0.0], [20.0, 0.0]])
    )
    path_solver.reset_warm_start()
    plan = path_solver.solve(x0, context, path_behavior)
    assert plan.status == "optimal" and "relaxed" in plan.message
    # Never closer to the wall than now; driving on, it gets its full clearance back.
    assert np.all(plan.states[:, 1] >= -0.8 - 2e-3)
    model = UnicycleModel(limits=cfg.limits)
    x = x0
    for _ in range(40):
        plan = path_solver.solve(x, context, path_behavior)
        assert plan.status == "optimal"
        x = model.step(x, np.array([plan.command.a, plan.command.omega]), cfg.dt)
        assert x[1] >= -0.8 - 2e-3
    assert x[1] >= -1.0 + cfg.wall_clearance - 1e-3 and "relaxed" not in plan.message


def test_initial_guess_replaces_the_warm_start_for_one_tick(
    path_solver: MPCSolver, path_behavior: Behavior
) -> None:
    # A person right ahead: a guess passing on the left leads to a plan on the left.
    humans = np.tile(np.array([2.0, 0.0]), (N + 1, 1, 1))
    context = MPCContext(humans=humans, path=np.array([[0.0, 0.0], [20.0, 0.0]]))
    for side in (1.0, -1.0):
        path_solver.reset_warm_start()
        t = np.linspace(0.0, 1.0, N + 1)
        states = np.column_stack(
            [3.0 * t, side * 1.0 * np.sin(np.pi * t), np.zeros(N + 1), np.full(N + 1, 2.0)]
        )
        path_solver.set_initial_guess(states)
        plan = path_solver.solve(np.array([0.0, 0.0, 0.0, 2.0]), context, path_behavior)
        assert plan.status == "optimal"
        passing = plan.states[np.argmin(np.abs(plan.states[:, 0] - 2.0)), 1]
        assert np.sign(passing) == side
    with pytest.raises(SolverError, match="initial guess"):
        path_solver.set_initial_guess(np.zeros((3, 4)))
