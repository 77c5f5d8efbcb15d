"""What the command line says about its outputs and about each request, as a user runs it:
``--version``, ``replay --plot``, an ``--episode`` name that is not an ``.npz``, where a
``--rerun-save`` recording went, a request that changed nothing, and a failed request
printed once (a loopback model server that answers HTTP 500)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from heyrobot.cli import main

DATA = Path(__file__).resolve().parents[1] / "viz" / "data"


def _cli(
    *args: str, cwd: Path, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    base = {k: v for k, v in os.environ.items() if not k.startswith("OPENAI_")}
    return subprocess.run(
        [sys.executable, "-m", "heyrobot.cli", *args],
        cwd=cwd,
        env={**base, **(env or {})},
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("heyrobot 0.") and "Python 3." in out


def test_replay_draws_a_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib", reason="plots need heyrobot[plot]")
    target = tmp_path / "replay.png"
    assert main(["replay", str(DATA / "episode_v1.npz"), "--plot", str(target)]) == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and target.stat().st_size > 10_000
    assert f"wrote {target}" in capsys.readouterr().out
    assert main(["replay", str(DATA / "episode_v1.npz"), "--plot", str(tmp_path / "x.txt")]) == 2
    assert "image format" in capsys.readouterr().err


def test_an_episode_name_that_is_not_an_npz_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--max-time", "1", "--episode", str(tmp_path / "run.txt")]) == 2
    err = capsys.readouterr().err
    assert "ends in .npz" in err and "run.episode.npz" in err
    assert not (tmp_path / "run.txt").exists()


def test_the_recording_says_where_it_went_and_a_no_op_request_says_so(tmp_path: Path) -> None:
    pytest.importorskip("rerun", reason="recordings need heyrobot[viz]")
    rrd = tmp_path / "run.rrd"
    result = _cli(
        "demo",
        "--max-time",
        "4",
        "--query",
        "make me a sandwich",
        "--at",
        "1",
        "--rerun-save",
        str(rrd),
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"wrote {rrd} (open with: rerun {rrd})" in result.stdout
    assert rrd.stat().st_size > 10_000
    assert "'make me a sandwich' changed nothing" in result.stdout
    assert "-> update" not in result.stdout


def test_a_failed_request_is_printed_once(tmp_path: Path, model_server) -> None:
    server = model_server("fail")
    result = _cli(
        "demo",
        "--llm",
        server.spec,
        "--llm-timeout",
        "6",
        "--query",
        "Drive carefully.",
        "--at",
        "0.5",
        "--max-time",
        "2",
        cwd=tmp_path,
        env={"OPENAI_API_KEY": "sk-loopback-test"},
    )
    assert result.returncode == 1  # a request was not applied
    both = result.stdout + result.stderr
    assert both.count("the model is down") == 1, both
    assert both.count("'Drive carefully.' failed") == 1
    assert "could not be applied" not in both and "was not applied" not in both
    assert "Traceback" not in both
