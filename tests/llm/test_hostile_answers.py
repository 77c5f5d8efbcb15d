"""Hostile model answers: parse_answer, ScriptedClient and StubClient stay bounded and typed.

Every answer costs one clear error (an ``LLMInvalidResponse`` or another ``HeyRobotError``) in
time linear in its length: no backtracking regex, no recursion, no raw exception.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, field_validator

from heyrobot.assistants import StubClient
from heyrobot.errors import HeyRobotError, LLMError, LLMInvalidResponse
from heyrobot.llm import Message, ScriptedClient, _schema, parse_answer

# Read with defaults, so that the module also imports on code that predates the limits.
MAX_ANSWER_CHARS: int = getattr(_schema, "MAX_ANSWER_CHARS", 64 * 1024)
MAX_JSON_DEPTH: int = getattr(_schema, "MAX_JSON_DEPTH", 32)
MAX_RAW_TEXT: int = getattr(_schema, "MAX_RAW_TEXT", 16 * 1024)

ASK = [Message(role="user", text="hello")]


class Route(BaseModel):
    action: str
    reason: str = ""


class Anything(BaseModel):
    value: Any = None


class Number(BaseModel):
    value: float = 0.0


def bounded(call: Callable[[], object], seconds: float) -> tuple[float, BaseException | None]:
    """Run ``call`` in a daemon thread; fail the test (instead of hanging) if it is not done
    within ``seconds``. Returns the time it took and the exception it raised."""
    outcome: dict[str, Any] = {}

    def run() -> None:
        started = time.perf_counter()
        try:
            call()
        except BaseException as exc:
            outcome["error"] = exc
        outcome["elapsed"] = time.perf_counter() - started

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(seconds)
    if worker.is_alive():
        pytest.fail(f"still running after {seconds} s")
    return outcome["elapsed"], outcome.get("error")


_ISOLATED = """
import json, sys, time
from pydantic import BaseModel
from heyrobot.llm import parse_answer

class Route(BaseModel):
    action: str

results = []
for text in json.load(sys.stdin):
    started = time.perf_counter()
    try:
        parse_answer(text, Route)
        outcome = "accepted"
    except Exception as exc:
        outcome = type(exc).__name__
    results.append({"elapsed": time.perf_counter() - started, "outcome": outcome})
