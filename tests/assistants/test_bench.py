"""The assistants benchmark runs, takes the expected routes and counts round trips."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from heyrobot.cli._bench import assistants as bench


def test_benchmark_routes_and_round_trips(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    out = tmp_path / "assistants.json"
    assert bench.run(parser.parse_args(["--repeats", "1", "--json", str(out)])) == 0
    printed = capsys.readouterr()
    assert "round trips" in printed.out
    # progress while it runs: one line per mode and route
    assert printed.err.count(" queries, median ") == 6
    payload = json.loads(out.read_text())
    assert payload["coverage"]["total"] >= 30
    assert payload["coverage"]["covered"] == payload["coverage"]["total"]
    expected_trips = {
        ("update", True): 1,
        ("new_cost", True): 1,
        ("perceive", True): 1,
        ("update", False): 2,
        ("new_cost", False): 3,
        ("perceive", False): 3,
    }
    for row in payload["routes"]:
        assert row["correct_route"] == row["queries"]
        assert row["round_trips_median"] == expected_trips[row["route"], row["speculative"]]
        assert row["over_one_trip"] == (0 if row["speculative"] else row["queries"])
        assert row["llm_calls_mean"] >= 2 and row["prompt_tokens_mean"] > 0
        assert row["tokens_estimated"]  # the offline model reports no token counts


def test_benchmark_rejects_bad_options() -> None:
    with pytest.raises(ValueError):
        bench.run_benchmark(repeats=0)
