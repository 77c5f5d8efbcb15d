"""``heyrobot bench episode`` saves and loads a synthetic episode and prints the figures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from heyrobot.cli import main
from heyrobot.cli._bench import episode as bench


def test_the_episode_benchmark_prints_and_writes_its_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    out = tmp_path / "episode.json"
    assert (
        bench.run(parser.parse_args(["--ticks", "300", "--repeat", "2", "--json", str(out)])) == 0
    )
    text = capsys.readouterr().out
    assert "episode file, 300 ticks" in text and "load median" in text
    figures = json.loads(out.read_text())
    assert figures["ticks"] == 300
    assert 0.0 < figures["load_s_median"] <= figures["load_s_max"]
    # The peak memory of a load is of the order of what the arrays weigh.
    assert 0 < figures["load_peak_bytes"] < 4 * figures["declared_bytes"] + (4 << 20)


@pytest.mark.parametrize("argv", [["--ticks", "0"], ["--ticks", "1000001"], ["--repeat", "0"]])
def test_the_episode_benchmark_refuses_bad_options(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "episode", *argv]) == 2
    assert "error" in capsys.readouterr().err
