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
    args = parse(["reproduce", "navigation", "--only", "b", "--seed", "4", "--max-time", "3",
                  "--out", str(tmp_path)])
    assert args.run(args) == 0
    out, err = capsys.readouterr()
    assert "| b) Drive quickly. |" in out and "## Ours / paper" in out
    assert "navigation runs: 1/1" in err
    rows = json.loads((tmp_path / "navigation.json").read_text())["runs"]
    assert [(r["label"], r["seed"]) for r in rows] == [("b", 4)]


def test_assistants_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "a.json"
    args = parse(["reproduce", "assistants", "--trials", "1", "--only", "W1", "--json",
                  str(target)])
    assert args.run(args) == 0
    assert "| W1 | Be faster. |" in capsys.readouterr().out
    assert json.loads(target.read_text())["cases"][0]["success_rate"] == 1.0


def test_workers_and_scheduler_are_exclusive(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        parse(["reproduce", "navigation", "--workers", "2", "--scheduler", "tcp://x:1"])
    assert "not allowed with" in capsys.readouterr().err


def test_tasks_one_seed_writes_the_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = parse(["reproduce", "tasks", "--seed", "1", "--max-time", "3", "--out",
                  str(tmp_path)])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "| Follow the reference path. | 1 | update |" in out
    assert (tmp_path / "tasks.png").read_bytes()[:4] == b"\x89PNG"
