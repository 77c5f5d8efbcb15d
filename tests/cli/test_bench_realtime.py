"""``heyrobot bench realtime`` runs the paper's planner and reports its time per tick."""

from __future__ import annotations

import argparse
import json

import pytest

from heyrobot.cli._bench import realtime


def test_bench_realtime_reports_percentiles_and_slow_ticks() -> None:
    result = realtime.measure(scenarios=("headon",), seeds=(0,), max_time=3.0, slow=2)
    rows = {row["scenario"]: row for row in result["rows"]}
    assert set(rows) == {"headon", "all"}
    row = rows["headon"]
    assert row["ticks"] == 30 and row["episodes"] == 1
    for key in ("solve", "tick"):
        stats = row[key]
        assert 0.0 < stats["median"] <= stats["p95"] <= stats["p99"] <= stats["max"]
        assert stats["over"] >= 0
    assert row["solve"]["max"] <= row["tick"]["max"]
    slowest = result["slowest"]
    assert len(slowest) == 2 and slowest[0]["solve_ms"] >= slowest[1]["solve_ms"]
    detail = slowest[0]["detail"]
    assert detail is not None and "solve" in detail["phases_ms"]
    assert detail["candidates"][0]["label"].startswith("unguided")
    text = realtime.format_report(result)
    assert "| headon | 30 |" in text and "slowest ticks:" in text
    json.dumps(result)  # JSON-ready


def test_bench_realtime_options_and_a_deadline() -> None:
    parser = argparse.ArgumentParser()
    realtime.add_arguments(parser)
    args = parser.parse_args(["--scenario", "crossing", "--seeds", "1", "--deadline", "0.03"])
    assert (args.scenario, args.seeds, args.deadline, args.planner) == (
        ["crossing"],
        1,
        0.03,
        "tmpc",
    )
    for bad in (["--deadline", "0"], ["--scenario", "moon"], ["--seeds", "0"]):
        with pytest.raises(SystemExit):
            parser.parse_args(bad)
    result = realtime.measure(scenarios=("crossing",), seeds=(0,), deadline=0.03, max_time=2.0)
    assert result["deadline_s"] == 0.03
    assert "deadline 0.03 s" in realtime.format_report(result)
