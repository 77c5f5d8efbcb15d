"""The wall-clock control loop keeps its period while the worker chews on the worst model
answer the parser can be given, and while it rebuilds solvers (margins for a loaded 2-core
machine; `heyrobot bench loop` measures the real figures)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

_SCRIPT = """
import json, sys
from heyrobot.cli._bench.loop import _phase, hostile_answer_server
phase, planner, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
with hostile_answer_server() as url:
    result = _phase(phase, planner=planner, seconds=seconds, seed=1, base_url=url)
print(json.dumps(result))
"""


def _measure(phase: str, planner: str, seconds: float = 3.0) -> dict[str, float]:
    # A subprocess with a timeout: a parser that backtracks would hang it, not the suite.
    done = subprocess.run(
        [sys.executable, "-c", _SCRIPT, phase, planner, str(seconds)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def test_the_worst_answer_does_not_stall_the_loop() -> None:
    result = _measure("hostile_answers", "single")
    assert result["ticks"] >= 25
    assert result["model_calls"] >= 3 and result["failed"] >= 1 and result["applied"] == 0
    assert result["max_s"] < 0.5  # it was 5.3 s with a 2 KB answer


@pytest.mark.parametrize("planner", ["single", "tmpc"])
def test_rebuilding_solvers_does_not_stall_the_loop(planner: str) -> None:
    # 5 s of wall time: a loaded machine gives the worker (which yields to the control
    # thread while it builds) little CPU, and at least one rebuild must land in the window.
    result = _measure("rebuilds", planner, seconds=5.0)
    assert result["ticks"] >= 25 and result["applied"] >= 1
    assert result["max_s"] < 0.6
