"""The task experiment: path deviation, end-of-run figures, the PNG figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.experiments import TASKS, TasksResult, TasksSetup, path_deviation, run_tasks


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


@pytest.fixture(scope="module")
def short_tasks() -> TasksResult:
    return run_tasks(TasksSetup(runs=1, first_seed=2, max_time=6.0,
                                options=(("humans", 4),)))


def test_both_tasks_take_their_routes(short_tasks: TasksResult) -> None:
    runs = {r.label: r for r in short_tasks.runs()}
    assert runs["path"].route == "update" and runs["human"].route == "new_cost"
    assert runs["path"].seed == runs["human"].seed == 2
    assert runs["path"].max_path_distance < runs["human"].max_path_distance
    assert "| Follow the closest human. | 2 | new_cost |" in short_tasks.table()


def test_files_and_figure(short_tasks: TasksResult, tmp_path: Path) -> None:
    written = short_tasks.write(tmp_path)
    assert [p.name for p in written] == ["tasks.md", "tasks.json", "tasks.png"]
    assert (tmp_path / "tasks.png").read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    data = json.loads((tmp_path / "tasks.json").read_text())
    assert [r["label"] for r in data["runs"]] == ["path", "human"]
    assert data["rows"][1]["query"] == "Follow the closest human."
