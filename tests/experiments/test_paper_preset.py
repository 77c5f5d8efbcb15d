"""The paper preset: the authors' planner settings, the faithful variant, and two runs of the
paper's navigation table in which the robot used to walk into people."""

from __future__ import annotations

from dataclasses import replace

import pytest

from heyrobot.experiments import NavigationSetup, paper_mpc_config, paper_planner
from heyrobot.experiments._fanout import paper_answer, run_episode
from heyrobot.experiments._navigation import navigation_jobs
from heyrobot.experiments._preset import (
    FAITHFUL_SETTINGS,
    PAPER_BRAKING,
    PAPER_GUIDED_ITERATIONS,
    PAPER_QP_MIN_STEP,
    PAPER_RTI_ITERATIONS,
    PAPER_SETTINGS,
)
from heyrobot.mpc import MPCConfig


def test_the_preset_runs_the_authors_planner_without_heyrobots_terminal_stop() -> None:
    mpc = paper_mpc_config()
    assert mpc.terminal_stop is False and mpc.fallback_nlp_solver is None
    assert (mpc.human_deviation_speed, mpc.human_deviation_acceleration) == (0.0, 0.0)
    # kept from heyrobot (measured in docs/reproducing.md)
    assert mpc.inflate_between_nodes and mpc.brake_turns and mpc.rti_iterations == 1
    assert mpc.brake_deceleration is None and mpc.max_wall_time == 0.5
    # a QP that cannot be solved stops early, for the time per tick (docs/mpc.md)
    assert mpc.qp_min_step == PAPER_QP_MIN_STEP == 1e-3 and mpc.qp_max_iter == 50
    settings = dict(paper_planner().options)["settings"]
    assert settings == PAPER_SETTINGS
    assert settings.consistency_bonus == 0.25 and settings.consistency_unguided is False
    assert settings.avoid_dead_ends is False and settings.n_guided == 4
    assert settings.guided_iterations == PAPER_GUIDED_ITERATIONS and settings.cold_starts == 2
    assert settings.class_constraints == "tangent" and settings.corridor_constraints


def test_the_faithful_variant_is_the_authors_code() -> None:
    mpc = paper_mpc_config(faithful=True)
    assert mpc.inflate_between_nodes is False and mpc.brake_turns is False
    assert mpc.brake_deceleration == PAPER_BRAKING == 3.0
    assert mpc.rti_iterations == PAPER_RTI_ITERATIONS == 10
    assert mpc.qp_min_step == MPCConfig().qp_min_step  # the authors' acados: hpipm's default
    assert replace(mpc, inflate_between_nodes=True, brake_turns=True) != paper_mpc_config()
    settings = dict(paper_planner(faithful=True).options)["settings"]
    assert settings == FAITHFUL_SETTINGS
    assert settings.class_constraints == "linearized" and settings.class_rows == 8
    assert settings.corridor_constraints is False
    assert paper_planner(faithful=True) != paper_planner()


@pytest.mark.slow
@pytest.mark.parametrize(("label", "seed"), [("b", 7), ("d", 2)])
def test_the_runs_that_walked_into_people_no_longer_do(label: str, seed: int) -> None:
    # Both braked into a person after every T-MPC candidate failed (9 and 18 brake ticks):
    # the guided candidates restarted from their guidance at every failed tick, so none was
    # feasible when the squeeze came.
    setup = NavigationSetup(runs=1, first_seed=seed, labels=(label,))
    (job,) = navigation_jobs(setup)
    result = run_episode(replace(job, answer=paper_answer(job), trajectory=False))
    assert result.success
    assert result.metrics["at_fault_contacts"] == 0
    # A contact left is someone walking into the robot while it stands: the preset, like the
    # authors' planner, does not step out of people's way (d seed 2 has one since the preset
    # gives up on hopeless guided candidates, docs/mpc.md; the paper table counts it).
    metrics = result.metrics
    assert metrics["collisions"] == metrics["passive_contacts"]
