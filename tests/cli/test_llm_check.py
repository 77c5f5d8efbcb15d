"""The start-up check of ``--llm`` against servers that check keys in different places.

Real HTTP on 127.0.0.1: a server that refuses a wrong key on ``GET /models`` with a status
other than 401 (400 "No connected db." and 500 for no key, as a LiteLLM proxy without a
database does), one whose ``GET /models`` accepts any key while ``POST /chat/completions``
checks it (as llama.cpp's server does), one that checks nothing, and one whose chat endpoint
never answers. Each ends in one clear line, never an unexpected ``TypeError``, and names the
request that failed.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, Literal

import pytest

from heyrobot.cli import build_parser, main
from heyrobot.errors import LLMAuthError, LLMHTTPError

RIGHT = "sk-right-5d0c2a7e91b34f68"
WRONG = "sk-wrong-0a9b8c7d6e5f4a3b"

Check = Literal["401", "db400", "open", "hang", "absent"]


@dataclass
class Policy:
    """Where the fake server checks the key, and how it refuses one."""

    models: Check
    chat: Check
    seen: list[tuple[str, str, str]] = field(default_factory=list)
    """(method, path, Authorization header) of every request."""


def _refusal(check: Check, auth: str) -> tuple[int, dict[str, Any]] | None:
    if check == "open" or auth == f"Bearer {RIGHT}":
        return None
    if check == "401":
        return 401, {"error": {"message": "Incorrect API key provided", "code": 401}}
    if check == "db400":  # a LiteLLM proxy with a master key and no database
        if not auth:
            return 500, {"error": "Internal Server Error"}
        return 400, {"error": {"message": "No connected db.", "code": "400"}}
    return None


@contextmanager
def key_server(policy: Policy) -> Iterator[str]:
    release = threading.Event()

    class Handler(BaseHTTPRequestHandler):
        def _reply(self, status: int, body: dict[str, Any]) -> None:
            payload = json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

        def _serve(self, check: Check, answer: tuple[int, dict[str, Any]]) -> None:
            auth = self.headers.get("Authorization", "")
            policy.seen.append((self.command, self.path, auth))
            if check == "absent":
                self._reply(404, {"error": "not found"})
                return
            if check == "hang":
                release.wait(10.0)
                return
            refused = _refusal(check, auth)
            self._reply(*(refused or answer))

        def do_GET(self) -> None:
            self._serve(policy.models, (200, {"object": "list", "data": [{"id": "m"}]}))

        def do_POST(self) -> None:
            length = int(self.headers.get("Content-Length") or 0)
            body = json.loads(self.rfile.read(length) or b"null")
            answer: tuple[int, dict[str, Any]] = (
                (400, {"error": {"message": "'messages' is required"}})
                if not (isinstance(body, dict) and body.get("messages"))
                else (500, {"error": "a completion was requested"})  # never for the check
            )
            self._serve(policy.chat, answer)

        def log_message(self, *args: Any) -> None:
            return

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/v1"
    finally:
        release.set()
        server.shutdown()
        server.server_close()


def _demo(spec: str) -> list[str]:
    return ["demo", "--llm", spec, "--llm-timeout", "3", "--max-time", "1"]


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "unexpected" not in lines[0] and "Traceback" not in err, lines[0]
    return lines[0]


def _open(url: str) -> Any:
    from heyrobot.cli._llm import open_llm

    return open_llm(build_parser().parse_args(_demo(f"openai:m@{url}")))


@pytest.mark.parametrize(
    ("key", "status", "says"),
    [
        (WRONG, 400, "No connected db."),
        (None, 500, "without an API key (OPENAI_API_KEY is not set)"),
    ],
)
def test_a_key_refused_with_any_status_is_one_line_naming_the_models_request(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    key: str | None,
    status: int,
    says: str,
) -> None:
    if key is not None:
        monkeypatch.setenv("OPENAI_API_KEY", key)
    with key_server(Policy(models="db400", chat="db400")) as url:
        assert main(_demo(f"openai:m@{url}")) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert f"GET {url}/models answered HTTP {status}" in line, line
    assert says in line and "not usable" in line
    assert "/chat/completions" not in line
    assert key is None or key not in line


def test_the_error_class_and_its_status_code_survive_the_check(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", WRONG)
    with key_server(Policy(models="db400", chat="db400")) as url:
        with pytest.raises(LLMHTTPError, match="is not usable") as raised:
            _open(url)
    assert raised.value.status_code == 400


@pytest.mark.parametrize("key", [WRONG, None])
def test_a_wrong_key_is_found_at_start_up_where_models_accepts_any_key(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, key: str | None
) -> None:
    if key is not None:
        monkeypatch.setenv("OPENAI_API_KEY", key)
    policy = Policy(models="open", chat="401")
    with key_server(policy) as url:
        assert main(_demo(f"openai:m@{url}")) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert f"POST {url}/chat/completions answered HTTP 401" in line, line
    assert ("refused the key" if key else "wants an API key") in line
    # The probe carries no messages, so no server runs the model for it.
    assert [(method, path) for method, path, _ in policy.seen] == [
        ("GET", "/v1/models"),
        ("GET", "/v1/models"),
        ("POST", "/v1/chat/completions"),
    ]
    assert policy.seen[1][2].startswith("Bearer heyrobot-made-up-key")


def test_the_right_key_passes_where_models_accepts_any_key(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", RIGHT)
    with key_server(Policy(models="open", chat="401")) as url:
        client = _open(url)
        client.close()
    assert "could not verify" not in caplog.text


def test_a_server_that_checks_keys_on_models_gets_no_chat_probe(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", RIGHT)
    policy = Policy(models="db400", chat="db400")
    with key_server(policy) as url:
        _open(url).close()
    assert [method for method, _, _ in policy.seen] == ["GET", "GET"]  # ours, then a made-up key


def test_a_server_without_keys_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", WRONG)  # ignored by a server that checks nothing
    with key_server(Policy(models="open", chat="open")) as url:
        _open(url).close()


def test_a_server_without_a_model_list_still_gets_the_key_checked(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", WRONG)
    policy = Policy(models="absent", chat="401")
    with key_server(policy) as url, pytest.raises(LLMAuthError, match="refused the key"):
        _open(url)
    assert [method for method, _, _ in policy.seen] == ["GET", "POST"]


def test_a_base_url_without_a_chat_endpoint_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    with key_server(Policy(models="open", chat="absent")) as url:
        with pytest.raises(LLMHTTPError, match="must be the API root"):
            _open(url)


def test_a_key_that_cannot_be_verified_is_said_plainly(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    from heyrobot.cli._llm import open_llm

    monkeypatch.setenv("OPENAI_API_KEY", WRONG)
    caplog.set_level(logging.WARNING, logger="heyrobot.llm.openai")
    with key_server(Policy(models="open", chat="hang")) as url:
        args = build_parser().parse_args(["demo", "--llm", f"openai:m@{url}", "--llm-timeout", "1"])
        open_llm(args).close()  # the check ends within its budget and lets the run go on
    assert "could not verify the API key" in caplog.text


@pytest.mark.parametrize(
    "command",
    [
        ["reproduce", "assistants", "--trials", "1"],
        ["reproduce", "navigation", "--runs", "1", "--only", "a"],
        ["reproduce", "tasks", "--runs", "1", "--only", "human"],
        ["bench", "assistants", "--repeats", "1"],
    ],
)
def test_commands_that_build_their_clients_later_check_the_key_first(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Any,
    command: list[str],
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", WRONG)
    policy = Policy(models="db400", chat="db400")
    out = ["--out", str(tmp_path / "out")] if command[0] == "reproduce" else []
    with key_server(policy) as url:
        assert main([*command, "--llm", f"openai:m@{url}", *out]) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert "not usable" in line and f"GET {url}/models answered HTTP 400" in line, line
    assert all(method == "GET" for method, _, _ in policy.seen)  # no query was sent
