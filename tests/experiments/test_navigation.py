"""The navigation experiment: jobs, rows with seeds, tables, files, relations."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from heyrobot.errors import ConfigError
from heyrobot.experiments import (
    BASE_QUERY,
    INSTRUCTIONS,
    PAPER_NAVIGATION_TABLE,
    EpisodeJob,
    EpisodeResult,
    NavigationResult,
    NavigationSetup,
    navigation_jobs,
    run_navigation,
)

SHORT = (("length", 14.0), ("path_length", 10.0), ("humans", 3))


@pytest.fixture(scope="module")
def sweep() -> NavigationResult:
    setup = NavigationSetup(runs=2, labels=("a", "c"), options=SHORT, max_time=4.0)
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
        ("b", 7), ("b", 8), ("b", 9), ("f", 7), ("f", 8), ("f", 9)]
    assert all(j.query_at == 0.0 and j.scenario == "corridor" for j in jobs)
    assert len(navigation_jobs(NavigationSetup())) == 60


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
        NavigationSetup(runs=1, first_seed=1, labels=("c",), options=SHORT, max_time=4.0))
    assert again.results[0].same_as(sweep.results[3])


def test_tables_and_files(sweep: NavigationResult, tmp_path: Path) -> None:
    table = sweep.table()
    assert "| a) (Default) | 0.00 |" in table and "| c) Drive carefully. |" in table
    assert "/ 24.1 (0.7)" in sweep.comparison()
    written = sweep.write(tmp_path / "out")
    assert sorted(p.name for p in written) == [
        "navigation.csv", "navigation.json", "navigation.md", "navigation_runs.csv"]
    runs = list(csv.DictReader(io.StringIO((tmp_path / "out/navigation_runs.csv").read_text())))
    assert [(r["label"], r["seed"]) for r in runs] == [("a", "0"), ("a", "1"), ("c", "0"),
                                                        ("c", "1")]
    summary = list(csv.DictReader(io.StringIO((tmp_path / "out/navigation.csv").read_text())))
    assert [r["label"] for r in summary] == ["a", "c"] and summary[0]["episodes"] == "2"
    data = json.loads((tmp_path / "out/navigation.json").read_text())
    assert data["setup"]["runs"] == 2 and len(data["runs"]) == 4
    assert data["summaries"]["c"]["instruction"] == "Drive carefully."


def test_drive_carefully_is_slower_even_on_a_short_run(sweep: NavigationResult) -> None:
    s = sweep.summaries()
    assert s["c"].mean_speed.mean < s["a"].mean_speed.mean


def _fake(label: str, seed: int, **metrics: float) -> EpisodeResult:
    base = {"collisions": 0, "success": True, "duration": 14.0, "path_length": 35.0,
            "min_distance": 0.2, "mean_speed": 2.5, "mean_abs_acceleration": 0.5,
            "mean_abs_angular_velocity": 0.2, "mean_abs_jerk": 0.1, "time_intimate": 0.0,
            "time_personal": 1.0}
    base.update(metrics)
    return EpisodeResult(job=EpisodeJob(label=label, seed=seed), metrics=base, success=True,
                         ticks=140, plan_status={"optimal": 140}, route="update",
                         applied_at=1.5, query_error=None, summary=None)


def test_relations_on_a_known_table() -> None:
    results = (
        _fake("a", 0), _fake("a", 1, duration=15.0),
        _fake("b", 0, duration=13.0, mean_speed=2.6),
        _fake("c", 0, duration=24.0, mean_speed=1.4, mean_abs_acceleration=0.1,
              mean_abs_angular_velocity=0.05),
        _fake("f", 0, min_distance=1.2, collisions=1),
    )
    setup = NavigationSetup(runs=1, labels=("a", "b", "c", "f"))
    verdicts = {r.name.split(")")[0] if ")" in r.name else r.name: r.holds
                for r in NavigationResult(setup=setup, results=results, wall_s=0.0).relations()}
    assert verdicts == {"no collisions in any run": False, "b": True, "c": True, "f": True}
    slow_b = results[:2] + (_fake("b", 0, duration=16.0, mean_speed=2.6),)
    relations = NavigationResult(setup=NavigationSetup(runs=1, labels=("a", "b")),
                                 results=slow_b, wall_s=0.0).relations()
    assert [r.holds for r in relations] == [True, False]
    assert "duration 16.0 vs 14.5 s" in relations[1].detail
