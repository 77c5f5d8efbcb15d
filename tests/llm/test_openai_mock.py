"""OpenAIClient against httpx.MockTransport: every status, retry and answer shape."""

from __future__ import annotations

import base64
import email.utils
import json
import logging
import threading
import time
from collections.abc import Callable
from typing import Any, Literal

import httpx
import pytest
from pydantic import BaseModel, Field

from heyrobot.errors import (
    ConfigError,
    LLMAuthError,
    LLMConnectionError,
    LLMError,
    LLMHTTPError,
    LLMInvalidResponse,
    LLMRateLimited,
    LLMRefusal,
    LLMTimeout,
    LLMTruncated,
)
from heyrobot.llm import LLMClient, Message, OpenAIClient, strict_json_schema
from heyrobot.llm._openai import parse_retry_after

BASE = "http://llm.test/v1"
KEY = "sk-test-SECRET-1234567890"
ChatAnswer = Callable[..., dict[str, Any]]
USER = [Message(role="system", text="You route queries."), Message(role="user", text="slow down")]


class Point(BaseModel):
    """A point in the plane."""

    x: float
    y: float = Field(0.0, description="ordinate")


class Route(BaseModel):
    """What to do with a query."""

    action: Literal["new_cost", "perceive", "retune"]
    reason: str
    waypoints: list[Point] = []
    focus: Point | None = None


Reply = httpx.Response | Exception | Callable[[httpx.Request], httpx.Response]


class Server:
    """A scripted MockTransport handler that records every request."""

    def __init__(self, *replies: Reply) -> None:
        self.replies = list(replies)
        self.requests: list[httpx.Request] = []
        self.times: list[float] = []

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        self.times.append(time.monotonic())
        if not self.replies:
            raise AssertionError("the test server got more requests than scripted")
        reply = self.replies.pop(0)
        if isinstance(reply, Exception):
            raise reply
        if callable(reply):
            return reply(request)
        return reply

    def body(self, index: int = -1) -> dict[str, Any]:
        return json.loads(self.requests[index].content)


def ok(answer: dict[str, Any]) -> httpx.Response:
    return httpx.Response(200, json=answer)


def client_for(server: Server, **options: Any) -> OpenAIClient:
    settings: dict[str, Any] = {
        "base_url": BASE,
        "api_key": KEY,
        "timeout": 5.0,
        "backoff_base_s": 0.01,
        "max_backoff_s": 0.05,
        "max_retry_after_s": 1.0,
    }
    settings.update(options)
    return OpenAIClient("gpt-4o-mini", transport=httpx.MockTransport(server), **settings)


def test_success_sends_a_strict_json_schema_request(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer()))
    with client_for(server) as client:
        route = client.complete(USER, Route)
        assert isinstance(client, LLMClient)
    assert route == Route(action="retune", reason="slower")
    request = server.requests[0]
    assert request.method == "POST"
    assert str(request.url) == f"{BASE}/chat/completions"
    assert request.headers["authorization"] == f"Bearer {KEY}"
    assert request.headers["content-type"] == "application/json"
    body = server.body()
    assert body["model"] == "gpt-4o-mini"
    assert body["temperature"] == 0.0
    assert "max_tokens" not in body
    assert body["messages"] == [
        {"role": "system", "content": "You route queries."},
        {"role": "user", "content": "slow down"},
    ]
    assert body["response_format"] == {
        "type": "json_schema",
        "json_schema": {"name": "Route", "schema": strict_json_schema(Route), "strict": True},
    }
    (stats,) = client.calls
    assert (stats.model, stats.response_model, stats.attempts) == ("gpt-4o-mini", "Route", 1)
    assert (stats.prompt_tokens, stats.completion_tokens) == (42, 9)
    assert stats.server_model == "gpt-4o-mini-2024-07-18"
    assert stats.error is None and stats.latency_s >= 0.0


