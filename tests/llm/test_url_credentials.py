"""Credentials in a base URL (``user:pass@``, ``?api_key=``): endpoints built right, never shown.

The server-echo matrix of ``test_hostile_server.py`` covers what a server sends back; these
tests cover what the client shows by itself (repr, error messages, the command line) and
where its requests go. ``from_spec`` is fuzzed: a spec either builds a client or raises
``ConfigError``, nothing else.
"""

from __future__ import annotations

import json
import socket
from typing import Any

import httpx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from heyrobot.cli import main
from heyrobot.errors import ConfigError, LLMConnectionError
from heyrobot.llm import Message, OpenAIClient
from heyrobot.llm_spec import from_spec

PASSWORD = "pw-4b7e0c9d1a2f3856"
QUERY_KEY = "qk-9f2e6d1c0b7a4385"
SECRETS = (PASSWORD, QUERY_KEY)


class Route(BaseModel):
    action: str


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def _answer(request: httpx.Request) -> httpx.Response:
    if request.url.path.endswith("/models"):
        return httpx.Response(200, json={"data": [{"id": "m"}]})
    if request.content == b"{}":  # the start-up check's probe
        return httpx.Response(400, json={"error": {"message": "'messages' is required"}})
    content = json.dumps({"action": "retune"})
    message = {"role": "assistant", "content": content}
    return httpx.Response(200, json={"choices": [{"message": message, "finish_reason": "stop"}]})


def test_endpoints_keep_the_query_at_the_end() -> None:
    seen: list[httpx.URL] = []

    def reply(request: httpx.Request) -> httpx.Response:
        seen.append(request.url)
        return _answer(request)

    base = f"http://llm.test/v1/?api-version=2024-06-01&api_key={QUERY_KEY}"
    client = OpenAIClient("m", base_url=base, transport=httpx.MockTransport(reply))
    with client:
        client.check()
        client.complete([Message(role="user", text="go")], Route)
    query = f"api-version=2024-06-01&api_key={QUERY_KEY}"
    assert [(url.path, url.query.decode()) for url in seen] == [
        ("/v1/models", query),
        ("/v1/models", query),
        ("/v1/chat/completions", query),
        ("/v1/chat/completions", query),
    ]


def test_user_info_becomes_basic_auth_and_never_shows() -> None:
    seen: list[str] = []

    def reply(request: httpx.Request) -> httpx.Response:
        seen.append(request.headers.get("authorization", ""))
        return _answer(request)

    base = f"http://operator:{PASSWORD}@llm.test/v1?api_key={QUERY_KEY}"
    client = OpenAIClient("m", base_url=base, transport=httpx.MockTransport(reply))
    with client:
        client.complete([Message(role="user", text="go")], Route)
        shown = repr(client)
    assert seen and seen[0].startswith("Basic ")
    assert "***@llm.test/v1?api_key=***" in shown
    assert not [secret for secret in SECRETS if secret in shown]
    assert client.base_url == base  # the accessor gives the real URL back


def test_connection_errors_and_config_errors_mask_the_url() -> None:
    base = f"http://operator:{PASSWORD}@127.0.0.1:{_free_port()}/v1?api_key={QUERY_KEY}"
    with OpenAIClient("m", base_url=base, timeout=2.0, max_retries=0) as client:
        with pytest.raises(LLMConnectionError) as refused:
            client.complete([Message(role="user", text="go")], Route)
    assert "***@127.0.0.1" in str(refused.value)
    for spec in (
        f"openai:m@http://operator:{PASSWORD}@[::1/v1",
        f"openai:m@http://operator:{PASSWORD}@h/v1?api_key={QUERY_KEY} and more",
        f"openai:m@http://h/v1?api_key={QUERY_KEY}#part",
    ):
        with pytest.raises(ConfigError) as bad:
            from_spec(spec)
        assert not [secret for secret in SECRETS if secret in str(bad.value)], bad.value


def test_the_command_line_masks_the_url(capsys: pytest.CaptureFixture[str]) -> None:
    spec = f"openai:m@http://operator:{PASSWORD}@127.0.0.1:{_free_port()}/v1?key={QUERY_KEY}"
    assert main(["demo", "--llm", spec, "--llm-timeout", "2", "--max-time", "1"]) == 1
    captured = capsys.readouterr()
    assert "not usable" in captured.err and "***@127.0.0.1" in captured.err, captured.err
    assert not [secret for secret in SECRETS if secret in captured.err + captured.out]


def test_a_malformed_ipv6_host_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"not a valid URL \(Invalid IPv6 URL\)"):
        from_spec("openai:m@http://[::1/v1")


_URL_PIECES = st.sampled_from(
    ["http://", "https://", "[", "]", "::1", "127.0.0.1", ":", "@", "/", "?", "#", "%", "%zz"]
    + ["v1", "user", "pass", "65536", "0", "-1", "a" * 70, "xn--", "é", " ", "\x00", "&", "="]
)


@settings(max_examples=400, deadline=None)
@given(
    model=st.text(max_size=12),
    url=st.lists(_URL_PIECES | st.text(max_size=4), max_size=10).map("".join),
    raw=st.text(max_size=40),
)
def test_from_spec_builds_a_client_or_raises_config_error(model: str, url: str, raw: str) -> None:
    for spec in (f"openai:{model}@{url}", f"openai:{model}@http://{url}", raw):
        try:
            client: Any = from_spec(spec)
        except ConfigError:
            continue
        client.close()
