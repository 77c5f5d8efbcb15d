"""Fixtures of the command-line tests: ``heyrobot chat`` in a real terminal (tmux), and a
language-model server on loopback that hangs or fails on purpose."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest

HEYROBOT = [sys.executable, "-m", "heyrobot.cli"]


class Terminal:
    """A command running in a detached tmux session of its own (private socket), driven
    by keys and read back with ``capture-pane``: what a user types and sees."""

    def __init__(self, tmux: str, socket: Path, command: list[str], env: dict[str, str]) -> None:
        self._tmux = tmux
        self._socket = str(socket)
        shell = " ".join(_quote(part) for part in command)
        # The pane stays after the command ends, with its exit status, for the checks.
        script = f"{shell}; echo EXIT=$?; sleep 600"
        self._run(
            "new-session",
            "-d",
            "-x",
            "110",
            "-y",
            "40",
            *[item for key, value in env.items() for item in ("-e", f"{key}={value}")],
            "sh",
            "-c",
            script,
        )

    def _run(self, *args: str) -> str:
        result = subprocess.run(
            [self._tmux, "-S", self._socket, *args],
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        )
        return result.stdout

    def keys(self, *keys: str) -> None:
        """Press keys (tmux names: ``Enter``, ``Up``, ``C-c``, ...)."""
        self._run("send-keys", *keys)

    def type(self, text: str, *, enter: bool = True) -> None:
        """Type ``text`` (literally), then Enter."""
        self._run("send-keys", "-l", text)
        if enter:
            self._run("send-keys", "Enter")

    def screen(self) -> list[str]:
        """The lines on the screen now (trailing blanks dropped)."""
        text = self._run("capture-pane", "-p", "-J")
        lines = [line.rstrip() for line in text.splitlines()]
        while lines and not lines[-1]:
            lines.pop()
        return lines

    def wait_for(
        self, check: str | Callable[[list[str]], bool], timeout: float = 60.0
    ) -> list[str]:
        """Wait until the screen shows ``check`` (a text, or a test of the lines)."""
        deadline = time.monotonic() + timeout
        while True:
            lines = self.screen()
            found = any(check in line for line in lines) if isinstance(check, str) else check(lines)
            if found:
                return lines
            if time.monotonic() > deadline:
                shown = "\n".join(lines[-25:])
                raise AssertionError(f"not on the screen: {check!r}; the screen:\n{shown}")
            time.sleep(0.2)

    def prompt(self) -> str:
        """The input line (the last line, starting with the prompt)."""
        lines = self.screen()
        return lines[-1] if lines else ""

    def status(self) -> str:
        """The status line (the one above the input line)."""
        lines = self.screen()
        return lines[-2] if len(lines) >= 2 else ""

    def close(self) -> None:
        subprocess.run(
            [self._tmux, "-S", self._socket, "kill-server"], capture_output=True, timeout=30
        )


def _quote(part: str) -> str:
    return "'" + part.replace("'", "'\\''") + "'"


@pytest.fixture
def chat_terminal(require_tool, tmp_path: Path) -> Iterator[Callable[..., Terminal]]:
    """``chat_terminal(*args, env={})``: ``heyrobot chat ARGS`` in a 110 x 40 terminal."""
    tmux = require_tool("tmux", hint="Debian: apt-get install tmux")
    started: list[Terminal] = []

    def start(*args: str, env: dict[str, str] | None = None) -> Terminal:
        base = {k: v for k, v in os.environ.items() if not k.startswith("OPENAI_")}
        variables = {
            "TERM": "xterm-256color",
            "PATH": base.get("PATH", ""),
            "HOME": str(tmp_path),
            "PYTHONPATH": base.get("PYTHONPATH", ""),
            **(env or {}),
        }
        terminal = Terminal(
            tmux, tmp_path / f"tmux-{len(started)}.sock", [*HEYROBOT, "chat", *args], variables
        )
        started.append(terminal)
        return terminal

    yield start
    for terminal in started:
        terminal.close()


@dataclass
class ModelServer:
    """A loopback OpenAI-compatible server whose completions hang or fail."""

    url: str
    requests: list[str] = field(default_factory=list)
    release: threading.Event = field(default_factory=threading.Event)

    @property
    def spec(self) -> str:
        return f"openai:m@{self.url}"


@pytest.fixture
def model_server() -> Iterator[Callable[[str], ModelServer]]:
    """``model_server("hang" | "fail")``: completions wait until the test ends, or are
    refused with HTTP 500 (after 1.5 s). The start-up check's calls are answered."""
    servers: list[tuple[ThreadingHTTPServer, ModelServer]] = []

    def start(mode: str) -> ModelServer:
        holder: list[ModelServer] = []

        class Handler(BaseHTTPRequestHandler):
            def _reply(self, status: int, body: dict[str, Any]) -> None:
                payload = json.dumps(body).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(payload)))
                self.end_headers()
                self.wfile.write(payload)

            def do_GET(self) -> None:
                self._reply(200, {"object": "list", "data": [{"id": "m"}]})

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length") or 0)
                body = json.loads(self.rfile.read(length) or b"null")
                if not (isinstance(body, dict) and body.get("messages")):
                    # The start-up check asks with no messages: the key is fine.
                    self._reply(400, {"error": {"message": "'messages' is required"}})
                    return
                server = holder[0]
                server.requests.append(self.path)
                if mode == "hang":
                    server.release.wait(120.0)
                    return
                server.release.wait(1.5)
                self._reply(500, {"error": {"message": "the model is down"}})

            def log_message(self, *args: Any) -> None:
                return

        http = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        http.daemon_threads = True
        info = ModelServer(url=f"http://127.0.0.1:{http.server_address[1]}/v1")
        holder.append(info)
        threading.Thread(target=http.serve_forever, daemon=True).start()
        servers.append((http, info))
        return info

    yield start
    for http, info in servers:
        info.release.set()
        http.shutdown()
        http.server_close()