def test_missing_usage_gives_none_tokens(chat_answer: ChatAnswer) -> None:
    answer = chat_answer()
    del answer["usage"]
    server = Server(ok(answer))
    with client_for(server) as client:
        client.complete(USER, Route)
    assert (client.calls[0].prompt_tokens, client.calls[0].completion_tokens) == (None, None)


def test_429_retry_after_is_honoured(chat_answer: ChatAnswer) -> None:
    server = Server(
        httpx.Response(429, headers={"retry-after": "0.3"}, json={"error": {"message": "slow"}}),
        ok(chat_answer()),
    )
    with client_for(server, backoff_base_s=0.0, max_backoff_s=0.0) as client:
        client.complete(USER, Route)
    assert 0.3 <= server.times[1] - server.times[0] < 1.0
    assert client.calls[0].attempts == 2


def test_retry_after_ms_wins_over_retry_after(chat_answer: ChatAnswer) -> None:
    headers = {"retry-after-ms": "150", "retry-after": "30"}
    server = Server(httpx.Response(429, headers=headers), ok(chat_answer()))
    with client_for(server, max_retry_after_s=60.0) as client:
        client.complete(USER, Route)
    assert 0.15 <= server.times[1] - server.times[0] < 1.0


def test_retry_after_is_capped(chat_answer: ChatAnswer) -> None:
    server = Server(httpx.Response(429, headers={"retry-after": "3600"}), ok(chat_answer()))
    started = time.monotonic()
    with client_for(server, max_retry_after_s=0.05, timeout=10.0) as client:
        client.complete(USER, Route)
    assert time.monotonic() - started < 1.0
    assert 0.05 <= server.times[1] - server.times[0]


def test_persistent_429_raises_rate_limited_after_the_retries() -> None:
    server = Server(*[httpx.Response(429, json={"error": {"message": "quota"}})] * 3)
    with client_for(server, max_retries=2) as client, pytest.raises(LLMRateLimited) as info:
        client.complete(USER, Route)
    assert "429" in str(info.value) and "quota" in str(info.value)
    assert len(server.requests) == 3
    assert client.calls[0].attempts == 3 and client.calls[0].error == "LLMRateLimited"


def test_retry_that_does_not_fit_the_budget_fails_at_once() -> None:
    server = Server(httpx.Response(429, headers={"retry-after": "20"}))
    started = time.monotonic()
    with client_for(server, timeout=0.5, max_retry_after_s=20.0) as client:
        with pytest.raises(LLMRateLimited):
            client.complete(USER, Route)
    assert time.monotonic() - started < 0.4
    assert len(server.requests) == 1


def test_500_then_success(chat_answer: ChatAnswer) -> None:
    server = Server(httpx.Response(500, text="Internal Server Error"), ok(chat_answer()))
    with client_for(server) as client:
        assert client.complete(USER, Route).action == "retune"
    assert client.calls[0].attempts == 2


@pytest.mark.parametrize("status", [408, 409, 502, 503, 504])
def test_retryable_statuses_are_retried(status: int, chat_answer: ChatAnswer) -> None:
    server = Server(httpx.Response(status), ok(chat_answer()))
    with client_for(server) as client:
        client.complete(USER, Route)
    assert len(server.requests) == 2


def test_persistent_5xx_raises_http_error_with_the_status() -> None:
    server = Server(*[httpx.Response(503, json={"error": {"message": "overloaded"}})] * 2)
    with client_for(server, max_retries=1) as client, pytest.raises(LLMHTTPError) as info:
        client.complete(USER, Route)
    assert info.value.status_code == 503 and "overloaded" in str(info.value)
    assert len(server.requests) == 2


def test_backoff_grows_exponentially_with_jitter(chat_answer: ChatAnswer) -> None:
    server = Server(httpx.Response(500), httpx.Response(500), ok(chat_answer()))
    with client_for(server, backoff_base_s=0.1, max_backoff_s=1.0, max_retries=2) as client:
        client.complete(USER, Route)
    first, second = (b - a for a, b in zip(server.times, server.times[1:], strict=False))
    assert 0.05 <= first <= 0.1 + 0.25  # 0.1 s * [0.5, 1], plus scheduling slack
    assert 0.1 <= second <= 0.2 + 0.25  # 0.2 s * [0.5, 1], plus scheduling slack


