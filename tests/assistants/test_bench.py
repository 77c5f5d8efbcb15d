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
    assert "round trips" in capsys.readouterr().out
    payload = json.loads(out.read_text())
    expected_trips = {
        ("update", True): 1,
        ("new_cost", True): 2,
        ("perceive", True): 2,
        ("update", False): 2,
        ("new_cost", False): 3,
        ("perceive", False): 3,
    }
    for row in payload["routes"]:
        assert row["correct_route"] == row["queries"]
        assert row["round_trips_median"] == expected_trips[row["route"], row["speculative"]]


def test_benchmark_rejects_bad_options() -> None:
    with pytest.raises(ValueError):
        bench.run_benchmark(repeats=0)
