"""The ``reproduce`` subcommands, through their own parser."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from heyrobot.cli._reproduce import register


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="heyrobot")
    register(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


def test_navigation_one_row_writes_every_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = parse(
        [
            "reproduce",
            "navigation",
            "--only",
            "b",
            "--seed",
            "4",
            "--max-time",
            "3",
            "--out",
            str(tmp_path),
        ]
    )
    assert args.run(args) == 0
    out, err = capsys.readouterr()
    assert "| b) Drive quickly. |" in out and "## Ours / paper" in out
    assert "Planner tmpc (N=30, dt=0.2 s), protocol paper, one answer per launch" in out
    assert "of 6 cells within tolerance**" in out
    assert "navigation runs: 1/1" in err
    data = json.loads((tmp_path / "navigation.json").read_text())
    rows = data["runs"]
    assert [(r["label"], r["seed"], r["scenario"]) for r in rows] == [("b", 4, "paper_corridor")]
    assert data["setup"]["mpc"]["horizon"] == 30 and data["setup"]["protocol"] == "paper"
    assert set(data["summaries"]["b"]) >= {
        "collision_rate",
        "success_rate",
        "min_distance",
        "mean_speed",
        "duration",
    }
    assert (tmp_path / "navigation_bars.png").read_bytes()[:4] == b"\x89PNG"


def test_navigation_variants_from_the_command_line() -> None:
    args = parse(
        [
            "reproduce",
            "navigation",
            "--scenario",
            "corridor",
            "--planner",
            "single",
            "--protocol",
            "incremental",
            "--answers",
            "run",
        ]
    )
    assert (args.scenario, args.planner, args.protocol, args.templates, args.answers) == (
        "corridor",
        "single",
        "incremental",
        "full",
        "run",
    )
    defaults = parse(["reproduce", "navigation"])
    assert (
        defaults.scenario,
        defaults.planner,
        defaults.protocol,
        defaults.runs,
        defaults.max_time,
        defaults.answers,
    ) == ("paper_corridor", "tmpc", "paper", 10, 30.0, "launch")


def test_assistants_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "a.json"
    args = parse(
        [
            "reproduce",
            "assistants",
            "--trials",
            "1",
            "--only",
            "W1",
            "--only",
            "G5",
            "--templates",
            "paper",
            "--json",
            str(target),
        ]
    )
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "| W1 | Be faster. |" in out and "templates paper" in out
    data = json.loads(target.read_text())
    assert data["templates"] == "paper"
    assert [c["code"] for c in data["cases"]] == ["G5", "W1"]
    assert (tmp_path / "assistants_bars.png").read_bytes()[:4] == b"\x89PNG"


def test_workers_and_scheduler_are_exclusive(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        parse(["reproduce", "navigation", "--workers", "2", "--scheduler", "tcp://x:1"])
    assert "not allowed with" in capsys.readouterr().err


def test_tasks_one_seed_writes_the_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = parse(
        [
            "reproduce",
            "tasks",
            "--seed",
            "1",
            "--max-time",
            "3",
            "--variant",
            "paper",
            "--out",
            str(tmp_path),
        ]
    )
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "| paper | Follow the reference path. | 1 | new_cost |" in out
    assert (tmp_path / "tasks.png").read_bytes()[:4] == b"\x89PNG"