@pytest.mark.parametrize("status", [400, 404, 422])
def test_other_client_errors_are_not_retried(status: int) -> None:
    server = Server(httpx.Response(status, json={"error": {"message": "model not found"}}))
    with client_for(server) as client, pytest.raises(LLMHTTPError) as info:
        client.complete(USER, Route)
    assert info.value.status_code == status
    assert len(server.requests) == 1


@pytest.mark.parametrize("status", [401, 403])
def test_auth_errors_are_typed_and_redact_the_key(status: int) -> None:
    echo = {"error": {"message": f"Incorrect API key provided: {KEY}"}}
    server = Server(httpx.Response(status, json=echo))
    with client_for(server) as client, pytest.raises(LLMAuthError) as info:
        client.complete(USER, Route)
    assert KEY not in str(info.value) and "***" in str(info.value)
    assert len(server.requests) == 1


def test_a_key_at_the_truncation_boundary_is_still_redacted() -> None:
    text = "x" * 490 + KEY + "y" * 100
    server = Server(httpx.Response(401, text=text))
    with client_for(server) as client, pytest.raises(LLMAuthError) as info:
        client.complete(USER, Route)
    assert KEY[:8] not in str(info.value)


def test_openai_endpoint_without_key_fails_before_any_request() -> None:
    server = Server()
    client = OpenAIClient(transport=httpx.MockTransport(server))
    with client, pytest.raises(LLMAuthError, match="OPENAI_API_KEY"):
        client.complete(USER, Route)
    assert server.requests == []


def test_local_server_needs_no_key(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer()))
    with client_for(server, api_key=None) as client:
        client.complete(USER, Route)
    assert "authorization" not in server.requests[0].headers


def test_environment_supplies_base_url_and_key(
    monkeypatch: pytest.MonkeyPatch, chat_answer: ChatAnswer
) -> None:
    monkeypatch.setenv("OPENAI_BASE_URL", "http://env.test/api/v1/")
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    server = Server(ok(chat_answer()))
    with OpenAIClient("m", transport=httpx.MockTransport(server)) as client:
        client.complete(USER, Route)
    assert str(server.requests[0].url) == "http://env.test/api/v1/chat/completions"
    assert server.requests[0].headers["authorization"] == f"Bearer {KEY}"


def test_timeouts_are_retried_then_raise_llm_timeout(chat_answer: ChatAnswer) -> None:
    server = Server(httpx.ReadTimeout("slow"), ok(chat_answer()))
    with client_for(server, attempt_timeout=1.0) as client:
        client.complete(USER, Route)
    assert client.calls[0].attempts == 2
    server = Server(*[httpx.ReadTimeout("slow")] * 3)
    with client_for(server, attempt_timeout=1.0) as client, pytest.raises(LLMTimeout):
        client.complete(USER, Route)
    assert len(server.requests) == 3


def test_connection_errors_are_retried_then_raise_connection_error(
    chat_answer: ChatAnswer,
) -> None:
    server = Server(httpx.ConnectError("refused"), ok(chat_answer()))
    with client_for(server) as client:
        client.complete(USER, Route)
    server = Server(httpx.RemoteProtocolError("peer closed"), httpx.ReadError("reset"))
    with client_for(server, max_retries=1) as client, pytest.raises(LLMConnectionError):
        client.complete(USER, Route)
    assert client.calls[0].error == "LLMConnectionError"


def test_undecodable_body_is_a_connection_error() -> None:
    def broken(request: httpx.Request) -> httpx.Response:
        gzip = {"Content-Encoding": "gzip"}
        return httpx.Response(200, headers=gzip, stream=httpx.ByteStream(b"not gzip"))

    server = Server(broken, broken)
    with client_for(server, max_retries=1) as client, pytest.raises(LLMConnectionError):
        client.complete(USER, Route)
    assert len(server.requests) == 2


