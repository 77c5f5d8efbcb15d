"""Costs driven by hand from the command line (``demo --spec``, ``chat --spec``), and the
names ``heyrobot cost --help`` lists are exactly those the command accepts."""

from __future__ import annotations

import contextlib
import json
import os
import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import heyrobot
from heyrobot.cli import main
from heyrobot.cli._cost import FUNCTIONS as HELP_FUNCTIONS
from heyrobot.cli._cost import REFERENCE_COSTS, TEMPLATES
from heyrobot.costs import FUNCTIONS, TEMPLATE_NAMES, reference_specs

SLOW_SPEC = {
    "terms": [
        {"name": "contour", "template": "contour", "expr": None, "description": "Stay on it."},
        {"name": "lag", "template": "lag", "expr": None, "description": "Make progress."},
        {
            "name": "keep_away",
            "template": None,
            "expr": "if_else(closest_human_gap < d_keep, (d_keep - closest_human_gap)**2, 0)",
            "description": "Keep d_keep of free space from people.",
        },
    ],
    "params": [
        {"name": "v_ref", "value": 0.9, "min": 0, "max": 3, "unit": "m/s", "description": "v"},
        {"name": "d_keep", "value": 1.2, "min": 0, "max": 3, "unit": "m", "description": "d"},
    ],
}


def _term(expr: str) -> dict[str, object]:
    return {
        "terms": [{"name": "t", "template": None, "expr": expr, "description": "t"}],
        "params": [],
    }


def _write(folder: Path, name: str, content: object) -> Path:
    path = folder / name
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def test_demo_drives_with_a_spec_file_from_the_given_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _write(tmp_path, "slow.json", SLOW_SPEC)
    out = tmp_path / "episode.json"
    status = main(["demo", "--spec", str(spec), "--at", "1", "--max-time", "3", "--json", str(out)])
    stdout = capsys.readouterr().out
    assert status == 0
    assert f"'set by hand: {spec}' -> manual (0 round trip(s), asked at t=1.0 s)" in stdout
    assert "keep away weight 1 (new)" in stdout and "v_ref 2.5 -> 0.9" in stdout
    episode = json.loads(out.read_text())
    (query,) = episode["queries"]
    assert query["route"] == "manual" and query["status"] == "applied"
    assert query["issued_at"] == pytest.approx(1.0)
    assert query["applied_at"] == pytest.approx(1.1)  # the new structure's 0.1 s build
    versions = {tick["time"]: tick["behavior_version"] for tick in episode["ticks"]}
    assert {v for t, v in versions.items() if t < 1.05} == {0}
    assert {v for t, v in versions.items() if t > 1.15} == {1}


def test_demo_spec_defaults_to_the_start_and_orders_at_with_the_queries(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _write(tmp_path, "slow.json", SLOW_SPEC)
    out = tmp_path / "episode.json"
    status = main(
        [
            "demo",
            "--query",
            "Drive at 1 m/s.",
            "--at",
            "0.5",
            "--spec",
            str(spec),
            "--max-time",
            "2.5",
            "--json",
            str(out),
        ]
    )
    capsys.readouterr()
    assert status == 0
    queries = json.loads(out.read_text())["queries"]
    # The spec (no --at of its own) is set at the start, before the query asked at 0.5 s.
    assert [(q["route"], q["issued_at"]) for q in queries] == [("manual", 0.0), ("update", 0.5)]
    assert [q["version"] for q in queries] == [1, 2]
    assert "changed nothing" not in json.dumps(queries).lower()


@pytest.mark.parametrize(
    ("content", "says"),
    [
        (_term("speed * v**2"), "unknown name 'speed'"),
        (_term("sqrt(x)"), "not finite"),  # only refused over this scene's workspace
        ("{not json", "not valid JSON"),
        ({"terms": []}, "is not a CostSpec"),
        (" " * (1 << 20) + "{}", "more than the 1048576 accepted"),
    ],
)
def test_demo_refuses_a_bad_spec_file_in_one_line_with_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: object, says: str
) -> None:
    spec = _write(tmp_path, "bad.json", content)
    assert main(["demo", "--spec", str(spec), "--max-time", "1"]) == 2
    captured = capsys.readouterr()
    errors = [line for line in captured.err.splitlines() if "error:" in line]
    assert len(errors) == 1 and says in errors[0], captured.err[-2000:]
    assert "Traceback" not in captured.err and "heyrobot demo" not in captured.out


