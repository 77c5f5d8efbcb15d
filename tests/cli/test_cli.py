"""The ``heyrobot`` command: demo and cost run offline and exit 0; bad input exits 2."""

from __future__ import annotations

import contextlib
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
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_demo_runs_offline_and_prints_summaries_and_metrics(tmp_path: Path) -> None:
    out = tmp_path / "episode.json"
    result = _cli(
        "demo",
        "--query",
        "Drive carefully.",
        "--at",
        "1",
        "--max-time",
        "8",
        "--json",
        str(out),
        cwd=tmp_path,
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


def test_chat_takes_requests_while_the_simulation_runs(tmp_path: Path) -> None:
    import queue
    import threading
    import time

    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENAI_")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "heyrobot.cli", "chat", "--seed", "2"],
        cwd=tmp_path,
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    assert proc.stdin is not None and proc.stdout is not None
    lines: queue.Queue[str] = queue.Queue()
    stdout = proc.stdout

    def pump() -> None:
        for line in iter(stdout.readline, ""):
            lines.put(line)
        stdout.close()  # at the end of the output: this thread owns the stream

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    seen: list[str] = []

    def wait_for(text: str, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in seen):
                return
            try:
                seen.append(lines.get(timeout=0.5))
            except queue.Empty:
                continue
        raise AssertionError(f"{text!r} not printed; got {seen[-10:]}")

    try:
        wait_for("heyrobot chat")
        proc.stdin.write("Drive carefully.\n")
        proc.stdin.flush()
        wait_for("'Drive carefully.' -> update")
        time.sleep(0.5)
        proc.stdin.write("status\n")
        proc.stdin.flush()
        wait_for("(behaviour v1)")
        for command, shows in (
            ("help", "never sent to the model"),
            ("cost", "behaviour v1:"),
            ("history", "applied (v1)     'Drive carefully.' -> update"),
        ):
            proc.stdin.write(command + "\n")
            proc.stdin.flush()
            wait_for(shows)
        proc.stdin.write("quit\n")
        proc.stdin.flush()
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        with contextlib.suppress(OSError):
            proc.stdin.close()
        assert proc.stderr is not None
        proc.stderr.close()
    assert any("v_ref 2.5 ->" in line for line in seen)