def test_cut_off_envelope_is_retried_as_a_dropped_connection(chat_answer: ChatAnswer) -> None:
    whole = json.dumps(chat_answer())
    server = Server(httpx.Response(200, text=whole[: len(whole) // 2]), ok(chat_answer()))
    with client_for(server) as client:
        client.complete(USER, Route)
    assert len(server.requests) == 2


def test_refusal_raises_llm_refusal(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer(None, refusal="I can't help with that.")))
    with client_for(server) as client, pytest.raises(LLMRefusal, match="can't help"):
        client.complete(USER, Route)
    assert len(server.requests) == 1


def test_content_filter_raises_llm_refusal(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer(None, finish_reason="content_filter")))
    with client_for(server) as client, pytest.raises(LLMRefusal, match="content filter"):
        client.complete(USER, Route)


def test_length_raises_truncated_with_the_raw_text(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer('{"action": "ret', finish_reason="length")))
    with client_for(server) as client, pytest.raises(LLMTruncated) as info:
        client.complete(USER, Route)
    assert isinstance(info.value, LLMInvalidResponse)
    assert info.value.raw_text == '{"action": "ret'
    assert len(server.requests) == 1


def test_malformed_json_raises_invalid_response(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer("{action: retune")))
    with client_for(server) as client, pytest.raises(LLMInvalidResponse) as info:
        client.complete(USER, Route)
    assert not isinstance(info.value, LLMTruncated)
    assert info.value.raw_text == "{action: retune"
    assert "not valid JSON" in info.value.validation_error
    assert len(server.requests) == 1


def test_schema_mismatch_raises_invalid_response_naming_the_field(
    chat_answer: ChatAnswer,
) -> None:
    raw = json.dumps({"action": "fly", "reason": "up"})
    server = Server(ok(chat_answer(raw)))
    with client_for(server) as client, pytest.raises(LLMInvalidResponse) as info:
        client.complete(USER, Route)
    assert info.value.raw_text == raw
    assert info.value.validation_error.startswith("action:")
    assert client.calls[0].error == "LLMInvalidResponse"


def test_empty_content_and_missing_choices_are_invalid(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer(None)), ok({"object": "chat.completion", "choices": []}))
    with client_for(server) as client:
        with pytest.raises(LLMInvalidResponse, match="empty"):
            client.complete(USER, Route)
        with pytest.raises(LLMInvalidResponse, match="no choices"):
            client.complete(USER, Route)


def test_content_as_list_of_parts_is_joined(chat_answer: ChatAnswer, route_json: str) -> None:
    answer = chat_answer()
    half = len(route_json) // 2
    answer["choices"][0]["message"]["content"] = [
        {"type": "text", "text": route_json[:half]},
        {"type": "text", "text": route_json[half:]},
    ]
    server = Server(ok(answer))
    with client_for(server) as client:
        assert client.complete(USER, Route).reason == "slower"


def test_images_are_sent_as_data_urls_with_their_mime_type(
    chat_answer: ChatAnswer, png: bytes, jpeg: bytes
) -> None:
    server = Server(ok(chat_answer()))
    messages = [Message(role="user", text="what do you see?", images=(png, jpeg))]
    with client_for(server, image_detail="low") as client:
        client.complete(messages, Route)
    (message,) = server.body()["messages"]
    text, first, second = message["content"]
    assert text == {"type": "text", "text": "what do you see?"}
    for part, raw, mime in ((first, png, "image/png"), (second, jpeg, "image/jpeg")):
        assert part["type"] == "image_url"
        assert part["image_url"]["detail"] == "low"
        prefix = f"data:{mime};base64,"
        assert part["image_url"]["url"].startswith(prefix)
        assert base64.b64decode(part["image_url"]["url"][len(prefix) :]) == raw


