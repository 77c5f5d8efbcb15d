"""The task experiment: path deviation, end-of-run figures, the PNG figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.experiments import TASK_VARIANTS, TASKS, TasksResult, TasksSetup, run_tasks, task_jobs
from heyrobot.experiments._tasks import path_deviation


def test_path_deviation_known_answers() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]])
    points = np.array([[5.0, 2.0], [12.0, 3.0], [-3.0, 4.0], [10.0, 0.0]])
    assert path_deviation(points, path) == pytest.approx([2.0, 2.0, 5.0, 0.0])
    with pytest.raises(ConfigError):
        path_deviation(points, path[:1])


def test_setup_validation() -> None:
    assert [t.label for t in TASKS] == ["path", "human"]
    with pytest.raises(ConfigError, match="unknown task"):
        TasksSetup(labels=("dance",))
    with pytest.raises(ConfigError, match="unknown variant"):
        TasksSetup(variants=("empty",))


def test_the_default_is_the_papers_follow_scenario_and_its_crowded_variant() -> None:
    setup = TasksSetup()
    assert setup.scenario == "paper_follow" and setup.max_time == 20.0
    assert setup.variants == ("paper", "crowded") and setup.protocol == "paper"
    jobs = task_jobs(setup)
    assert len(jobs) == 2 * 2 * setup.runs
    assert {j.label for j in jobs} == {"path", "human", "path@crowded", "human@crowded"}
    crowded = [j for j in jobs if j.label.endswith("@crowded")]
    assert all(dict(j.options) == dict(TASK_VARIANTS["crowded"]) for j in crowded)


@pytest.fixture(scope="module")
def short_tasks() -> TasksResult:
    return run_tasks(TasksSetup(runs=1, first_seed=2, max_time=4.0))


def test_both_tasks_take_their_routes(short_tasks: TasksResult) -> None:
    runs = {(r.label, r.variant): r for r in short_tasks.runs()}
    assert len(runs) == 4
    assert {r.route for r in runs.values()} == {"new_cost"}  # the paper's protocol
    assert runs["path", "paper"].seed == runs["human", "crowded"].seed == 2
    assert runs["path", "paper"].max_path_distance < runs["human", "paper"].max_path_distance
    assert "| paper | Follow the closest human. | 2 | new_cost |" in short_tasks.table()
    assert "| crowded | Follow the reference path. | 2 | new_cost |" in short_tasks.table()


def test_files_and_figures(short_tasks: TasksResult, tmp_path: Path) -> None:
    written = short_tasks.write(tmp_path)
    assert [p.name for p in written] == ["tasks.md", "tasks.json", "tasks.png", "tasks_crowded.png"]
    for name in ("tasks.png", "tasks_crowded.png"):
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    data = json.loads((tmp_path / "tasks.json").read_text())
    assert [(r["label"], r["variant"]) for r in data["runs"]] == [
        ("path", "paper"),
        ("human", "paper"),
        ("path", "crowded"),
        ("human", "crowded"),
    ]
    assert data["rows"][1]["query"] == "Follow the closest human."
