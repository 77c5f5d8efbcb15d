"""The ``heyrobot`` command: demo and cost run offline and exit 0; bad input exits 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from heyrobot.cli import build_parser, main


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENAI_")}
    return subprocess.run(
        [sys.executable, "-m", "heyrobot.cli", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )


def test_demo_runs_offline_and_prints_summaries_and_metrics(tmp_path: Path) -> None:
    out = tmp_path / "episode.json"
    result = _cli(
        "demo", "--query", "Drive carefully.", "--at", "1", "--max-time", "8",
        "--json", str(out), cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "'Drive carefully.' -> update" in result.stdout
    assert "v_ref 2.5 ->" in result.stdout
    assert "| Col. rate |" in result.stdout
    episode = json.loads(out.read_text())
    assert len(episode["ticks"]) == 80
    assert episode["queries"][0]["status"] == "applied"


def test_cost_prints_the_compiled_cost(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["cost", "--task", "sd"]) == 0
    text = capsys.readouterr().out
    assert "safe_distance" in text and "d_safe" in text and "compiled and validated" in text


def test_cost_from_a_hostile_spec_file_is_rejected(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = {
        "terms": [
            {"name": "evil", "template": None, "expr": "__import__('os')", "description": "x"}
        ],
        "params": [],
    }
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    assert main(["cost", "--spec", str(path)]) == 2
    assert "not allowed" in capsys.readouterr().err


def test_unknown_scenario_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--scenario", "moon", "--max-time", "1"]) == 2
    err = capsys.readouterr().err
    assert "moon" in err and "corridor" in err


def test_every_subcommand_has_help() -> None:
    parser = build_parser()
    text = parser.format_help()
    for name in ("demo", "chat", "cost", "bench"):
        assert name in text
