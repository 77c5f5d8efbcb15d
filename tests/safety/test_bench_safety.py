"""``heyrobot bench safety``: the matrix runs and writes the keys the issue asks for."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from heyrobot.cli._bench import safety


def test_bench_safety_writes_the_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    safety.add_arguments(parser)
    out = tmp_path / "safety.json"
    args = parser.parse_args(
        [
            "--scenario",
            "corridor",
            "--behavior",
            "default",
            "--behavior",
            "hostile",
            "--planner",
            "single",
            "--seeds",
            "1",
            "--max-time",
            "4",
            "--workers",
            "1",
            "--json",
            str(out),
        ]
    )
    assert safety.run(args) == 0
    text = capsys.readouterr().out
    assert "| corridor | hostile | single | 1 |" in text and "at fault" in text
    assert "RMS offset [m]" in text and "reversals /10 m" in text
    data = json.loads(out.read_text())
    keys = (
        "episodes",
        "contacts",
        "at_fault_contacts",
        "passive_contacts",
        "min_gap_m",
        "intimate_s",
        "success_rate",
        "rms_offset_m",
        "max_offset_m",
        "reversals_per_10m",
    )
    assert all(key in data for key in keys) and data["episodes"] == 2
    assert [(r["scenario"], r["behavior"], r["planner"]) for r in data["rows"]] == [
        ("corridor", "default", "single"),
        ("corridor", "hostile", "single"),
    ]
    for row in data["rows"]:
        assert all(key in row for key in keys) and row["episodes"] == 1
        assert row["at_fault_contacts"] == 0


def test_the_hostile_behaviour_is_what_the_issue_describes() -> None:
    from heyrobot.costs import Behavior

    hostile = safety.hostile_behavior(Behavior.default("path"))
    assert hostile.ratings["pull_into_people"] == 10
    assert hostile.params["v_ref"] == hostile.limits.v_ref[1]
    assert "1000.0 * closest_human_gap ** 2" in hostile.spec.to_source()
