"""The Planner protocol, the warm start as a value, and the shape of the mpc package.

Both planners implement :class:`heyrobot.mpc.Planner`; ``drive`` below is typed against the
protocol only, so mypy checks that both fit it. The warm start handed from one planner to the
next is a frozen value of read-only arrays.
"""

from __future__ import annotations

import ast
import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from heyrobot.costs import Behavior, CostLimits, compile_cost
from heyrobot.errors import CostSpecError, SolverError
from heyrobot.mpc import (
    MPCConfig,
    MPCContext,
    MPCSolver,
    Plan,
    Planner,
    TopologyPlanner,
    TopologySettings,
    TopologyWarmStart,
    WarmStart,
)

N = 12
CONFIG = MPCConfig(horizon=N, n_humans=2, n_halfspaces=4)
PATH = np.array([[0.0, 0.0], [20.0, 0.0]])
MPC_DIR = Path(__file__).resolve().parents[2] / "src" / "heyrobot" / "mpc"


def _context() -> MPCContext:
    t = CONFIG.dt * np.arange(N + 1)
    humans = np.array([[4.0, 0.3]])[None] + np.array([-0.8, 0.0])[None, None] * t[:, None, None]
    return MPCContext(humans=humans, path=PATH)


def drive(planner: Planner, behavior: Behavior, ticks: int) -> list[Plan]:
    """A closed loop that knows only the protocol (mypy checks both planners against it)."""
    x = np.array([0.0, 0.0, 0.0, 0.5])
    plans = []
    for _ in range(ticks):
        plan = planner.solve(x, _context(), behavior)
        plans.append(plan)
        x = plan.states[1]
    return plans


def test_both_planners_implement_the_protocol() -> None:
    behavior = Behavior.default("path")
    single = MPCSolver(CONFIG, behavior.spec)
    tmpc = TopologyPlanner(CONFIG, behavior.spec, settings=TopologySettings(n_guided=1, workers=1))
    try:
        for planner in (single, tmpc):
            assert isinstance(planner, Planner)
            plans = drive(planner, behavior, 3)
            assert [p.status for p in plans] == ["optimal"] * 3
            warm = planner.warm_start()
            assert isinstance(warm, WarmStart) and warm.horizon == N
            assert warm.trajectory is not None and warm.trajectory.shape == (N + 1, 7)
        assert not isinstance(single.warm_start(), TopologyWarmStart)
        tmpc_warm = tmpc.warm_start()
        assert isinstance(tmpc_warm, TopologyWarmStart) and len(tmpc_warm.guided) == 1
        assert not isinstance(object(), Planner)
    finally:
        single.close()
        tmpc.close()
        tmpc.close()  # twice is fine


def test_a_warm_start_value_continues_like_copying_from_the_solver() -> None:
    behavior = Behavior.default("path")
    source = MPCSolver(CONFIG, behavior.spec)
    drive(source, behavior, 4)
    warm = source.warm_start()
    assert warm.trajectory is not None
    with pytest.raises(ValueError, match="read-only"):
        warm.trajectory[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        warm.failed_ticks = 3  # type: ignore[misc]
    x = np.array([1.0, 0.05, 0.0, 0.9])
    by_value = MPCSolver(CONFIG, behavior.spec)
    by_value.set_warm_start(warm)
    copied = MPCSolver(CONFIG, behavior.spec)
    copied.copy_warm_start_from(source)
    # The source keeps solving; the value taken before is unaffected.
    drive(source, behavior, 2)
    a = by_value.solve(x, _context(), behavior)
    b = copied.solve(x, _context(), behavior)
    assert a.status == b.status == "optimal" and a.solver == b.solver
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.inputs, b.inputs)
    cold = MPCSolver(CONFIG, behavior.spec).solve(x, _context(), behavior)
    assert not np.array_equal(cold.states, a.states)  # the warm start was used


