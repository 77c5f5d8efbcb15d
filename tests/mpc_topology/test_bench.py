"""``heyrobot bench tmpc`` runs and reports its figures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from heyrobot.cli._bench import tmpc


def test_bench_tmpc_writes_the_table_and_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = argparse.ArgumentParser()
    tmpc.add_arguments(parser)
    out = tmp_path / "tmpc.json"
    args = parser.parse_args(
        [
            "--scenario",
            "headon_fast",
            "--seeds",
            "1",
            "--guided",
            "2",
            "--no-serial",
            "--max-time",
            "20",
            "--json",
            str(out),
        ]
    )
    assert tmpc.run(args) == 0
    text = capsys.readouterr().out
    assert "| headon_fast | single |" in text and "| headon_fast | tmpc G=2 |" in text
    data = json.loads(out.read_text())
    rows = {row["planner"]: row for row in data["rows"]}
    assert set(rows) == {"single", "tmpc G=2"}
    for row in rows.values():
        assert row["episodes"] == 1
        assert row["success_rate"] == 1.0
        # The group does not make way: the single MPC may stop and be walked into, but the
        # robot never causes a contact.
        assert row["at_fault_contacts"] == 0
        assert (row["collisions"] > 0) == (row["passive_contacts"] > 0)
        assert 0.0 < row["step_ms_median"] <= row["step_ms_p95"]
    assert rows["tmpc G=2"]["collisions"] == 0
    assert "at fault" in text and "passive" in text
    assert data["thread_speedup"]["serial_ms"] > 0.0
    assert data["step_ratio_median"] > 0.0


def test_unknown_scenario_is_a_config_error() -> None:
    from heyrobot.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown scenario"):
        tmpc.run_benchmark(scenarios=["moon"])
