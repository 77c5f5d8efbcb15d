"""TopologyPlanner: selection, the head-on group, the failure contract and the API.

``heyrobot.mpc._topology`` is imported inside the tests, not at collection: importing it
makes ``topology`` an attribute of ``heyrobot.mpc``, which the export test of that package
would see as an undeclared public name.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np
import pytest

from heyrobot.cli._bench.tmpc import headon_episode
from heyrobot.costs import Behavior, reference_spec
from heyrobot.errors import ConfigError, SolverError
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver, TopologySettings
from heyrobot.mpc._guidance import passing_sides

if TYPE_CHECKING:
    from heyrobot.mpc._topology import TopologyPlanner

CONFIG = MPCConfig(n_humans=6)
N = CONFIG.horizon
DT = CONFIG.dt
PATH = np.array([[0.0, 0.0], [40.0, 0.0]])


@pytest.fixture(scope="module")
def behavior() -> Behavior:
    return Behavior.default("path")


@pytest.fixture(scope="module")
def planner(behavior: Behavior) -> Iterator[TopologyPlanner]:
    from heyrobot.mpc._topology import TopologyPlanner

    settings = TopologySettings(n_guided=4, consistency_bonus=0.0, avoid_dead_ends=False)
    tmpc = TopologyPlanner(CONFIG, behavior.spec, settings=settings)
    yield tmpc
    tmpc.close()


@pytest.fixture(scope="module")
def single(behavior: Behavior) -> MPCSolver:
    return MPCSolver(CONFIG, behavior.spec)


def _two_people() -> MPCContext:
    t = DT * np.arange(N + 1)
    start = np.array([[4.0, -0.8], [4.5, 0.9]])
    humans = start[None] + np.array([-1.0, 0.0])[None, None] * t[:, None, None]
    return MPCContext(humans=humans, path=PATH)


def test_the_chosen_plan_is_the_cheapest_optimal_candidate(
    planner: TopologyPlanner, behavior: Behavior
) -> None:
    planner.reset_warm_start()
    context = _two_people()
    x = np.array([0.0, 0.0, 0.0, 1.5])
    plan = planner.solve(x, context, behavior)
    choice = planner.last_choice
    assert choice is not None
    assert len(choice.candidates) >= 3  # the unguided MPC and at least two classes
    optimal = [c for c in choice.candidates if c.status == "optimal"]
    assert choice.n_feasible == len(optimal) >= 2
    chosen = choice.candidates[choice.chosen]
    assert chosen.status == "optimal" and plan.status == "optimal"
    assert chosen.cost == pytest.approx(min(c.cost for c in optimal))
    assert plan.cost == chosen.cost
    np.testing.assert_allclose(plan.states, chosen.plan.states)
    assert plan.message.startswith(f"tmpc {choice.label} ({choice.n_feasible}/")
    # The guided plans stay in their classes: a side they decide is the prescribed one.
    for cand in choice.candidates[1:]:
        if cand.status != "optimal":
            continue
        labels = cand.label.split(".")
        idx = [int(part[:-1]) for part in labels]
        want = [1 if part[-1] == "L" else -1 for part in labels]
        got = passing_sides(cand.plan.states[:, :2], context.humans[:, idx], threshold=0.3)
        for g, w in zip(got.tolist(), want, strict=True):
            assert g in (0, w), cand.label


def test_the_class_of_the_last_tick_gets_the_bonus(behavior: Behavior) -> None:
    from heyrobot.mpc._topology import TopologyPlanner

    settings = TopologySettings(n_guided=2, consistency_bonus=0.5)
    planner = TopologyPlanner(CONFIG, behavior.spec, settings=settings)
    try:
        context = _two_people()
        x = np.array([0.0, 0.0, 0.0, 1.5])
        planner.solve(x, context, behavior)
        planner.solve(x, context, behavior)
        choice = planner.last_choice
        assert choice is not None
        for cand in choice.candidates:
            if cand.status == "optimal":
                assert cand.score <= cand.cost
        discounted = [c for c in choice.candidates if c.score < c.cost]
        assert discounted, "the previous class must be credited"
        assert all(c.score == pytest.approx(0.5 * c.cost) for c in discounted)
    finally:
        planner.close()


def test_tmpc_passes_the_group_that_traps_the_single_mpc(
    planner: TopologyPlanner, single: MPCSolver, behavior: Behavior
) -> None:
    # Five people abreast, shoulder to shoulder, walk head-on at 1 m/s in a 6 m corridor,
    # followed by three more; they do not make way.
    from heyrobot.mpc._topology import TopologyPlanner

    single.reset_warm_start()
    stuck = headon_episode(single, CONFIG, behavior, max_time=25.0)
    default = TopologyPlanner(CONFIG, behavior.spec)  # n_guided=4, avoid_dead_ends=True
    try:
        passed = headon_episode(default, CONFIG, behavior, max_time=25.0)
    finally:
        default.close()
    # The single MPC used to stop in front of the group and be walked into; it now keeps its
    # rest point out of their path and gets out of the way (docs/safety.md). Either way
    # never a contact the robot causes.
    assert stuck.at_fault_contacts == 0
    assert passed.success and passed.collisions == 0
    assert passed.min_distance > 0.0
    assert passed.duration_s < 20.0


def test_an_infeasible_start_brakes_without_raising(
    planner: TopologyPlanner, behavior: Behavior
) -> None:
    planner.reset_warm_start()
    x = np.array([0.0, 0.0, 0.0, 2.0])
    # A person right on top of the robot, walking into it: nothing is collision-free.
    t = DT * np.arange(N + 1)
    humans = np.array([[0.3, 0.0]])[None] + np.array([-1.0, 0.0])[None, None] * t[:, None, None]
    context = MPCContext(humans=humans, path=PATH)
    for _ in range(3):
        plan = planner.solve(x, context, behavior)
        assert plan.status in ("brake", "fallback")
        assert math.isfinite(plan.command.a) and math.isfinite(plan.command.omega)
        assert plan.message.startswith("tmpc ")
    assert plan.status == "brake"
    assert plan.command.a < 0.0 and abs(plan.command.omega) <= CONFIG.limits.omega_max
    choice = planner.last_choice
    assert choice is not None and choice.n_feasible == 0 and choice.chosen == 0


def test_misuse_raises_solver_errors(planner: TopologyPlanner, behavior: Behavior) -> None:
    with pytest.raises(SolverError, match="stages"):
        planner.solve(np.zeros(4), MPCContext.empty(N - 1), behavior)
    with pytest.raises(SolverError, match="state"):
        planner.solve(np.zeros(3), MPCContext.empty(N), behavior)
    with pytest.raises(SolverError, match="cost structure"):
        planner.solve(np.zeros(4), MPCContext.empty(N), Behavior.default("goal"))


def test_drop_in_surface_and_factory(planner: TopologyPlanner, behavior: Behavior) -> None:
    from heyrobot.mpc import TopologyPlanner, make_planner

    assert planner.config is CONFIG
    assert planner.build_time_s > 0.0
    assert planner.cost.spec.structure_key() == behavior.spec.structure_key()
    assert planner.n_guided == 4 and planner.workers >= 1
    sd = Behavior.from_spec(reference_spec("sd"))
    other = planner.rebuild(sd.spec)
    try:
        assert isinstance(other, TopologyPlanner) and other.n_guided == 4
        assert other.settings == planner.settings and not other.settings.avoid_dead_ends
        plan = other.solve(np.zeros(4), MPCContext.empty(N, goal=(5.0, 0.0)), sd)
        assert plan.status == "optimal"
        other.copy_warm_start_from(planner)
        other.reset_warm_start()
        assert other.last_choice is None
    finally:
        other.close()
    single = make_planner(CONFIG, behavior.spec)
    assert type(single) is MPCSolver
    settings = TopologySettings(n_guided=1, workers=1)
    # A factory (a partial of the class) is built once; a prototype is rebuilt.
    tmpc = make_planner(
        CONFIG, behavior.spec, planner=functools.partial(TopologyPlanner, settings=settings)
    )
    try:
        assert isinstance(tmpc, TopologyPlanner) and tmpc.workers == 1
        tmpc.copy_warm_start_from(single)
        again = make_planner(CONFIG, sd.spec, planner=tmpc)
        try:
            assert isinstance(again, TopologyPlanner) and again is not tmpc
            assert again.settings == settings
        finally:
            again.close()
    finally:
        assert isinstance(tmpc, TopologyPlanner)
        tmpc.close()
    with pytest.raises(ConfigError, match="planner"):
        make_planner(CONFIG, behavior.spec, planner="global")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("n_guided", -1),
        ("class_rows", 1.5),
        ("max_humans", 9),
        ("consistency_bonus", 1.0),
        ("workers", 0),
        ("guidance_margin", -0.1),
        ("switch_interval", 0.0),
    ],
)
def test_bad_options_raise_config_errors(behavior: Behavior, option: str, value: object) -> None:
    from heyrobot.mpc._topology import TopologyPlanner

    with pytest.raises(ConfigError, match=option):
        TopologySettings(**{option: value})  # type: ignore[arg-type]
    # The keyword shorthand replaces fields of the settings, with the same checks.
    with pytest.raises(ConfigError, match=option):
        TopologyPlanner(CONFIG, behavior.spec, **{option: value})  # type: ignore[arg-type]


def test_keyword_shorthand_and_unknown_options(behavior: Behavior) -> None:
    from heyrobot.mpc._topology import TopologyPlanner

    base = TopologySettings(n_guided=3, avoid_dead_ends=False)
    tmpc = TopologyPlanner(CONFIG, behavior.spec, settings=base, n_guided=1, workers=1)
    try:
        assert tmpc.settings == TopologySettings(n_guided=1, workers=1, avoid_dead_ends=False)
        assert tmpc.n_guided == 1 and tmpc.workers == 1
    finally:
        tmpc.close()
    with pytest.raises(ConfigError, match="n_guidd"):
        TopologyPlanner(CONFIG, behavior.spec, n_guidd=2)
    with pytest.raises(ConfigError, match="TopologySettings"):
        TopologyPlanner(CONFIG, behavior.spec, settings={"n_guided": 2})  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="avoid_dead_ends"):
        TopologySettings(avoid_dead_ends=1)  # type: ignore[arg-type]


def _abreast_group() -> MPCContext:
    t = DT * np.arange(N + 1)
    start = np.array([[8.0, y] for y in (-1.2, -0.6, 0.0, 0.6, 1.2)])
    humans = start[None] + np.array([-1.0, 0.0])[None, None] * t[:, None, None]
    return MPCContext(humans=humans, path=PATH)


def test_a_plan_into_a_squeeze_is_ranked_last_by_default(
    planner: TopologyPlanner, behavior: Behavior
) -> None:
    from heyrobot.mpc._topology import TopologyPlanner

    x = np.array([0.87, 0.0, 0.0, 1.53])
    context = _abreast_group()
    # Without avoid_dead_ends the cheapest plan wins, although it heads between the people.
    planner.reset_warm_start()
    planner.solve(x, context, behavior)
    choice = planner.last_choice
    assert choice is not None and choice.chosen == 0
    assert len(choice.candidates) == 3  # unguided, around on the left, around on the right
    cautious = TopologyPlanner(CONFIG, behavior.spec, n_guided=2)  # avoid_dead_ends=True
    try:
        cautious.solve(x, context, behavior)
        choice = cautious.last_choice
        assert choice is not None
        unguided = choice.candidates[0]
        assert unguided.label == "unguided (no way through)" and unguided.status == "optimal"
        assert choice.chosen > 0
        chosen = choice.candidates[choice.chosen]
        assert chosen.cost > unguided.cost  # more expensive within the horizon, yet chosen
        sides = {part[-1] for part in chosen.label.split(".")}
        assert len(sides) == 1  # around the whole group, on one side
    finally:
        cautious.close()


def test_threads_and_serial_solve_the_same_candidates(behavior: Behavior) -> None:
    from heyrobot.mpc._topology import TopologyPlanner

    context = _two_people()
    x = np.array([0.0, 0.0, 0.0, 1.5])
    costs = []
    for settings in (
        TopologySettings(n_guided=3, workers=1),
        TopologySettings(n_guided=3, workers=2),
        TopologySettings(n_guided=3, workers=2, overlap_guidance=True),
    ):
        tmpc = TopologyPlanner(CONFIG, behavior.spec, settings=settings)
        try:
            plan = tmpc.solve(x, context, behavior)
            choice = tmpc.last_choice
            assert choice is not None and plan.status == "optimal"
            costs.append([c.cost for c in choice.candidates])
        finally:
            tmpc.close()
    assert len(costs[0]) >= 3
    for other in costs[1:]:
        np.testing.assert_allclose(other, costs[0], rtol=1e-9)


def test_a_planner_handed_in_brings_its_settings_into_a_navigator() -> None:
    from heyrobot import Navigator, scenarios
    from heyrobot.errors import ConfigError
    from heyrobot.mpc import MPCConfig, TopologyPlanner, TopologySettings

    settings = TopologySettings(n_guided=2, workers=1)
    config = MPCConfig()
    prototype = TopologyPlanner(config, settings=settings)
    try:
        with Navigator(scenarios.make("corridor", seed=0, humans=2), planner=prototype) as nav:
            nav.step()
            driving = nav.planner  # built from the prototype, for the navigator's cost
            assert isinstance(driving, TopologyPlanner) and driving.settings == settings
            assert driving is not prototype and nav.mpc_config is config
        # The prototype is not closed with the navigator: it can serve another one.
        with Navigator(scenarios.make("corridor", seed=1, humans=2), planner=prototype) as nav:
            assert nav.step().status in ("optimal", "fallback")
    finally:
        prototype.close()
    with pytest.raises(ConfigError, match="differs"):
        Navigator(
            scenarios.make("corridor", seed=0),
            planner=TopologyPlanner(config, settings=settings),
            mpc=MPCConfig(horizon=10),
        )
