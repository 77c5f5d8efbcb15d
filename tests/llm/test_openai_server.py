"""OpenAIClient against a real HTTP server on 127.0.0.1 speaking the chat-completions format."""

from __future__ import annotations

import email.utils
import json
import random
import socket
import threading
import time
from collections.abc import Callable, Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, Literal

import pytest
from pydantic import BaseModel

from heyrobot.errors import (
    LLMConnectionError,
    LLMError,
    LLMInvalidResponse,
    LLMRateLimited,
    LLMRefusal,
    LLMTimeout,
)
from heyrobot.llm import Message, OpenAIClient
from heyrobot.llm_spec import from_spec

ChatAnswer = Callable[..., dict[str, Any]]
USER = [Message(role="user", text="follow the closest human")]


class Route(BaseModel):
    """What to do with a query."""

    action: Literal["new_cost", "perceive", "retune"]
    reason: str


Fault = tuple[Any, ...]


class FakeOpenAI(ThreadingHTTPServer):
    """A chat-completions server whose answers come from a queue of faults and answers."""

    daemon_threads = True

    def __init__(self) -> None:
        super().__init__(("127.0.0.1", 0), _Handler)
        self.script: list[Fault] = []
        self.bodies: list[dict[str, Any]] = []
        self.release = threading.Event()
        self.lock = threading.Lock()

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}/v1"

    def handle_error(self, request: Any, client_address: Any) -> None:
        # A client that gave up closes its socket; writing the late answer then fails.
        return

    def next_fault(self) -> Fault:
        with self.lock:
            return self.script.pop(0) if self.script else ("error", 500, {}, b"unscripted")