def test_json_object_mode_puts_the_schema_into_the_system_message(
    chat_answer: ChatAnswer,
) -> None:
    server = Server(ok(chat_answer()), ok(chat_answer()))
    with client_for(server, response_format="json_object") as client:
        client.complete(USER, Route)
        client.complete([Message(role="user", text="hi")], Route)
    with_system, without_system = server.body(0), server.body(1)
    assert with_system["response_format"] == {"type": "json_object"}
    system = with_system["messages"][0]
    assert system["role"] == "system" and system["content"].startswith("You route queries.")
    schema_text = system["content"].split("JSON schema:\n", 1)[1]
    assert json.loads(schema_text) == strict_json_schema(Route)
    assert len(with_system["messages"]) == 2
    assert [m["role"] for m in without_system["messages"]] == ["system", "user"]
    assert "JSON schema" in without_system["messages"][0]["content"]


def test_server_without_json_schema_is_downgraded_once(chat_answer: ChatAnswer) -> None:
    reject = httpx.Response(
        400, json={"error": {"message": "response_format type json_schema is not supported"}}
    )
    server = Server(reject, ok(chat_answer()), ok(chat_answer()))
    with client_for(server, max_retries=0) as client:
        client.complete(USER, Route)
        assert client.response_format == "json_object"
        client.complete(USER, Route)
    formats = [server.body(i)["response_format"]["type"] for i in range(3)]
    assert formats == ["json_schema", "json_object", "json_object"]
    assert [stats.attempts for stats in client.calls] == [2, 1]


def test_a_rejected_schema_downgrades_only_that_call(chat_answer: ChatAnswer) -> None:
    message = "Invalid schema for response_format 'Route': 'additionalProperties' is required"
    reject = httpx.Response(400, json={"error": {"message": message}})
    server = Server(reject, ok(chat_answer()), ok(chat_answer()))
    with client_for(server) as client:
        client.complete(USER, Route)
        assert client.response_format == "json_schema"
        client.complete(USER, Route)
    formats = [server.body(i)["response_format"]["type"] for i in range(3)]
    assert formats == ["json_schema", "json_object", "json_schema"]


def test_downgrade_can_be_switched_off() -> None:
    reject = httpx.Response(400, json={"error": {"message": "unknown response_format"}})
    server = Server(reject)
    with client_for(server, auto_downgrade=False) as client, pytest.raises(LLMHTTPError):
        client.complete(USER, Route)
    assert client.response_format == "json_schema"


def test_non_strict_models_fall_back_to_a_plain_schema(chat_answer: ChatAnswer) -> None:
    class Ratings(BaseModel):
        ratings: dict[str, int]

    server = Server(ok(chat_answer('{"ratings": {"goal": 7}}')))
    with client_for(server) as client:
        assert client.complete(USER, Ratings).ratings == {"goal": 7}
    json_schema = server.body()["response_format"]["json_schema"]
    assert json_schema["strict"] is False
    assert json_schema["schema"] == Ratings.model_json_schema()


def test_api_key_never_appears_in_repr_or_logs(
    caplog: pytest.LogCaptureFixture, chat_answer: ChatAnswer
) -> None:
    caplog.set_level(logging.DEBUG)
    server = Server(httpx.Response(500, text=f"echo {KEY}"), ok(chat_answer()))
    with client_for(server) as client:
        client.complete(USER, Route)
        assert KEY not in repr(client) and KEY not in str(client)
        assert "api_key=<set>" in repr(client)
        assert KEY not in repr(vars(client))
    assert caplog.records, "the client should log its retry"
    assert all(KEY not in record.getMessage() for record in caplog.records)


def test_extra_body_and_max_tokens_are_sent(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer()))
    options = {"extra_body": {"seed": 7}, "max_tokens": 256, "temperature": None}
    with client_for(server, **options) as client:
        client.complete(USER, Route)
    body = server.body()
    assert (body["seed"], body["max_tokens"]) == (7, 256)
    assert "temperature" not in body


