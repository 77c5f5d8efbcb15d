"""ScriptedClient: answers in order or by response model, validation, recording."""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import pytest
from pydantic import BaseModel

from heyrobot.errors import ConfigError, LLMError, LLMInvalidResponse, LLMTimeout
from heyrobot.llm import LLMClient, Message, ScriptedClient

ASK = [Message(role="user", text="hello")]


class Route(BaseModel):
    action: str


class Rating(BaseModel):
    value: int
    action: str = "none"


def test_answers_in_order_and_records_requests() -> None:
    client = ScriptedClient([Route(action="a"), '{"action": "b"}'])
    assert isinstance(client, LLMClient)
    assert client.complete(ASK, Route) == Route(action="a")
    assert client.complete(ASK, Route) == Route(action="b")
    assert client.remaining == 0
    messages, model = client.requests[0]
    assert messages == tuple(ASK) and model is Route
    assert [c.response_model for c in client.calls] == ["Route", "Route"]
    assert all(c.attempts == 1 and c.error is None for c in client.calls)


def test_answers_by_response_model() -> None:
    client = ScriptedClient({Route: [Route(action="x")], Rating: ['{"value": 3}']})
    assert client.complete(ASK, Rating) == Rating(value=3)
    assert client.complete(ASK, Route).action == "x"
    with pytest.raises(LLMError, match="no answer left for Route"):
        client.complete(ASK, Route)
    assert client.calls[-1].error == "LLMError"


def test_raw_text_and_foreign_models_are_validated_like_a_server_answer() -> None:
    client = ScriptedClient(["not json", '{"action": 1}', Rating(value=1, action="go")])
    with pytest.raises(LLMInvalidResponse) as info:
        client.complete(ASK, Route)
    assert info.value.raw_text == "not json"
    with pytest.raises(LLMInvalidResponse, match="action"):
        client.complete(ASK, Route)
    assert client.complete(ASK, Route) == Route(action="go")


def test_exceptions_and_exception_classes_are_raised() -> None:
    client = ScriptedClient([LLMTimeout("slow"), LLMTimeout])
    with pytest.raises(LLMTimeout, match="slow"):
        client.complete(ASK, Route)
    with pytest.raises(LLMTimeout):
        client.complete(ASK, Route)
    assert [c.error for c in client.calls] == ["LLMTimeout", "LLMTimeout"]


def test_callables_see_the_request() -> None:
    def echo(messages: Sequence[Message], model: type[BaseModel]) -> BaseModel:
        return Route(action=f"{model.__name__}:{messages[-1].text}")

    client = ScriptedClient([echo, lambda messages, model: '{"value": 7}'])
    assert client.complete(ASK, Route).action == "Route:hello"
    assert client.complete(ASK, Rating).value == 7


def test_delay_imitates_a_slow_model() -> None:
    client = ScriptedClient([Route(action="a")], delay_s=0.1)
    started = time.monotonic()
    client.complete(ASK, Route)
    assert time.monotonic() - started >= 0.1
    assert client.calls[0].latency_s >= 0.1


def test_concurrent_use_is_safe() -> None:
    client = ScriptedClient([Route(action=str(i)) for i in range(200)])
    seen: list[str] = []
    lock = threading.Lock()

    def work() -> None:
        for _ in range(50):
            answer = client.complete(ASK, Route).action
            with lock:
                seen.append(answer)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert sorted(seen, key=int) == [str(i) for i in range(200)]
    assert len(client.calls) == len(client.requests) == 200


@pytest.mark.parametrize(
    "bad",
    [
        {"kwargs": {"delay_s": -1.0}, "responses": []},
        {"kwargs": {}, "responses": "text"},
        {"kwargs": {}, "responses": {"Route": []}},
    ],
)
def test_bad_scripts_are_config_errors(bad: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        ScriptedClient(bad["responses"], **bad["kwargs"])  # type: ignore[arg-type]


def test_unsupported_answer_type_is_a_config_error() -> None:
    client = ScriptedClient([42])  # type: ignore[list-item]
    with pytest.raises(ConfigError, match="unsupported scripted answer"):
        client.complete(ASK, Route)