class _Handler(BaseHTTPRequestHandler):
    server: FakeOpenAI
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # silence stderr
        return

    def do_POST(self) -> None:
        length = int(self.headers.get("Content-Length", "0"))
        body = json.loads(self.rfile.read(length))
        if self.path != "/v1/chat/completions":
            self._send(404, {}, b'{"error": {"message": "not found"}}')
            return
        with self.server.lock:
            self.server.bodies.append(body)
        kind, *args = self.server.next_fault()
        if kind == "answer":
            (payload,) = args
            self._send(200, {}, json.dumps(payload).encode())
        elif kind == "error":
            status, headers, raw = args
            self._send(status, headers, raw)
        elif kind == "sleep":  # stall before any byte of the answer
            seconds, payload = args
            self.server.release.wait(seconds)
            self._send(200, {}, json.dumps(payload).encode())
        elif kind == "stall_body":  # (after a delay) headers and half the body, then silence
            seconds, payload, *delay = args
            self.server.release.wait(delay[0] if delay else 0.0)
            raw = json.dumps(payload).encode()
            self._head(200, {"Content-Length": str(len(raw))})
            self.wfile.write(raw[: len(raw) // 2])
            self.wfile.flush()
            self.server.release.wait(seconds)
            self.close_connection = True
        elif kind == "drop":  # headers and part of the body, then the connection closes
            (payload,) = args
            raw = json.dumps(payload).encode()
            self._head(200, {"Content-Length": str(len(raw))})
            self.wfile.write(raw[:20])
            self.wfile.flush()
            self.connection.shutdown(socket.SHUT_RDWR)
            self.close_connection = True
        elif kind == "close_delimited":  # no Content-Length: the body ends when the socket does
            (payload,) = args
            raw = json.dumps(payload).encode()
            self._head(200, {"Connection": "close"})
            self.wfile.write(raw[: len(raw) // 2])
            self.wfile.flush()
            self.connection.shutdown(socket.SHUT_RDWR)
            self.close_connection = True
        elif kind == "chunked":
            (payload,) = args
            raw = json.dumps(payload).encode()
            self._head(200, {"Transfer-Encoding": "chunked"})
            for start in range(0, len(raw), 16):
                piece = raw[start : start + 16]
                self.wfile.write(b"%x\r\n%s\r\n" % (len(piece), piece))
            self.wfile.write(b"0\r\n\r\n")
        elif kind == "hangup":  # close without answering at all
            self.connection.shutdown(socket.SHUT_RDWR)
            self.close_connection = True
        else:  # pragma: no cover - a broken test script
            raise AssertionError(f"unknown fault {kind!r}")

    def _head(self, status: int, headers: dict[str, str]) -> None:
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        for key, value in headers.items():
            self.send_header(key, value)
        self.end_headers()

    def _send(self, status: int, headers: dict[str, str], raw: bytes) -> None:
        self._head(status, {"Content-Length": str(len(raw)), **headers})
        self.wfile.write(raw)


@pytest.fixture
def server() -> Iterator[FakeOpenAI]:
    fake = FakeOpenAI()
    thread = threading.Thread(target=fake.serve_forever, kwargs={"poll_interval": 0.05})
    thread.start()
    try:
        yield fake
    finally:
        fake.release.set()
        fake.shutdown()
        fake.server_close()
        thread.join(timeout=5)


def make_client(server: FakeOpenAI, **options: Any) -> OpenAIClient:
    settings: dict[str, Any] = {
        "base_url": server.base_url,
        "timeout": 3.0,
        "backoff_base_s": 0.01,
        "max_backoff_s": 0.05,
    }
    settings.update(options)
    return OpenAIClient("llama3.1:8b", **settings)


def test_round_trip_with_an_image(server: FakeOpenAI, chat_answer: ChatAnswer, png: bytes) -> None:
    answer = json.dumps({"action": "perceive", "reason": "look"})
    server.script = [("answer", chat_answer(answer))]
    with make_client(server) as client:
        messages = [Message(role="user", text="what is ahead?", images=(png,))]
        route = client.complete(messages, Route)
    assert route == Route(action="perceive", reason="look")
    (body,) = server.bodies
    assert body["model"] == "llama3.1:8b"
    assert body["messages"][0]["content"][1]["image_url"]["url"].startswith(
        "data:image/png;base64,"
    )
    assert client.calls[0].prompt_tokens == 42


def test_from_spec_reaches_the_server(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    server.script = [("answer", chat_answer(json.dumps({"action": "retune", "reason": "r"})))]
    client = from_spec(f"openai:llama3.1:8b@{server.base_url}")
    assert isinstance(client, OpenAIClient)
    with client:
        assert client.complete(USER, Route).action == "retune"


def test_rate_limit_then_success(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    ok = json.dumps({"action": "retune", "reason": "r"})
    server.script = [
        ("error", 429, {"Retry-After": "0.2"}, b'{"error": {"message": "rate limited"}}'),
        ("error", 503, {}, b"busy"),
        ("answer", chat_answer(ok)),
    ]
    started = time.monotonic()
    with make_client(server) as client:
        client.complete(USER, Route)
    assert time.monotonic() - started >= 0.2
    assert client.calls[0].attempts == 3


def test_rate_limit_forever(server: FakeOpenAI) -> None:
    server.script = [("error", 429, {"retry-after-ms": "10"}, b"{}")] * 3
    with make_client(server) as client, pytest.raises(LLMRateLimited):
        client.complete(USER, Route)
    assert len(server.bodies) == 3


def test_refusal_over_the_wire(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    server.script = [("answer", chat_answer(None, refusal="No."))]
    with make_client(server) as client, pytest.raises(LLMRefusal):
        client.complete(USER, Route)


@pytest.mark.parametrize("fault", ["sleep", "stall_body"])
def test_a_stalled_server_ends_in_timeout_within_the_budget(
    server: FakeOpenAI, chat_answer: ChatAnswer, fault: str
) -> None:
    server.script = [(fault, 30.0, chat_answer())]
    started = time.monotonic()
    with make_client(server, timeout=0.8) as client, pytest.raises(LLMTimeout):
        client.complete(USER, Route)
    elapsed = time.monotonic() - started
    assert 0.75 <= elapsed < 1.4
    assert client.calls[0].error == "LLMTimeout"


def test_slow_server_after_the_headers_still_ends_in_time(
    server: FakeOpenAI, chat_answer: ChatAnswer
) -> None:
    # Most of the budget passes before the headers; then the body stalls. A per-read timeout
    # alone would end this at 0.7 + 0.8 s; the budget is 0.8 s in total.
    server.script = [("stall_body", 30.0, chat_answer(), 0.7)]
    started = time.monotonic()
    with make_client(server, timeout=0.8) as client, pytest.raises(LLMTimeout):
        client.complete(USER, Route)
    assert time.monotonic() - started < 1.25


def test_attempt_timeout_retries_a_stalled_attempt(
    server: FakeOpenAI, chat_answer: ChatAnswer
) -> None:
    ok = json.dumps({"action": "new_cost", "reason": "r"})
    server.script = [("sleep", 30.0, chat_answer()), ("answer", chat_answer(ok))]
    started = time.monotonic()
    with make_client(server, timeout=3.0, attempt_timeout=0.4) as client:
        assert client.complete(USER, Route).action == "new_cost"
    assert 0.4 <= time.monotonic() - started < 2.0
    assert client.calls[0].attempts == 2


@pytest.mark.parametrize("fault", ["drop", "hangup"])
def test_connection_dropped_mid_answer_is_retried(
    server: FakeOpenAI, chat_answer: ChatAnswer, fault: str
) -> None:
    ok = json.dumps({"action": "retune", "reason": "r"})
    server.script = [(fault, chat_answer()) if fault == "drop" else (fault,)]
    server.script.append(("answer", chat_answer(ok)))
    with make_client(server) as client:
        assert client.complete(USER, Route).action == "retune"
    assert client.calls[0].attempts == 2


def test_connection_dropped_every_time(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    server.script = [("drop", chat_answer())] * 3
    with make_client(server) as client, pytest.raises(LLMConnectionError):
        client.complete(USER, Route)
    assert len(server.bodies) == 3


def test_nobody_listening_is_a_connection_error() -> None:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    client = OpenAIClient(
        "m", base_url=f"http://127.0.0.1:{port}/v1", timeout=2.0, backoff_base_s=0.01
    )
    started = time.monotonic()
    with client, pytest.raises(LLMConnectionError):
        client.complete(USER, Route)
    assert time.monotonic() - started < 1.5
    assert client.calls[0].attempts == 3


def test_chunked_answer(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    server.script = [("chunked", chat_answer(json.dumps({"action": "retune", "reason": "r"})))]
    with make_client(server) as client:
        assert client.complete(USER, Route).reason == "r"


def test_close_delimited_body_cut_off(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    ok = json.dumps({"action": "retune", "reason": "r"})
    server.script = [("close_delimited", chat_answer()), ("answer", chat_answer(ok))]
    with make_client(server) as client:
        assert client.complete(USER, Route).action == "retune"
    server.script = [("close_delimited", chat_answer())] * 2
    with make_client(server, max_retries=1) as client, pytest.raises(LLMConnectionError):
        client.complete(USER, Route)


def test_retry_after_http_date(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    ok = json.dumps({"action": "retune", "reason": "r"})
    target = int(time.time()) + 2  # HTTP dates have one-second resolution: wait in (1, 2] s
    date = email.utils.formatdate(target, usegmt=True)
    server.script = [("error", 503, {"Retry-After": date}, b""), ("answer", chat_answer(ok))]
    started = time.monotonic()
    with make_client(server) as client:
        client.complete(USER, Route)
    assert time.monotonic() - started >= 0.95


def test_malformed_content_is_not_retried(server: FakeOpenAI, chat_answer: ChatAnswer) -> None:
    server.script = [("answer", chat_answer('{"action": "retune", "reason": '))]
    with make_client(server) as client, pytest.raises(LLMInvalidResponse) as info:
        client.complete(USER, Route)
    assert info.value.raw_text == '{"action": "retune", "reason": '
    assert len(server.bodies) == 1


def test_the_client_recovers_after_a_cut_connection(
    server: FakeOpenAI, chat_answer: ChatAnswer
) -> None:
    ok = json.dumps({"action": "perceive", "reason": "r"})
    server.script = [("stall_body", 30.0, chat_answer()), ("answer", chat_answer(ok))]
    with make_client(server, timeout=0.5) as client:
        with pytest.raises(LLMTimeout):
            client.complete(USER, Route)
        assert client.complete(USER, Route).action == "perceive"
    assert [stats.error for stats in client.calls] == ["LLMTimeout", None]


def test_random_fault_sequences_end_within_the_budget(
    server: FakeOpenAI, chat_answer: ChatAnswer
) -> None:
    ok = chat_answer(json.dumps({"action": "retune", "reason": "r"}))
    faults: list[Fault] = [
        ("answer", ok),
        ("error", 429, {"Retry-After": "0.1"}, b'{"error": {"message": "slow down"}}'),
        ("error", 500, {}, b"<html>oops</html>"),
        ("error", 503, {"retry-after-ms": "30"}, b""),
        ("answer", chat_answer("{not json")),
        ("answer", chat_answer(None, refusal="no")),
        ("answer", chat_answer('{"action": "re', finish_reason="length")),
        ("sleep", 30.0, ok),
        ("stall_body", 30.0, ok, 0.2),
        ("drop", ok),
        ("hangup",),
        ("close_delimited", ok),
    ]
    rng = random.Random(5)
    budget = 0.5
    outcomes: set[str] = set()
    with make_client(server, timeout=budget, backoff_base_s=0.02, max_backoff_s=0.1) as client:
        for _ in range(24):
            server.script = [rng.choice(faults) for _ in range(3)]
            started = time.monotonic()
            try:
                client.complete(USER, Route)
                outcomes.add("ok")
            except LLMError as exc:
                outcomes.add(type(exc).__name__)
            assert time.monotonic() - started < budget + 0.3
    assert {"ok", "LLMTimeout"} <= outcomes and len(outcomes) >= 4
    assert len(client.calls) == 24
