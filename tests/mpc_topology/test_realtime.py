"""The T-MPC's tick budget and its options: a deadline, shared guided problems, the authors'
ranking and class constraints, no corridor rows, the slack for nearly feasible plans."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import pytest

from heyrobot.costs import Behavior
from heyrobot.errors import ConfigError
from heyrobot.mpc import (
    MPCConfig,
    MPCContext,
    TopologyChoice,
    TopologySettings,
    safe_flight_corridor,
)

if TYPE_CHECKING:
    from heyrobot.mpc._topology import TopologyPlanner

CONFIG = MPCConfig(n_humans=6)
N = CONFIG.horizon
DT = CONFIG.dt
PATH = np.array([[0.0, 0.0], [40.0, 0.0]])
WALLS = np.array([[[-5.0, -3.0], [45.0, -3.0]], [[-5.0, 3.0], [45.0, 3.0]]])


@pytest.fixture(scope="module")
def behavior() -> Behavior:
    return Behavior.default("path")


def _planner(behavior: Behavior, config: MPCConfig = CONFIG, **options: object) -> TopologyPlanner:
    from heyrobot.mpc._topology import TopologyPlanner

    settings = TopologySettings(**options)  # type: ignore[arg-type]
    return TopologyPlanner(config, behavior.spec, settings=settings)


@pytest.fixture
def planners() -> Iterator[list[TopologyPlanner]]:
    made: list[TopologyPlanner] = []
    yield made
    for planner in made:
        planner.close()


def _two_people(walls: bool = False) -> MPCContext:
    t = DT * np.arange(N + 1)
    start = np.array([[4.0, -0.8], [4.5, 0.9]])
    humans = start[None] + np.array([-1.0, 0.0])[None, None] * t[:, None, None]
    halfspaces = None
    if walls:
        seeds = np.column_stack([np.linspace(0.0, 3.0, N + 1), np.zeros(N + 1)])
        halfspaces = safe_flight_corridor(
            seeds, segments=WALLS, n_halfspaces=CONFIG.n_halfspaces, clearance=0.35
        )
    return MPCContext(humans=humans, path=PATH, halfspaces=halfspaces)


def test_a_tick_past_its_deadline_skips_candidates_and_returns_a_safe_plan(
    behavior: Behavior, planners: list[TopologyPlanner]
) -> None:
    config = replace(CONFIG, max_wall_time=1e-4)  # gone before the first guided solve
    planner = _planner(behavior, config, n_guided=4, workers=1)
    planners.append(planner)
    started = time.perf_counter()
    plan = planner.solve(np.array([0.0, 0.0, 0.0, 1.5]), _two_people(), behavior)
    took = time.perf_counter() - started
    assert plan.status in ("optimal", "fallback", "brake")
    assert math.isfinite(plan.command.a) and math.isfinite(plan.command.omega)
    choice = planner.last_choice
    assert choice is not None and len(choice.candidates) >= 3
    skipped = [c for c in choice.candidates[1:] if c.plan.solver == "skipped"]
    assert skipped and all("deadline" in c.plan.message for c in skipped)
    assert took < 1.0  # one unguided RTI step, not five cold solves (a hiccup of margin)
    assert dict(choice.phases).keys() >= {"guidance", "solve", "rank"}


def test_guided_solvers_share_one_problem_and_solve_concurrently(
    behavior: Behavior, planners: list[TopologyPlanner]
) -> None:
    threaded = _planner(behavior, n_guided=3, workers=2)
    serial = _planner(behavior, n_guided=3, workers=1)
    planners.extend([threaded, serial])
    problems = {id(slot.solver._problem) for slot in threaded._slots}
    assert len(problems) == 1
    assert id(threaded.unguided._problem) not in problems
    buffers = {id(slot.solver._runner.io.p) for slot in threaded._slots}
    assert len(buffers) == 3
    x = np.array([0.0, 0.0, 0.0, 1.5])
    context = _two_people()
    for _ in range(3):
        a = threaded.solve(x, context, behavior)
        b = serial.solve(x, context, behavior)
        np.testing.assert_allclose(a.states, b.states, atol=1e-9)


def test_the_authors_ranking_credits_only_the_guided_class_executed_last(
    behavior: Behavior, planners: list[TopologyPlanner]
) -> None:
    planner = _planner(behavior, n_guided=2, consistency_bonus=0.25, consistency_unguided=False)
    planners.append(planner)
    x = np.array([0.0, 0.0, 0.0, 1.5])
    context = _two_people()
    for _ in range(4):
        planner.solve(x, context, behavior)
        choice = planner.last_choice
        assert choice is not None
        unguided = choice.candidates[0]
        assert unguided.score == unguided.cost or unguided.status != "optimal"
        credited = [c for c in choice.candidates[1:] if c.score < c.cost]
        assert all(c.score == pytest.approx(0.75 * c.cost) for c in credited)
    # After a guided plan was executed, its class is credited at the next tick; after the
    # unguided one nothing is.
    previous_guided = planner._last_guided
    planner.solve(x, context, behavior)
    choice = planner.last_choice
    assert choice is not None
    credited = [c for c in choice.candidates if c.score < c.cost]
    if not previous_guided:
        assert credited == []


def test_without_corridor_constraints_the_mpcs_get_only_the_class_rows(
    behavior: Behavior, planners: list[TopologyPlanner]
) -> None:
    planner = _planner(behavior, n_guided=2, corridor_constraints=False)
    planners.append(planner)
    assert planner.unguided.config.n_halfspaces == 0
    assert planner._guided_config.n_halfspaces == planner.settings.class_rows
    assert planner.config.n_halfspaces == CONFIG.n_halfspaces  # what the caller builds
    plan = planner.solve(np.array([0.0, 0.0, 0.0, 1.5]), _two_people(walls=True), behavior)
    assert plan.status == "optimal"


def test_linearized_class_rows_face_the_guidance_at_the_robot_radius(behavior: Behavior) -> None:
    from heyrobot.mpc._guidance import guidance_candidates
    from heyrobot.mpc._guided import LINEARIZED_RADIUS, guided_context
    from heyrobot.mpc._path import Polyline

    context = _two_people()
    x0 = np.array([0.0, 0.0, 0.0, 1.5])
    clear = np.full(2, CONFIG.robot_radius + CONFIG.safety_margin + 0.1 + CONFIG.human_radius)
    candidates = guidance_candidates(
        x0, Polyline.from_points(PATH), 0.0, context.humans, clear, dt=DT, v_nominal=1.5, a_max=1.5
    )
    candidate = candidates[0]
    rows = guided_context(
        CONFIG,
        context,
        candidate,
        x0,
        class_rows=3,
        clearances=clear,
        margin=0.1,
        mode="linearized",
    ).halfspaces
    assert rows is not None and rows.shape == (N + 1, 3, 3)
    # Both people get a row at every stage after the first; the third is padding.
    assert np.all(rows[0, :, :2] == 0.0)
    assert np.all(rows[1:, 2, :2] == 0.0) and np.all(rows[1:, 2, 2] == 1e3)
    np.testing.assert_allclose(np.linalg.norm(rows[1:, :2, :2], axis=-1), 1.0)
    # After the solver subtracts the wall clearance the plane is robot_radius + 1 mm from
    # the person's centre, on the guidance's side (while the people are still ahead: a plane
    # the robot is already beyond is moved out to it, as in the tangent mode).
    used = rows[1:11, :2]  # (10 stages, 2 people, 3)
    a, b = used[..., :2], used[..., 2]
    order = np.argsort(
        [np.min(np.linalg.norm(context.humans[:, j] - candidate.positions, axis=1)) for j in (0, 1)]
    )
    centres = context.humans[1:11][:, order]
    offset = np.einsum("srj,srj->sr", a, centres) - (b - CONFIG.wall_clearance)
    np.testing.assert_allclose(offset, CONFIG.robot_radius + LINEARIZED_RADIUS, atol=1e-9)
    guide = candidate.positions[1:11, None, :]
    assert np.all(np.einsum("srj,srj->sr", a, guide) <= b - CONFIG.wall_clearance + 1e-9)


def test_a_nearly_feasible_candidate_is_executed_within_the_slack(
    behavior: Behavior, planners: list[TopologyPlanner]
) -> None:
    # Without the rest-point rows (off in the paper preset, the slack's user): their attempt
    # runs first and leaves the RTI's QP warm-started elsewhere.
    config = replace(CONFIG, inflate_between_nodes=False, n_humans=1, yield_time=0.0)
    # A person standing just inside the clearance of a robot at rest: no plan restores it
    # at the first stage; the unguided MPC's iterate violates the clearance by about 0.2.
    humans = np.tile(np.array([[0.95 * config.min_distance, 0.0]]), (N + 1, 1, 1))
    context = MPCContext(humans=humans, path=PATH)
    strict = _planner(behavior, config, n_guided=0)
    tight = _planner(behavior, config, n_guided=0, slack=0.1)
    slack = _planner(behavior, config, n_guided=0, slack=0.3)
    planners.extend([strict, tight, slack])
    x = np.array([0.0, 0.0, 0.0, 0.0])
    for planner in (strict, tight):
        braked = planner.solve(x, context, behavior)
        assert braked.status in ("brake", "fallback") and "nearly feasible" not in braked.message
    taken = slack.solve(x, context, behavior)
    assert taken.status == "fallback" and "nearly feasible unguided" in taken.message
    assert "within the slack 0.3" in taken.message and math.isfinite(taken.cost)
    assert slack.unguided.warm_start().trajectory is not None


def test_a_guided_candidate_not_usable_yet_goes_on_from_its_iterate(
    behavior: Behavior, planners: list[TopologyPlanner]
) -> None:
    # One RTI step per tick and guided candidate: a candidate started from its guidance is
    # rarely usable at once; its slot keeps its class for the next ticks.
    planner = _planner(behavior, n_guided=2, guided_iterations=1)
    planners.append(planner)
    x = np.array([0.0, 0.0, 0.0, 1.5])
    context = _two_people()
    kept = False
    for _ in range(4):
        planner.solve(x, context, behavior)
        for slot in planner._slots:
            kept = kept or (slot.failures > 0 and slot.sides is not None)
    assert kept
    assert all(slot.failures <= 2 for slot in planner._slots)


def test_cold_starts_bound_the_new_classes_of_a_tick(
    behavior: Behavior, planners: list[TopologyPlanner]
) -> None:
    planner = _planner(behavior, n_guided=4, cold_starts=1)
    planners.append(planner)
    x = np.array([0.0, 0.0, 0.0, 1.5])
    context = _two_people()
    planner.solve(x, context, behavior)
    choice = planner.last_choice
    assert choice is not None and len(choice.candidates) == 2  # unguided + one new class
    planner.solve(x, context, behavior)
    choice = planner.last_choice
    assert choice is not None and 2 <= len(choice.candidates) <= 3  # one more at most


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("cold_starts", -1),
        ("class_constraints", "round"),
        ("consistency_unguided", 1),
        ("corridor_constraints", "no"),
        ("guided_iterations", 0),
        ("guided_iterations", 1.5),
        ("give_up_after", 0),
        ("give_up_after", 1.5),
        ("give_up_after", 101),
        ("slack", -0.1),
        ("slack", 0.9),
        ("slack", math.nan),
    ],
)
def test_bad_new_options_raise(option: str, value: object) -> None:
    with pytest.raises(ConfigError, match=option):
        TopologySettings(**{option: value})  # type: ignore[arg-type]


def test_building_does_not_hold_up_another_thread(behavior: Behavior) -> None:
    # A rebuild runs off the control thread: another thread keeps running meanwhile (the
    # builds release the GIL often enough for a 10 ms loop to keep ticking).
    ticks: list[float] = []
    done = threading.Event()

    def loop() -> None:
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.01)

    thread = threading.Thread(target=loop)
    thread.start()
    try:
        planner = _planner(behavior, n_guided=4)
        planner.close()
    finally:
        done.set()
        thread.join()
    gaps = np.diff(ticks)
    assert gaps.size >= 2 and float(gaps.max()) < 1.0


def _paper_run(workers: int, ticks: int) -> tuple[list[tuple[float, float]], list[str]]:
    """The paper preset's T-MPC on ``paper_corridor`` seed 0 for ``ticks`` ticks: the
    commands and every candidate's message."""
    from heyrobot.assistants import offline_client
    from heyrobot.cli._bench.realtime import paper_problem
    from heyrobot.experiments._preset import PAPER_SETTINGS
    from heyrobot.mpc import PlannerKind
    from heyrobot.mpc._topology import TopologyPlanner
    from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig

    robot, mpc = paper_problem("paper_corridor", 0)
    kind = PlannerKind(TopologyPlanner, settings=replace(PAPER_SETTINGS, workers=workers))
    clock = NavigatorConfig(clock="simulated", latency=FixedLatency(seconds=0.0))
    commands: list[tuple[float, float]] = []
    messages: list[str] = []
    with Navigator(robot, llm=offline_client(), mpc=mpc, planner=kind, config=clock, seed=0) as nav:
        for _ in range(ticks):
            record = nav.step()
            commands.append((record.command.a, record.command.omega))
            choice = nav.planner.diagnostics
            assert isinstance(choice, TopologyChoice)
            messages.extend(c.plan.message for c in choice.candidates)
    return commands, messages


def test_giving_up_on_a_candidate_does_not_depend_on_thread_timing() -> None:
    # The paper preset gives up on a guided candidate still not usable after two RTI steps
    # once the unguided MPC has an optimal plan (give_up_after=2). Only the unguided MPC's
    # outcome decides, so one thread and two make the same plans, tick for tick.
    from heyrobot.experiments._preset import PAPER_SETTINGS

    assert PAPER_SETTINGS.give_up_after == 2
    serial, serial_messages = _paper_run(workers=1, ticks=100)
    threaded, threaded_messages = _paper_run(workers=2, ticks=100)
    assert threaded == serial
    assert threaded_messages == serial_messages
    given_up = [m for m in serial_messages if "given up after 2 steps" in m]
    assert given_up, "no candidate was given up on: the test no longer exercises the rule"
