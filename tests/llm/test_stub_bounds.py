"""The offline stub reads hostile queries in bounded, linear time.

A query of 2000 digits held the GIL for about 0.4 s (the percent pattern rescanned the digit
run from every digit), and "stop" followed by 2000 spaces took about 25 s (three neighbouring
whitespace repetitions in the stop pattern). The checks run in a child process, so that a
pattern that holds the GIL cannot stall the suite.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

import pytest

_ISOLATED = """
import json, sys, time
from heyrobot.assistants.offline import interpret_query

results = []
for query in json.load(sys.stdin):
    started = time.perf_counter()
    feats = interpret_query(query)
    results.append({"elapsed": time.perf_counter() - started, "speed_value": feats.speed_value})
print(json.dumps(results))
"""


def interpret_in_subprocess(queries: list[str], seconds: float = 120.0) -> list[dict[str, Any]]:
    try:
        done = subprocess.run(
            [sys.executable, "-c", _ISOLATED],
            input=json.dumps(queries),
            capture_output=True,
            text=True,
            timeout=seconds,
            check=True,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"interpret_query still running after {seconds} s")
    results: list[dict[str, Any]] = json.loads(done.stdout)
    return results


def test_a_query_of_20000_digits_is_read_quickly() -> None:
    (result,) = interpret_in_subprocess(["1" * 20000])
    assert result["elapsed"] < 1.0


@pytest.mark.parametrize(
    "query",
    [
        "stop" + " " * 2000 + "x",
        "please stop" + "\t" * 2000 + "now",
        "stop" + " ." * 1000 + "x",
        "slow down by " + "5" * 3000 + " percent",
        "keep a distance of " + "2" * 3000 + "x",
        "1 " * 2000,
        "1." * 2000 + "%",
        "1," * 2000 + " m",
    ],
)
def test_hostile_queries_are_read_quickly(query: str) -> None:
    (result,) = interpret_in_subprocess([query])
    assert result["elapsed"] < 1.0


def test_the_meaning_of_ordinary_queries_is_unchanged() -> None:
    results = interpret_in_subprocess(["Stop.", "stop  now ,  please!", "go 50 % faster"])
    assert results[0]["speed_value"] == 0.0
    assert results[1]["speed_value"] == 0.0
    assert results[2]["speed_value"] is None