print(json.dumps(results))
"""


def parse_in_subprocess(texts: list[str], seconds: float) -> list[dict[str, Any]]:
    """parse_answer in a child process: a regex that holds the GIL cannot stall the suite."""
    try:
        done = subprocess.run(
            [sys.executable, "-c", _ISOLATED],
            input=json.dumps(texts),
            capture_output=True,
            text=True,
            timeout=seconds,
            check=True,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"parse_answer still running after {seconds} s")
    results: list[dict[str, Any]] = json.loads(done.stdout)
    return results


# -- parse_answer: time --------------------------------------------------------------------


FENCES = [
    "```" + " " * 4000,  # took about 100 s: the fence regex backtracked cubically
    "```" + " " * 4000 + "x",
    "```json" + "\n" * 4000,
    "```" + " \n" * 2000 + "```x",
    "<think>" + " " * 4000,
    "<think>" * 4000,
    " " * 4000 + "```",
    "{" * 4000,
    "```" + "{" * 4000 + "```",
]


def test_a_fence_of_spaces_without_json_is_rejected_at_once() -> None:
    for text, result in zip(FENCES, parse_in_subprocess(FENCES, 60.0), strict=True):
        assert result["outcome"] == "LLMInvalidResponse", text[:20]
        assert result["elapsed"] < 1.0, text[:20]


def test_the_worst_answer_up_to_the_size_limit_is_rejected_quickly() -> None:
    units = ("```", " ", "{", '{"a":', "[", '"', "\\", "<think>", "1", "```json\n")
    texts = [(unit * (MAX_ANSWER_CHARS // len(unit) + 1))[:MAX_ANSWER_CHARS] for unit in units]
    for unit, result in zip(units, parse_in_subprocess(texts, 60.0), strict=True):
        assert result["outcome"] == "LLMInvalidResponse", unit
        assert result["elapsed"] < 1.0, unit


def test_an_answer_over_the_size_limit_is_rejected_unread() -> None:
    text = json.dumps({"action": "go", "reason": "x" * MAX_ANSWER_CHARS})
    with pytest.raises(LLMInvalidResponse, match="too long") as info:
        parse_answer(text, Route)
    assert len(info.value.raw_text) < MAX_RAW_TEXT + 100
    assert "characters in all" in info.value.raw_text
    assert "shorter" in info.value.validation_error


# -- parse_answer: limits before parsing --------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        '{"value": ' + "[" * 5000 + "]" * 5000 + "}",  # was a raw RecursionError
        '{"value": ' + '{"a": ' * 3000 + "1" + "}" * 3000 + "}",
        '{"value": ' + "[" * 5000 + "}",  # unbalanced: as deep as a parser would go
        "```json\n" + '{"value": ' + "[" * 5000 + "]" * 5000 + "}\n```",
        "prose {" + '"value": ' + "[" * 5000 + "]" * 5000 + "} prose",
    ],
)
def test_deep_nesting_is_one_invalid_answer(text: str) -> None:
    with pytest.raises(LLMInvalidResponse, match="nested more than") as info:
        parse_answer(text, Anything)
    assert str(MAX_JSON_DEPTH) in info.value.validation_error


def test_nesting_up_to_the_limit_is_accepted() -> None:
    depth = MAX_JSON_DEPTH - 1  # the object itself is one level
    text = '{"value": ' + "[" * depth + "]" * depth + "}"
    assert parse_answer(text, Anything).value is not None
    brackets_in_strings = json.dumps({"value": "[" * 5000 + "{" * 5000})
    assert parse_answer(brackets_in_strings, Anything).value == "[" * 5000 + "{" * 5000


def test_the_depth_scan_skips_strings_and_escapes() -> None:
    from heyrobot.llm._schema import json_depth_exceeds

    assert not json_depth_exceeds(json.dumps({"a": '[[[[[\\"[[[['}), 2)
    assert not json_depth_exceeds(r'{"a": "\\", "b": "[[[["}', 1)
    assert json_depth_exceeds(r'{"a": ["\\", [["x"]]]}', 3)
    assert not json_depth_exceeds(r'{"a": ["\\", [["x"]]]}', 4)
    assert json_depth_exceeds(b"[[[", 2)


@pytest.mark.parametrize("digits", [5000, 4301, 1001])
def test_integers_with_too_many_digits_are_one_invalid_answer(digits: int) -> None:
    text = '{"value": ' + "7" * digits + "}"  # 5000 digits was a raw ValueError
    with pytest.raises(LLMInvalidResponse, match="digits"):
        parse_answer(text, Number)


@pytest.mark.parametrize(
    "literal", ["NaN", "Infinity", "-Infinity", "1e999", "-1e400", "[NaN]", '{"x": Infinity}']
)
def test_non_finite_numbers_are_rejected(literal: str) -> None:
    # Python's json reads NaN and Infinity; they were accepted as a float before.
    with pytest.raises(LLMInvalidResponse, match="finite"):
        parse_answer('{"value": ' + literal + "}", Anything)


def test_raw_text_and_validation_error_are_bounded() -> None:
    many = json.dumps({"value": ["x"] * 5000})

    class Numbers(BaseModel):
        value: list[int]

    with pytest.raises(LLMInvalidResponse) as info:
        parse_answer(many, Numbers)
    assert len(info.value.validation_error) <= 2100
    assert "more problem(s)" in info.value.validation_error
    assert len(info.value.raw_text) < MAX_RAW_TEXT + 100


def test_a_validator_that_fails_oddly_is_still_one_invalid_answer() -> None:
    class Odd(BaseModel):
        value: str

        @field_validator("value")
        @classmethod
        def _boom(cls, value: str) -> str:
            raise TypeError("not a ValueError")

    with pytest.raises(LLMInvalidResponse, match="TypeError"):
        parse_answer('{"value": "x"}', Odd)


def test_accepted_forms_still_work() -> None:
    good = '{"action": "go", "reason": "r"}'
    for text in (
        good,
        f"```json\n{good}\n```",
        f"```\n{good}\n```",
        f"  ```JSON {good}```  ",
        f"Sure! Here it is: {good} Hope that helps.",
        f"<think>hmm {{ not json }}</think>\n{good}",
        f"<think>x</think>```json\n{good}\n```",
    ):
        assert parse_answer(text, Route) == Route(action="go", reason="r"), text


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(alphabet=st.sampled_from(list('{}[]":,\\ \n`<>/thinkjsonN1e9-.aI')), max_size=400))
def test_any_text_gives_an_instance_or_an_invalid_answer(text: str) -> None:
    try:
        parse_answer(text, Anything)
    except LLMInvalidResponse as exc:
        assert isinstance(exc.raw_text, str) and isinstance(exc.validation_error, str)


# -- ScriptedClient and StubClient -----------------------------------------------------------


@pytest.mark.parametrize(
    "answer",
    [
        '{"action": ' + "[" * 5000 + "]" * 5000 + "}",
        '{"action": ' + "9" * 5000 + "}",
        '{"action": NaN}',
        "```" + " " * 1500,  # 1500, not 4000: it took seconds, not minutes, before
    ],
)
def test_scripted_hostile_text_is_one_invalid_answer(answer: str) -> None:
    client = ScriptedClient([answer])
    elapsed, error = bounded(lambda: client.complete(ASK, Route), 60.0)
    assert isinstance(error, LLMInvalidResponse)
    assert elapsed < 1.0
    assert client.calls[0].error == "LLMInvalidResponse"


def test_a_scripted_callable_that_crashes_is_an_llm_error() -> None:
    def broken(messages: object, model: object) -> str:
        raise KeyError("oops")

    client = ScriptedClient([broken])
    with pytest.raises(LLMError, match="KeyError") as info:
        client.complete(ASK, Route)
    assert isinstance(info.value.__cause__, KeyError)


def test_scripted_exceptions_are_still_raised_as_scripted() -> None:
    client = ScriptedClient([RuntimeError("scripted")])
    with pytest.raises(RuntimeError, match="scripted"):
        client.complete(ASK, Route)


@pytest.mark.parametrize(
    "context",
    [
        {"query": "go", "cost": ["not", "a", "mapping"]},
        {"query": "go", "cost": {"terms": 5, "params": "x"}},
        {"query": ["a list"], "cost": {"terms": [{"name": 3}]}},
    ],
)
def test_the_stub_raises_only_heyrobot_errors(context: dict[str, Any]) -> None:
    from heyrobot.assistants import CapabilityAnswer, CostGenerationAnswer, WeightAnswer

    text = "```context\n" + json.dumps(context) + "\n```"
    for model in (CapabilityAnswer, CostGenerationAnswer, WeightAnswer):
        try:
            StubClient().complete([Message(role="user", text=text)], model)
        except Exception as exc:
            assert isinstance(exc, HeyRobotError), repr(exc)