@pytest.mark.parametrize(
    "options",
    [
        {"timeout": 0},
        {"timeout": float("nan")},
        {"attempt_timeout": -1.0},
        {"max_retries": -1},
        {"temperature": 3.0},
        {"max_tokens": 0},
        {"response_format": "xml"},
        {"backoff_base_s": -0.1},
        {"base_url": "localhost:11434/v1"},
        {"extra_body": {"model": "other"}},
        {"image_detail": "ultra"},
    ],
)
def test_invalid_options_raise_config_error(options: dict[str, Any]) -> None:
    with pytest.raises(ConfigError):
        OpenAIClient("m", **{"base_url": BASE, **options})


def test_close_and_context_manager_end_the_client(chat_answer: ChatAnswer) -> None:
    server = Server(ok(chat_answer()))
    client = client_for(server)
    client.close()
    with pytest.raises(LLMConnectionError, match="closed"):
        client.complete(USER, Route)
    assert server.requests == []


def test_close_interrupts_a_backoff_sleep() -> None:
    server = Server(httpx.Response(429, headers={"retry-after": "5"}))
    client = client_for(server, max_retry_after_s=5.0, timeout=10.0)
    threading.Timer(0.2, client.close).start()
    started = time.monotonic()
    with pytest.raises(LLMConnectionError, match="closed"):
        client.complete(USER, Route)
    assert time.monotonic() - started < 2.0


def test_concurrent_calls_and_readers_are_safe(chat_answer: ChatAnswer) -> None:
    def reply(request: httpx.Request) -> httpx.Response:
        time.sleep(0.001)
        return ok(chat_answer())

    server = Server(*[reply] * 40)
    errors: list[BaseException] = []
    with client_for(server) as client:

        def work() -> None:
            try:
                for _ in range(10):
                    client.complete(USER, Route)
            except BaseException as exc:  # pragma: no cover - reported below
                errors.append(exc)

        threads = [threading.Thread(target=work) for _ in range(4)]
        for thread in threads:
            thread.start()
        seen = 0
        while any(thread.is_alive() for thread in threads):
            calls = client.calls
            assert len(calls) >= seen
            seen = len(calls)
        for thread in threads:
            thread.join()
    assert errors == []
    assert len(client.calls) == 40


def test_an_unusable_response_model_is_a_config_error() -> None:
    class Later(BaseModel):
        item: Undefined  # type: ignore[name-defined]  # noqa: F821

    server = Server()
    with client_for(server) as client:
        with pytest.raises(ConfigError, match="Later"):
            client.complete(USER, Later)
        with pytest.raises(ConfigError, match="pydantic BaseModel class"):
            client.complete(USER, dict)  # type: ignore[type-var]
    assert server.requests == []


def test_messages_must_be_message_objects() -> None:
    server = Server()
    with client_for(server) as client, pytest.raises(ConfigError):
        client.complete([{"role": "user", "content": "hi"}], Route)  # type: ignore[list-item]
    with client_for(server) as client, pytest.raises(ConfigError, match="at least one"):
        client.complete([], Route)


def test_all_errors_share_the_llm_error_root() -> None:
    for error in (LLMTimeout, LLMRateLimited, LLMConnectionError, LLMAuthError, LLMRefusal):
        assert issubclass(error, LLMError)


@pytest.mark.parametrize(
    ("headers", "expected"),
    [
        ({"retry-after-ms": "250"}, 0.25),
        ({"Retry-After": "2"}, 2.0),
        ({"retry-after": "1.5"}, 1.5),
        ({"retry-after-ms": "junk", "retry-after": "3"}, 3.0),
        ({"retry-after": "soon"}, None),
        ({"retry-after": "-4"}, None),
        ({}, None),
    ],
)
def test_parse_retry_after(headers: dict[str, str], expected: float | None) -> None:
    assert parse_retry_after(headers) == expected


def test_parse_retry_after_http_date() -> None:
    now = 1_700_000_000.0
    date = email.utils.formatdate(now + 12, usegmt=True)
    assert parse_retry_after({"retry-after": date}, now=now) == pytest.approx(12.0)
    past = email.utils.formatdate(now - 12, usegmt=True)
    assert parse_retry_after({"retry-after": past}, now=now) == 0.0
