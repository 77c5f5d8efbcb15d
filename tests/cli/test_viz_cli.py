"""``demo --rerun-save/--episode``, ``replay --gif`` and ``bench viz`` on the command line."""

from __future__ import annotations

from pathlib import Path

import pytest

from heyrobot.cli import main


def test_demo_records_and_saves_then_replay_animates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from PIL import Image

    rrd, episode, gif = tmp_path / "run.rrd", tmp_path / "run.npz", tmp_path / "run.gif"
    status = main(["demo", "--max-time", "6", "--rerun-save", str(rrd), "--episode", str(episode)])
    assert status == 0
    assert rrd.stat().st_size > 10_000 and episode.exists()
    assert main(["replay", str(episode), "--gif", str(gif), "--max-frames", "12"]) == 0
    with Image.open(gif) as image:
        # Pillow merges identical consecutive frames (the robot at rest at the end).
        assert image.n_frames >= 2 and image.size[0] == 800
    out = capsys.readouterr().out
    assert f"wrote {gif}" in out and "episode saved to" in out


def test_replay_without_an_output_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    episode = tmp_path / "run.npz"
    episode.write_bytes(b"")  # an existing regular file: the missing output is what is wrong
    assert main(["replay", str(episode)]) == 2
    assert "say where to replay" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.npz"), "--gif", str(tmp_path / "a.gif")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_a_bad_recording_path_is_refused_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--rerun-save", str(tmp_path / "no" / "x.rrd")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_query_that_could_not_be_applied_makes_the_demo_exit_1(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Asked at 2.5 s, ready after the round trips: not yet in effect when the run ends at 3 s.
    status = main(["demo", "--query", "Drive carefully.", "--at", "2.5", "--max-time", "3"])
    assert status == 1
    assert "'Drive carefully.' was not applied" in capsys.readouterr().err