def test_warm_starts_pass_between_single_and_topology_planners() -> None:
    behavior = Behavior.default("path")
    single = MPCSolver(CONFIG, behavior.spec)
    tmpc = TopologyPlanner(CONFIG, behavior.spec, settings=TopologySettings(n_guided=2, workers=1))
    try:
        drive(tmpc, behavior, 3)
        warm = tmpc.warm_start()
        single.set_warm_start(warm)  # takes the unguided MPC's (the executed plan's)
        unguided = tmpc.unguided.warm_start()
        assert unguided.trajectory is not None and single.warm_start().trajectory is not None
        np.testing.assert_array_equal(single.warm_start().trajectory, unguided.trajectory)
        other = TopologyPlanner(
            CONFIG, behavior.spec, settings=TopologySettings(n_guided=2, workers=1)
        )
        try:
            other.set_warm_start(warm)
            again = other.warm_start()
            assert again.last_sides == warm.last_sides
            assert again.guided is not None and warm.guided is not None
            assert [g.sides for g in again.guided] == [g.sides for g in warm.guided]
            # From a single solver: the classes are forgotten.
            other.copy_warm_start_from(single)
            forgotten = other.warm_start()
            assert forgotten.last_sides is None and forgotten.last_states is None
            assert forgotten.guided is not None
            assert all(g.sides is None for g in forgotten.guided)
        finally:
            other.close()
    finally:
        tmpc.close()


def test_a_warm_start_of_another_horizon_is_ignored_and_misuse_raises() -> None:
    behavior = Behavior.default("path")
    solver = MPCSolver(CONFIG, behavior.spec)
    drive(solver, behavior, 2)
    before = solver.warm_start()
    solver.set_warm_start(WarmStart(horizon=N + 1, trajectory=np.zeros((N + 2, 7))))
    after = solver.warm_start()
    assert before.trajectory is not None and after.trajectory is not None
    np.testing.assert_array_equal(after.trajectory, before.trajectory)
    with pytest.raises(SolverError, match="WarmStart"):
        solver.set_warm_start({"horizon": N})  # type: ignore[arg-type]
    with pytest.raises(SolverError, match="shape"):
        solver.set_warm_start(WarmStart(horizon=N, trajectory=np.zeros((N + 1, 4))))
    solver.set_warm_start(WarmStart(horizon=N))  # an empty warm start: the next tick is cold
    assert solver.warm_start().trajectory is None
    assert solver.solve(np.zeros(4), _context(), behavior).status == "optimal"


def test_from_compiled_rebuilds_validate_against_its_cost_limits() -> None:
    goal = Behavior.default("goal")  # 4 terms
    path = Behavior.default("path")  # 5 terms
    limits = dataclasses.replace(CostLimits.from_unicycle(CONFIG.limits), max_terms=4)
    solver = MPCSolver.from_compiled(CONFIG, compile_cost(goal.spec, n_humans=2, limits=limits))
    with pytest.raises(CostSpecError, match="limit of 4"):
        solver.rebuild(path.spec)
    rebuilt = solver.rebuild(goal.spec)
    assert rebuilt.cost.limits == limits
    with pytest.raises(CostSpecError, match="limit of 4"):
        rebuilt.rebuild(path.spec)
    # With the default limits the same cost compiles.
    assert MPCSolver(CONFIG, goal.spec).rebuild(path.spec).cost.limits.max_terms == 16


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports (module level, TYPE_CHECKING blocks and functions)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module is not None and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def test_the_mpc_package_has_no_import_cycle_and_no_robot_imports() -> None:
    files = sorted(MPC_DIR.glob("*.py"))
    assert len(files) > 10
    modules = {f"heyrobot.mpc.{p.stem}": p for p in files if p.stem != "__init__"}
    graph = {}
    for name, path in modules.items():
        imports = _imports(path)
        robots = sorted(
            m for m in imports if m == "heyrobot.robots" or m.startswith("heyrobot.robots.")
        )
        assert not robots, f"{name} imports {robots}"
        graph[name] = {m for m in imports if m in modules and m != name}
    # Depth-first search for a cycle.
    state: dict[str, int] = {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                raise AssertionError(f"import cycle: {' -> '.join([*trail, node, nxt])}")
            if nxt not in state:
                visit(nxt, [*trail, node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert "heyrobot.mpc._solver" in graph["heyrobot.mpc._topology"]
    assert "heyrobot.mpc._topology" not in graph["heyrobot.mpc._solver"]


def test_importing_the_mpc_loads_no_robot_backend() -> None:
    code = "import sys, heyrobot.mpc; print(sorted(m for m in sys.modules if 'robots' in m))"
    env_path = str(MPC_DIR.parents[1])
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
        env={"PYTHONPATH": env_path, "PATH": ""},
    )
    assert out.stdout.strip() == "[]"


def test_every_mpc_source_file_is_under_800_lines() -> None:
    sizes = {p.name: len(p.read_text().splitlines()) for p in MPC_DIR.glob("*.py")}
    assert sizes and max(sizes.values()) < 800, sizes
