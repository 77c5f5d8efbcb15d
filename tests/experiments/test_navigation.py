"""The navigation experiment: jobs, rows with seeds, tables, files, relations, the paper's
setup (scenario, planner preset, protocol) as the default."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.experiments import (
    INSTRUCTIONS,
    PAPER_NAVIGATION_TABLE,
    EpisodeJob,
    EpisodeResult,
    NavigationResult,
    NavigationSetup,
    navigation_jobs,
    paper_mpc_config,
    paper_planner,
    run_navigation,
)
from heyrobot.experiments._fanout import paper_answer
from heyrobot.experiments._navigation import BASE_QUERY
from heyrobot.mpc import PlannerKind, TopologyPlanner, TopologySettings

SHORT = (("length", 14.0), ("path_length", 10.0), ("humans", 3))


def _incremental(**kwargs: object) -> NavigationSetup:
    """The former setup: the 4.5 m corridor, the default MPC, requests asked while driving."""
    return NavigationSetup(
        scenario="corridor",
        mpc=None,
        protocol="incremental",
        **kwargs,  # type: ignore[arg-type]
    )


@pytest.fixture(scope="module")
def sweep() -> NavigationResult:
    setup = _incremental(runs=2, labels=("a", "c"), options=SHORT, max_time=4.0)
    return run_navigation(setup)


def test_the_six_instructions_of_the_paper() -> None:
    assert [i.label for i in INSTRUCTIONS] == ["a", "b", "c", "d", "e", "f"]
    assert INSTRUCTIONS[0].query == BASE_QUERY == "Follow the reference path."
    assert INSTRUCTIONS[5].query == (
        "Follow the reference path. Try to keep a distance of at least 1.5m from pedestrians."
    )
    assert INSTRUCTIONS[0].title == "a) (Default)"
    assert set(PAPER_NAVIGATION_TABLE) == {"a", "b", "c", "d", "e", "f"}


def test_jobs_cover_every_row_and_seed() -> None:
    setup = NavigationSetup(runs=3, first_seed=7, labels=("b", "f"))
    jobs = navigation_jobs(setup)
    assert [(j.label, j.seed) for j in jobs] == [
        ("b", 7),
        ("b", 8),
        ("b", 9),
        ("f", 7),
        ("f", 8),
        ("f", 9),
    ]
    assert all(j.query_at == 0.0 and j.scenario == "paper_corridor" for j in jobs)
    assert all(j.protocol == "paper" and j.planner_name == "tmpc" for j in jobs)
    assert len(navigation_jobs(NavigationSetup())) == 60


def test_the_default_is_the_papers_setup() -> None:
    setup = NavigationSetup()
    assert setup.scenario == "paper_corridor" and setup.max_time == 30.0 and setup.runs == 10
    assert setup.protocol == "paper" and setup.templates == "full"
    mpc = setup.mpc
    assert mpc == paper_mpc_config() and mpc is not None and setup.planner_line.startswith("tmpc")
    assert (mpc.horizon, mpc.dt, mpc.robot_radius) == (30, 0.2, 0.325)
    lim = mpc.limits
    assert (lim.a_min, lim.a_max, lim.omega_max, lim.v_min, lim.v_max) == (-2, 2, 0.8, 0, 3)
    # people are kept 0.1 m beyond the metric's 0.3 m radius: r = 0.325 + 0.4
    assert mpc.robot_radius + 0.3 + mpc.safety_margin == pytest.approx(0.725)
    # the authors' clearance from people is fixed, not growing with the speed
    assert (mpc.human_deviation_speed, mpc.human_deviation_acceleration) == (0.0, 0.0)
    assert mpc.stop_clearance(3.0) == 0.0
    # the authors' T-MPC runs the cheapest feasible candidate
    planner = setup.planner
    assert isinstance(planner, PlannerKind) and planner.planner is TopologyPlanner
    settings = dict(planner.options)["settings"]
    assert isinstance(settings, TopologySettings) and settings.avoid_dead_ends is False
    assert planner == paper_planner()  # a value: equal after a trip to a worker process


def test_paper_templates_need_the_paper_protocol() -> None:
    with pytest.raises(ConfigError, match="templates='paper' needs protocol='paper'"):
        NavigationSetup(protocol="incremental", templates="paper")
    with pytest.raises(ConfigError, match="protocol"):
        NavigationSetup(protocol="later")  # type: ignore[arg-type]


def test_paper_protocol_generates_every_cost_from_scratch() -> None:
    """With the paper's protocol even the default request gets a new cost (capability is
    not asked); incrementally, the request only updates the default cost."""
    paper = run_navigation(NavigationSetup(runs=1, labels=("a", "f"), max_time=2.0))
    rows = {r["label"]: r for r in paper.rows()}
    assert rows["a"]["route"] == rows["f"]["route"] == "new_cost"
    assert rows["a"]["applied_at"] == 0.0 and rows["a"]["protocol"] == "paper"
    assert "safe_distance" in (paper.results[1].summary or "")
    assert rows["a"]["planner"] == "tmpc" and rows["a"]["horizon"] == 30
    assert rows["a"]["solve_ms_mean"] > 0.0
    incremental = run_navigation(
        NavigationSetup(runs=1, labels=("a",), max_time=2.0, protocol="incremental")
    )
    assert incremental.rows()[0]["route"] == "update"


def test_summaries_use_the_population_std(sweep: NavigationResult) -> None:
    speeds = [r.metrics["mean_speed"] for r in sweep.results if r.job.label == "a"]
    assert sweep.summaries()["a"].mean_speed.std == pytest.approx(float(np.std(speeds)))
    assert float(np.std(speeds)) != pytest.approx(float(np.std(speeds, ddof=1)))


def test_setup_validation() -> None:
    with pytest.raises(ConfigError, match="unknown instruction"):
        NavigationSetup(labels=("z",))
    with pytest.raises(ConfigError, match="runs"):
        NavigationSetup(runs=0)


def test_rows_carry_their_seeds_and_a_row_reruns_alone(sweep: NavigationResult) -> None:
    rows = sweep.rows()
    assert [(r["label"], r["seed"]) for r in rows] == [("a", 0), ("a", 1), ("c", 0), ("c", 1)]
    assert all(r["route"] == "update" and r["collisions"] == 0 for r in rows)
    again = run_navigation(
        _incremental(runs=1, first_seed=1, labels=("c",), options=SHORT, max_time=4.0)
    )
    assert again.results[0].same_as(sweep.results[3])


def test_tables_and_files(sweep: NavigationResult, tmp_path: Path) -> None:
    table = sweep.table()
    assert "| a) (Default) | 0.00 |" in table and "| c) Drive carefully. |" in table
    assert "/ 24.1 (0.7)" in sweep.comparison()
    written = sweep.write(tmp_path / "out")
    assert sorted(p.name for p in written) == [
        "navigation.csv",
        "navigation.json",
        "navigation.md",
        "navigation_runs.csv",
    ]
    runs = list(csv.DictReader(io.StringIO((tmp_path / "out/navigation_runs.csv").read_text())))
    assert [(r["label"], r["seed"]) for r in runs] == [
        ("a", "0"),
        ("a", "1"),
        ("c", "0"),
        ("c", "1"),
    ]
    summary = list(csv.DictReader(io.StringIO((tmp_path / "out/navigation.csv").read_text())))
    assert [r["label"] for r in summary] == ["a", "c"] and summary[0]["episodes"] == "2"
    data = json.loads((tmp_path / "out/navigation.json").read_text())
    assert data["setup"]["runs"] == 2 and len(data["runs"]) == 4
    assert data["summaries"]["c"]["instruction"] == "Drive carefully."


def test_drive_carefully_is_slower_even_on_a_short_run(sweep: NavigationResult) -> None:
    s = sweep.summaries()
    assert s["c"].mean_speed.mean < s["a"].mean_speed.mean


def _fake(label: str, seed: int, **metrics: float) -> EpisodeResult:
    base = {
        "collisions": 0,
        "success": True,
        "duration": 14.0,
        "path_length": 35.0,
        "min_distance": 0.2,
        "mean_speed": 2.5,
        "mean_abs_acceleration": 0.5,
        "mean_abs_angular_velocity": 0.2,
        "mean_abs_jerk": 0.1,
        "time_intimate": 0.0,
        "time_personal": 1.0,
    }
    base.update(metrics)
    return EpisodeResult(
        job=EpisodeJob(label=label, seed=seed),
        metrics=base,
        success=True,
        ticks=140,
        plan_status={"optimal": 140},
        route="update",
        applied_at=1.5,
        query_error=None,
        summary=None,
    )


def test_relations_on_a_known_table() -> None:
    results = (
        _fake("a", 0),
        _fake("a", 1, duration=15.0),
        _fake("b", 0, duration=13.0, mean_speed=2.6),
        _fake(
            "c",
            0,
            duration=24.0,
            mean_speed=1.4,
            mean_abs_acceleration=0.1,
            mean_abs_angular_velocity=0.05,
        ),
        _fake("f", 0, min_distance=1.2, collisions=1),
    )
    setup = NavigationSetup(runs=1, labels=("a", "b", "c", "f"))
    verdicts = {
        r.name.split(")")[0] if ")" in r.name else r.name: r.holds
        for r in NavigationResult(setup=setup, results=results, wall_s=0.0).relations()
    }
    assert verdicts == {
        "no collisions in any run": False,
        "b": True,
        "c": True,
        "f": True,
        "every run reaches the finish within the time limit": True,
        "rows a-e: mean duration and speed within 20% of the paper's": True,
    }
    slow_b = results[:2] + (_fake("b", 0, duration=16.0, mean_speed=2.6),)
    relations = NavigationResult(
        setup=NavigationSetup(runs=1, labels=("a", "b")), results=slow_b, wall_s=0.0
    ).relations()
    assert [r.holds for r in relations] == [True, False, True, True]
    assert "duration 16.0 vs 14.5 s" in relations[1].detail
    too_slow = results[:1] + (_fake("a", 1, duration=30.0),)
    relations = NavigationResult(
        setup=NavigationSetup(runs=1, labels=("a",)), results=too_slow, wall_s=0.0
    ).relations()
    assert not relations[-1].holds and "a duration 22.00 vs 14.1 (+56%)" in relations[-1].detail


def test_one_answer_per_launch_or_per_run() -> None:
    """The authors' launches share one answer between their runs; the paper's text has one
    per run. With the deterministic stub both give the same cost and the same runs."""
    setup = NavigationSetup(runs=2, labels=("f",), max_time=1.0)
    assert setup.answers == "launch"
    job = navigation_jobs(setup)[0]
    answer = paper_answer(job)
    assert answer.route == "new_cost" and answer.error is None
    assert "safe_distance" in answer.behavior.ratings
    launch = run_navigation(setup)
    per_run = run_navigation(NavigationSetup(runs=2, labels=("f",), max_time=1.0, answers="run"))
    assert [r.row()["answer"] for r in launch.results] == ["shared", "shared"]
    assert [r.row()["answer"] for r in per_run.results] == ["own", "own"]
    assert all(r.job.answer == answer for r in launch.results)
    assert [r.metrics for r in launch.results] == [r.metrics for r in per_run.results]
    assert "one answer per launch" in launch.markdown()
    with pytest.raises(ConfigError, match="answers"):
        NavigationSetup(answers="each")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="shared answer"):
        EpisodeJob(label="a", query=None, protocol="paper", answer=answer)


def test_cells_within_tolerance_of_the_paper() -> None:
    """max(20% of the paper's value, 2 x the paper's std) per cell."""
    results = (
        _fake("a", 0, duration=16.9, min_distance=0.31, mean_abs_acceleration=0.31),
        _fake("c", 0, duration=24.0, path_length=33.3, mean_speed=1.4, min_distance=0.15),
    )
    setup = NavigationSetup(runs=1, labels=("a", "c"))
    result = NavigationResult(setup=setup, results=results, wall_s=0.0)
    cells = {(c.label, c.column): c for c in result.cells()}
    assert len(cells) == 12
    # a duration: 16.9 vs 14.1 (0.8): tolerance max(2.82, 1.6) = 2.82, off by 2.8: within.
    assert cells["a", "duration"].tolerance == pytest.approx(2.82)
    assert cells["a", "duration"].within
    # a min distance: 0.31 vs 0.22 (0.04): max(0.044, 0.08) = 0.08: off.
    assert cells["a", "min_distance"].tolerance == pytest.approx(0.08)
    assert not cells["a", "min_distance"].within
    assert not cells["a", "mean_abs_acceleration"].within  # 0.31 vs 0.51 (+/- 0.18)
    off = sorted(k for k, c in cells.items() if not c.within)
    assert cells["a", "mean_abs_angular_velocity"].within  # 0.2 vs 0.18 (+/- 0.08)
    assert off == [
        ("a", "mean_abs_acceleration"),
        ("a", "min_distance"),
        ("c", "mean_abs_acceleration"),
        ("c", "mean_abs_angular_velocity"),
    ]
    text = result.cells_text()
    assert text.startswith("**8 of 12 cells within tolerance**")
    assert "a min_distance 0.31 vs 0.22 (+/- 0.08)" in text
    assert "**8 of 12 cells within tolerance**" in result.markdown()
    data = json.loads(result.to_json())
    assert sum(c["within"] for c in data["cells"]) == 8
