"""``--llm`` against a real LiteLLM proxy on 127.0.0.1, with a wrong, a missing and the right key.

The proxy (``litellm[proxy]``, installed in a virtual environment of its own by ``.ci/run``
and named by ``HEYROBOT_TEST_LITELLM``, or found on ``PATH``) runs with a master key and no
database, its telemetry vetoed, its model cost map read from the package (no download) and
every proxy variable pointing at a closed loopback port. Behind it is no real model: one
deployment points at a fake upstream on 127.0.0.1 in this process. Nothing leaves the
machine.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import httpx
import pytest

from heyrobot.cli import build_parser, main

pytestmark = pytest.mark.slow

MASTER_KEY = "sk-litellm-master-6b1f0d3e9a2c4857"
LITELLM_ENV = "HEYROBOT_TEST_LITELLM"
START_TIMEOUT_S = 120.0


def _litellm() -> str:
    path = os.environ.get(LITELLM_ENV) or shutil.which("litellm")
    if path:
        return path
    reason = (
        f"no LiteLLM proxy: pip install 'litellm[proxy]' in a virtual environment and set "
        f"{LITELLM_ENV} to its litellm executable (.ci/run does)"
    )
    if os.environ.get("CI"):
        pytest.fail(reason)  # CI installs it: missing there is a broken set-up, not a skip
    pytest.skip(reason)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


class Upstream(BaseHTTPRequestHandler):
    """The fake model behind the proxy; the checks must never reach its completions."""

    completions = 0

    def _reply(self, body: dict[str, Any]) -> None:
        payload = json.dumps(body).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)

    def do_GET(self) -> None:
        self._reply({"object": "list", "data": [{"id": "fake", "object": "model"}]})

    def do_POST(self) -> None:
        self.rfile.read(int(self.headers.get("Content-Length") or 0))
        Upstream.completions += 1
        message = {"role": "assistant", "content": "{}"}
        self._reply(
            {
                "id": "fake",
                "object": "chat.completion",
                "created": 0,
                "model": "fake",
                "choices": [{"index": 0, "message": message, "finish_reason": "stop"}],
                "usage": {"prompt_tokens": 1, "completion_tokens": 1, "total_tokens": 2},
            }
        )

    def log_message(self, *args: Any) -> None:
        return


@pytest.fixture(scope="module")
def proxy(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    executable = _litellm()
    upstream = ThreadingHTTPServer(("127.0.0.1", 0), Upstream)
    threading.Thread(target=upstream.serve_forever, daemon=True).start()
    folder = tmp_path_factory.mktemp("litellm")
    config = folder / "config.yaml"
    config.write_text(
        "model_list:\n"
        "  - model_name: m\n"
        "    litellm_params:\n"
        "      model: openai/fake\n"
        f"      api_base: http://127.0.0.1:{upstream.server_address[1]}/v1\n"
        "      api_key: upstream-key\n"
        "general_settings:\n"
        f"  master_key: {MASTER_KEY}\n"
    )
    port = _free_port()
    env = {
        key: value
        for key, value in os.environ.items()
        if not key.startswith(("OPENAI_", "LITELLM_", "DATABASE_"))
    }
    env.update(
        LITELLM_TELEMETRY_DISABLED="true",
        LITELLM_LOCAL_MODEL_COST_MAP="True",
        HTTP_PROXY="http://127.0.0.1:9",
        HTTPS_PROXY="http://127.0.0.1:9",
        ALL_PROXY="http://127.0.0.1:9",
        NO_PROXY="127.0.0.1,localhost",
    )
    log = (folder / "proxy.log").open("wb")
    process = subprocess.Popen(
        [executable, "--config", str(config), "--host", "127.0.0.1", "--port", str(port)],
        cwd=folder,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        _wait_until_up(process, base, folder / "proxy.log")
        yield f"{base}/v1"
    finally:
        process.terminate()
        try:
            process.wait(timeout=15.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        log.close()
        upstream.shutdown()
        upstream.server_close()


def _wait_until_up(process: subprocess.Popen[bytes], base: str, log: Path) -> None:
    end = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < end:
        if process.poll() is not None:
            tail = log.read_text(errors="replace")[-2000:]
            pytest.fail(f"the LiteLLM proxy exited ({process.returncode}):\n{tail}")
        try:
            if httpx.get(f"{base}/health/liveliness", timeout=2.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.5)
    pytest.fail(f"the LiteLLM proxy did not start within {START_TIMEOUT_S} s")


def _demo(spec: str) -> list[str]:
    return ["demo", "--llm", spec, "--llm-timeout", "5", "--max-time", "1"]


@pytest.mark.parametrize("key", ["sk-wrong-key-1234", None])
def test_a_wrong_or_missing_key_is_one_line_before_the_robot_starts(
    proxy: str,
    key: str | None,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    if key is not None:
        monkeypatch.setenv("OPENAI_API_KEY", key)
    completions = Upstream.completions
    assert main(_demo(f"openai:m@{proxy}")) == 1
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    line = lines[0]
    assert "unexpected" not in line and "TypeError" not in line, line
    assert f"GET {proxy}/models answered HTTP" in line and "not usable" in line, line
    assert "check the key" in line
    assert "heyrobot demo:" not in captured.out  # the robot never started
    assert Upstream.completions == completions  # no model ran for the check


def test_the_right_key_passes_the_check_without_running_the_model(
    proxy: str, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    from heyrobot.cli._llm import open_llm

    monkeypatch.setenv("OPENAI_API_KEY", MASTER_KEY)
    completions = Upstream.completions
    client = open_llm(build_parser().parse_args(_demo(f"openai:m@{proxy}")))
    client.close()
    assert Upstream.completions == completions
    assert "could not verify" not in caplog.text
