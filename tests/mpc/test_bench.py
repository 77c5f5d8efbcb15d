"""The corridor benchmark runs, reports its figures and writes them as JSON."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from heyrobot.cli._bench import mpc as bench


def test_scenario_is_deterministic_and_mixes_head_on_and_crossing() -> None:
    a = bench.CorridorScenario.make(4)
    b = bench.CorridorScenario.make(4)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.velocities[0, 0] < 0.0 and a.velocities[0, 1] == 0.0  # head-on
    assert a.velocities[1, 0] == 0.0 and a.velocities[1, 1] != 0.0  # crossing
    np.testing.assert_allclose(a.at(2.0), a.positions + 2.0 * a.velocities)
    assert a.at(np.array([0.0, 1.0])).shape == (2, 4, 2)


def test_run_writes_the_figures(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    out = tmp_path / "mpc.json"
    args = parser.parse_args(
        ["--horizon", "10", "--humans", "2", "--steps", "12", "--json", str(out)]
    )
    assert bench.run(args) == 0
    data = json.loads(out.read_text())
    for key in (
        "build_ms",
        "step_ms_median",
        "step_ms_p95",
        "step_ms_max",
        "failures",
        "collisions",
        "min_distance",
        "progress_m",
    ):
        assert key in data
    assert data["steps"] == 12 and data["collisions"] == 0 and data["failures"] == 0
    assert 0.0 < data["step_ms_median"] <= data["step_ms_max"]
    assert data["progress_m"] > 1.0
    report = capsys.readouterr().out
    assert "step median" in report and "collisions" in report


def test_fatrop_as_primary_solver() -> None:
    result = bench.run_benchmark(horizon=10, humans=2, steps=8, solver="fatrop")
    assert result.solver == "fatrop" and result.failures == 0 and result.collisions == 0