def test_demo_spec_argument_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = _write(tmp_path, "slow.json", SLOW_SPEC)
    assert main(["demo", "--spec", str(tmp_path / "missing.json")]) == 2
    assert "No such file" in capsys.readouterr().err
    assert main(["demo", "--spec", str(spec), "--at", "1", "--at", "2"]) == 2
    assert "2 --at for 1 request" in capsys.readouterr().err
    assert main(["demo", "--spec", str(spec), "--at", "5", "--max-time", "3"]) == 2
    assert "never be asked" in capsys.readouterr().err


def _lines(proc: subprocess.Popen[str]) -> queue.Queue[str]:
    lines: queue.Queue[str] = queue.Queue()
    assert proc.stdout is not None
    stdout = proc.stdout

    def pump() -> None:
        for line in iter(stdout.readline, ""):
            lines.put(line)
        stdout.close()  # at the end of the output: this thread owns the stream

    threading.Thread(target=pump, daemon=True).start()
    return lines


def test_chat_starts_with_a_spec_file(tmp_path: Path) -> None:
    spec = _write(tmp_path, "slow.json", SLOW_SPEC)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OPENAI_", "HEYROBOT_"))}
    env["PYTHONPATH"] = str(Path(heyrobot.__file__).resolve().parents[1])  # these sources
    proc = subprocess.Popen(
        [sys.executable, "-m", "heyrobot.cli", "chat", "--spec", str(spec)],
        cwd=tmp_path,
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    assert proc.stdin is not None
    lines = _lines(proc)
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
        wait_for(f"'--spec {spec}' -> manual")
        for _ in range(20):  # ready first, in effect from the next tick
            proc.stdin.write("status\n")
            proc.stdin.flush()
            try:
                wait_for("(behaviour v1)", timeout=1.0)
                break
            except AssertionError:
                continue
        wait_for("(behaviour v1)", timeout=1.0)
        for command, shows in (("cost", "term w_keep_away"), ("history", "set by hand: ")):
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


def test_chat_refuses_a_bad_spec_file_before_the_robot_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _write(tmp_path, "bad.json", _term("sqrt(x)"))
    assert main(["chat", "--spec", str(spec)]) == 2
    captured = capsys.readouterr()
    assert "not finite" in captured.err and "Traceback" not in captured.err
    assert "heyrobot chat:" not in captured.out


# -- heyrobot cost --help ---------------------------------------------------------------------


def _cost_help(capsys: pytest.CaptureFixture[str]) -> str:
    assert main(["cost", "--help"]) == 0
    return " ".join(capsys.readouterr().out.split())


def test_cost_help_lists_exactly_the_names_the_command_accepts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    text = _cost_help(capsys)
    task_help = text.split("reference cost:", 1)[1].split("--spec", 1)[0]
    listed = re.findall(r"([a-z]+) \(", task_help)
    assert listed == list(REFERENCE_COSTS) == list(reference_specs())
    templates = text.split("may use the templates", 1)[1].split(";", 1)[0]
    assert [name.strip() for name in templates.split(",")] == list(TEMPLATE_NAMES)
    functions = text.split("may call the functions", 1)[1].split("(docs", 1)[0]
    assert [name.strip() for name in functions.split(",")] == list(FUNCTIONS)
    assert TEMPLATES == TEMPLATE_NAMES and HELP_FUNCTIONS == tuple(FUNCTIONS)


def test_every_name_cost_help_lists_is_accepted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for task in REFERENCE_COSTS:
        assert main(["cost", "--task", task]) == 0, task
    assert main(["cost", "--task", "safe_distance"]) == 2  # a template, not a reference cost
    for template in TEMPLATES:
        spec = {
            "terms": [{"name": "t", "template": template, "expr": None, "description": "t"}],
            "params": [],
        }
        assert main(["cost", "--spec", str(_write(tmp_path, "t.json", spec))]) == 0, template
    uses = {
        "sqrt": "sqrt(v**2 + 1)",
        "exp": "exp(-v**2)",
        "log": "log(1 + v**2)",
        "tanh": "tanh(v)**2",
        "sin": "sin(v)**2",
        "cos": "cos(theta)**2",
        "atan2": "atan2(v, 2)**2",
        "fabs": "fabs(v)",
        "fmin": "fmin(v**2, 1)",
        "fmax": "fmax(v, 0)",
        "if_else": "if_else(v > 1, v - 1, 0)",
        "sum_humans": "sum_humans(fmax(1 - human_gap, 0)**2) + v**2",
    }
    assert list(uses) == list(HELP_FUNCTIONS)
    for name, expr in uses.items():
        assert main(["cost", "--spec", str(_write(tmp_path, "f.json", _term(expr)))]) == 0, name
    capsys.readouterr()
