"""Non-finite inputs and costs undefined where the robot is: bounded solves, never a hang.

The scenarios that hung before run in a child process with a timeout, so a regression is a
failed test, not a hung suite.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from typing import Any

import numpy as np
import pytest

from heyrobot.costs import (
    Behavior,
    CostLimits,
    CostSpec,
    compile_cost,
    custom_term,
    template_term,
)
from heyrobot.errors import ConfigError, SolverError
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver, TopologyPlanner
from heyrobot.state import RobotState

N = 15
CONFIG = MPCConfig(horizon=N, n_humans=2, n_halfspaces=4)
PER_SOLVE_S = 2.0
"""Generous bound of one solve on a loaded 2-core machine (a healthy one takes ms)."""

_PRELUDE = textwrap.dedent(
    """
    import json, math, sys, time
    import numpy as np
    from heyrobot.costs import Behavior, CostSpec, custom_term, template_term
    from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver
    from heyrobot.state import RobotState

    N = 15
    rows = []

    def timed(solver, state, ctx, behavior, label):
        t = time.perf_counter()
        plan = solver.solve(state, ctx, behavior)
        rows.append({"label": label, "status": plan.status, "solver": plan.solver,
                     "seconds": time.perf_counter() - t, "message": plan.message[:300],
                     "a": plan.command.a, "omega": plan.command.omega})
        print(json.dumps(rows[-1]), flush=True)
        return plan
    """
)


def _run_bounded(body: str, timeout: float) -> list[dict[str, Any]]:
    """Run ``body`` (after the prelude) in a child process; its printed rows."""
    script = _PRELUDE + textwrap.dedent(body)
    try:
        done = subprocess.run(
            [sys.executable, "-c", script],
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except subprocess.TimeoutExpired as exc:
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        pytest.fail(f"the solves did not return within {timeout} s (hung); got so far:\n{out}")
    assert done.returncode == 0, done.stderr[-3000:]
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


@pytest.mark.parametrize(
    ("primary", "fallback"), [("rti", "fatrop"), ("fatrop", "ipopt"), ("ipopt", None)]
)
def test_a_cost_undefined_past_x_16_gives_bounded_failed_plans(
    primary: str, fallback: str | None
) -> None:
    # sqrt(16 - x) passes validation in the default +-15 m workspace; near and past x = 16
    # the cost is NaN. Every solver (and the fatrop fallback, which used to loop for ever
    # in its inertia correction) must return a fallback or brake plan quickly.
    rows = _run_bounded(
        f"""
        spec = CostSpec(terms=(template_term("goal"),
                               custom_term("wall", "sqrt(16 - x)", "a wall at x = 16")),
                        params=())
        cfg = MPCConfig(horizon=N, n_humans=2, n_halfspaces=4, nlp_solver={primary!r},
                        fallback_nlp_solver={fallback!r})
        solver = MPCSolver(cfg, spec)
        behavior = Behavior.from_spec(spec)
        ctx = MPCContext.empty(N, goal=(30.0, 0.0))
        for x in (10.0, 15.0, 15.9, 16.0, 16.5, 17.0, 20.0):
            for _ in range(4):  # the fallback runs on every third failed tick
                timed(solver, np.array([x, 0.0, 0.0, 1.0]), ctx, behavior, x)
        """,
        timeout=120.0,
    )
    assert len(rows) == 28
    for row in rows:
        assert float(row["seconds"]) < PER_SOLVE_S, row
        if float(row["label"]) >= 16.0:
            # The cost is undefined at the current state: no plan can be optimal.
            assert row["status"] in ("fallback", "brake"), row
    assert any(row["status"] == "optimal" for row in rows if float(row["label"]) == 10.0)


def test_a_nan_robot_state_brakes_at_once_instead_of_hanging() -> None:
    rows = _run_bounded(
        """
        behavior = Behavior.default("path")
        solver = MPCSolver(MPCConfig(horizon=N, n_humans=2, n_halfspaces=4), behavior.spec)
        ctx = MPCContext(humans=np.zeros((N + 1, 0, 2)), path=np.array([[0.0, 0.0], [20.0, 0.0]]))
        timed(solver, np.array([0.0, 0.0, 0.0, 1.0]), ctx, behavior, "finite")
        for state in (RobotState(x=math.nan, y=0.0, theta=0.0, v=1.0),
                      RobotState(x=1.0, y=0.0, theta=math.inf, v=1.0),
                      RobotState(x=1.0, y=0.0, theta=0.0, v=math.nan),
                      np.array([math.nan, 0.0, 0.0, 0.0]),
                      np.array([1e9, 0.0, 0.0, 0.0])):
            for _ in range(4):
                timed(solver, state, ctx, behavior, "bad")
        timed(solver, np.array([0.1, 0.0, 0.0, 1.0]), ctx, behavior, "finite again")
        """,
        timeout=60.0,
    )
    assert [row["label"] for row in rows] == ["finite"] + ["bad"] * 20 + ["finite again"]
    for row in rows:
        assert float(row["seconds"]) < PER_SOLVE_S, row
    for row in rows[1:-1]:
        assert row["status"] == "brake" and row["solver"] == "brake", row
        assert float(row["a"]) <= 0.0 and row["omega"] == 0.0, row
        assert "not finite or out of range" in str(row["message"])
    assert rows[-1]["status"] == "optimal"


def test_brake_plan_for_an_unknown_pose_keeps_the_known_speed(
    goal_solver: MPCSolver, goal_behavior: Behavior
) -> None:
    ctx = MPCContext.empty(N, goal=(5.0, 0.0))
    plan = goal_solver.solve(RobotState(x=math.nan, y=0.0, theta=0.0, v=1.2), ctx, goal_behavior)
    assert plan.status == "brake" and plan.iterations == 0
    assert plan.command.a == CONFIG.limits.a_min  # full braking from 1.2 m/s
    assert np.all(np.isnan(plan.states[:, 0]))  # the position is unknown
    assert plan.states[-1, 3] == 0.0  # but the stop is planned: standstill at the end
    # With the speed unknown too, it brakes from the speed the last stop predicted: 1.2 m/s
    # less 0.3 m/s per tick, until it has stopped (then it commands nothing).
    speeds = []
    for _ in range(6):
        plan = goal_solver.solve(np.full(4, math.nan), ctx, goal_behavior)
        assert plan.status == "brake" and plan.command.omega == 0.0
        speeds.append(plan.states[1, 3])
    assert speeds == pytest.approx([0.6, 0.3, 0.0, 0.0, 0.0, 0.0])
    assert plan.command.a == 0.0
    # Knowing nothing at all (no previous plan), it brakes from v_max.
    goal_solver.solve(np.zeros(4), ctx, goal_behavior)
    goal_solver.reset_warm_start()
    plan = goal_solver.solve(np.full(4, math.nan), ctx, goal_behavior)
    assert plan.command.a == CONFIG.limits.a_min and plan.states[1, 3] == pytest.approx(
        CONFIG.limits.v_max + CONFIG.dt * CONFIG.limits.a_min
    )


def test_topology_planner_brakes_on_a_nan_state() -> None:
    behavior = Behavior.default("goal")
    planner = TopologyPlanner(CONFIG, behavior.spec, n_guided=2, workers=1)
    humans = np.tile(np.array([[3.0, 0.2]]), (N + 1, 1, 1))
    ctx = MPCContext(humans=humans, goal=(8.0, 0.0))
    assert planner.solve(np.zeros(4), ctx, behavior).status == "optimal"
    plan = planner.solve(RobotState(x=0.0, y=math.nan, theta=0.0, v=0.5), ctx, behavior)
    assert plan.status == "brake" and plan.message.startswith("tmpc unguided")
    choice = planner.last_choice
    assert choice is not None and choice.n_feasible == 0 and len(choice.candidates) == 1
    assert planner.solve(np.zeros(4), ctx, behavior).status == "optimal"


def test_a_context_changed_to_nan_after_construction_is_refused(
    goal_solver: MPCSolver, goal_behavior: Behavior
) -> None:
    humans = np.tile(np.array([[3.0, 0.5]]), (N + 1, 1, 1))
    ctx = MPCContext(humans=humans, goal=(8.0, 0.0))
    ctx.humans.setflags(write=True)
    ctx.humans[4, 0, 1] = math.nan  # a careless integrator writes into the context
    with pytest.raises(SolverError, match=r"humans must be finite"):
        goal_solver.solve(np.zeros(4), ctx, goal_behavior)
    with pytest.raises(SolverError, match=r"humans must be finite"):
        MPCContext(humans=np.full((N + 1, 1, 2), math.nan))
    with pytest.raises(SolverError, match=r"within 1e\+06 m"):
        MPCContext(humans=np.full((N + 1, 1, 2), 1e7))
    with pytest.raises(SolverError, match=r"path"):
        MPCContext(humans=np.zeros((N + 1, 0, 2)), path=np.array([[0.0, 0.0], [math.inf, 0.0]]))


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_extreme_halfspaces_brake_instead_of_reaching_the_solver(
    goal_solver: MPCSolver, goal_behavior: Behavior
) -> None:
    # Finite rows whose normalisation overflows: the packed parameters are not finite.
    hs = np.zeros((N + 1, 1, 3))
    hs[:, 0] = (1e-11, 0.0, 1e300)
    ctx = MPCContext(humans=np.zeros((N + 1, 0, 2)), halfspaces=hs, goal=(5.0, 0.0))
    plan = goal_solver.solve(np.zeros(4), ctx, goal_behavior)
    assert plan.status == "brake" and "non-finite solver parameter" in plan.message


def test_wall_time_cap_reaches_ipopt_and_stops_the_cascade() -> None:
    behavior = Behavior.default("goal")
    ctx = MPCContext.empty(N, goal=(5.0, 0.0))
    tiny = MPCConfig(
        horizon=N,
        n_humans=2,
        n_halfspaces=4,
        nlp_solver="ipopt",
        fallback_nlp_solver=None,
        max_wall_time=1e-9,
    )
    plan = MPCSolver(tiny, behavior.spec).solve(np.zeros(4), ctx, behavior)
    assert plan.status != "optimal" and "WallTime" in plan.message
    # With RTI failing first (NaN cost at the state), the fallback is not even tried.
    spec = CostSpec(
        terms=(template_term("goal"), custom_term("wall", "sqrt(16 - x)", "w")), params=()
    )
    cascade = MPCConfig(horizon=N, n_humans=2, n_halfspaces=4, max_wall_time=1e-9)
    plan = MPCSolver(cascade, spec).solve(
        np.array([16.5, 0.0, 0.0, 0.0]), ctx, Behavior.from_spec(spec)
    )
    assert plan.status == "brake" and "fatrop: not tried" in plan.message
    with pytest.raises(ConfigError, match="max_wall_time"):
        MPCConfig(max_wall_time=0.0)


def test_config_refuses_booleans_and_unbounded_iteration_caps() -> None:
    with pytest.raises(ConfigError, match="max_iter"):
        MPCConfig(max_iter=True)
    with pytest.raises(ConfigError, match="max_iter"):
        MPCConfig(max_iter=10**7)
    with pytest.raises(ConfigError, match="dt"):
        MPCConfig(dt="0.1")  # type: ignore[arg-type]


def test_from_compiled_keeps_the_cost_limits_for_rebuilds() -> None:
    limits = CostLimits.from_unicycle(CONFIG.limits).with_workspace_around(
        [[0.0, 0.0], [37.5, 0.0]], margin=5.0
    )
    compiled = compile_cost(Behavior.default("goal").spec, n_humans=2, limits=limits)
    solver = MPCSolver.from_compiled(CONFIG, compiled)
    rebuilt = solver.rebuild(Behavior.default("path").spec)
    assert rebuilt.cost.limits == limits
    planner = TopologyPlanner(
        CONFIG, Behavior.default("goal").spec, n_guided=1, workers=1, cost_limits=limits
    )
    assert planner.unguided.rebuild(Behavior.default("path").spec).cost.limits == limits


def test_behaviour_with_non_finite_weights_is_refused_as_solver_misuse(
    goal_solver: MPCSolver,
) -> None:
    class Fake:
        spec = Behavior.default("goal").spec
        weights = {name: math.nan for name in goal_solver.cost.term_names}
        params: dict[str, float] = {}

    with pytest.raises(SolverError, match="weights must be finite"):
        goal_solver.solve(np.zeros(4), MPCContext.empty(N), Fake())  # type: ignore[arg-type]


def test_the_stage_cost_check_is_finite_for_a_valid_cost(
    goal_solver: MPCSolver, goal_behavior: Behavior
) -> None:
    # The solver starts fatrop normally when the cost is defined (no false alarms).
    cfg = MPCConfig(
        horizon=N, n_humans=2, n_halfspaces=4, nlp_solver="fatrop", fallback_nlp_solver=None
    )
    solver = MPCSolver(cfg, goal_behavior.spec)
    plan = solver.solve(np.zeros(4), MPCContext.empty(N, goal=(5.0, 1.0)), goal_behavior)
    assert plan.status == "optimal" and plan.solver == "fatrop"
    assert math.isfinite(plan.cost)
