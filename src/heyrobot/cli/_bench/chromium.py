"""Headless Chromium driven over the DevTools protocol, for the viewer benchmark and tests.

Chromium is started with ``--remote-debugging-pipe``: the protocol's JSON messages travel
over two pipes (file descriptors 3 and 4 of the browser, each message ended by a NUL byte),
so no port is opened and no WebSocket client is needed. The browser may resolve no name but
127.0.0.1 (``--host-resolver-rules``), renders with SwiftShader (software WebGL) and has
its background networking, sync and component updates off: nothing leaves the machine.
Not library API: the helper of ``heyrobot bench viewer`` and of the web-viewer tests.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
from types import TracebackType
from typing import Any

__all__ = ["BrowserError", "HeadlessChromium", "find_chromium"]

MAX_MESSAGE_BYTES = 256 << 20
"""Longest protocol message read (a screenshot of a large page is a few MB)."""
MAX_REQUESTS = 1000
"""Most request addresses :attr:`HeadlessChromium.requests` keeps."""


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


class BrowserError(RuntimeError):
    """Chromium could not be started or did not answer."""


def find_chromium() -> str | None:
    """The path of a Chromium executable on ``PATH`` (Debian's ``chromium``), or ``None``."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


class HeadlessChromium:
    """One headless Chromium page on ``url``.

    Args:
        url: The page to open (a viewer on 127.0.0.1).
        width: Window width [px].
        height: Window height [px].
        executable: The Chromium binary (default: :func:`find_chromium`).
        timeout_s: How long a protocol call may take [s].

    Raises:
        BrowserError: If there is no Chromium or it does not start.
    """

    def __init__(
        self,
        url: str,
        *,
        width: int = 1280,
        height: int = 800,
        executable: str | None = None,
        timeout_s: float = 60.0,
    ) -> None:
        binary = executable or find_chromium()
        if binary is None:
            raise BrowserError("no Chromium on PATH (Debian: apt-get install chromium)")
        self._timeout = timeout_s
        self._profile = tempfile.TemporaryDirectory(
            prefix="heyrobot-chromium-", ignore_cleanup_errors=True
        )
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        args = [
            binary,
            "--headless=new",
            "--no-sandbox",
            "--no-first-run",
            "--no-default-browser-check",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            "--disable-background-networking",
            "--disable-sync",
            "--disable-component-update",
            "--disable-extensions",
            "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
            f"--window-size={width},{height}",
            "--remote-debugging-pipe",
            f"--user-data-dir={self._profile.name}",
            url,
        ]

        def pipes_as_3_and_4() -> None:  # in the child, before exec
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        try:
            self._process = subprocess.Popen(
                args,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                close_fds=False,
                start_new_session=True,  # its helper processes end with it (close)
                preexec_fn=pipes_as_3_and_4,
            )
        except OSError as exc:
            os.close(self._to_browser)
            os.close(self._from_browser)
            self._profile.cleanup()
            raise BrowserError(f"Chromium did not start: {exc}") from exc
        finally:
            os.close(to_browser_r)
            os.close(from_browser_w)
        self._buffer = b""
        self.requests: list[str] = []
        """The address of every request the page made since :meth:`watch_requests` (at most
        :data:`MAX_REQUESTS`; the browser resolves none but 127.0.0.1, so the others fail)."""
        self._next_id = 0
        self._session: str | None = None
        self.started = time.monotonic()
        """When the browser was started (``time.monotonic()``)."""
        try:
            self._session = self._attach()
        except BaseException:
            self.close()
            raise

    # ---- the protocol ---------------------------------------------------------------------
    def _send(self, method: str, params: dict[str, Any] | None = None) -> int:
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if self._session is not None:
            message["sessionId"] = self._session
        data = json.dumps(message).encode() + b"\0"
        while data:
            written = os.write(self._to_browser, data)
            data = data[written:]
        return self._next_id

    def _receive(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or self._process.poll() is not None:
                raise BrowserError("Chromium did not answer in time (or it exited)")
            ready, _, _ = select.select([self._from_browser], [], [], min(left, 0.5))
            if ready:
                chunk = os.read(self._from_browser, 1 << 20)
                if not chunk:
                    raise BrowserError("Chromium closed its end of the pipe")
                self._buffer += chunk
                if len(self._buffer) > MAX_MESSAGE_BYTES:
                    raise BrowserError("a message from Chromium is too long")
        raw, self._buffer = self._buffer.split(b"\0", 1)
        message: dict[str, Any] = json.loads(raw)
        if (
            message.get("method") == "Network.requestWillBeSent"
            and len(self.requests) < MAX_REQUESTS
        ):
            url = message.get("params", {}).get("request", {}).get("url")
            if isinstance(url, str):
                self.requests.append(url)
        return message

    def call(self, method: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
        """Call a protocol method (on the page once attached) and return its result.

        Raises:
            BrowserError: If Chromium answers with an error or not in time.
        """
        ident = self._send(method, params)
        deadline = time.monotonic() + self._timeout
        while True:
            message = self._receive(deadline)
            if message.get("id") != ident:
                continue  # an event, or the answer of an earlier call
            if "error" in message:
                raise BrowserError(f"{method}: {message['error']}")
            result: dict[str, Any] = message.get("result", {})
            return result

    def _attach(self) -> str:
        deadline = time.monotonic() + self._timeout
        while True:
            targets = self.call("Target.getTargets").get("targetInfos", [])
            pages = [t for t in targets if t.get("type") == "page"]
            if pages:
                break
            if time.monotonic() > deadline:
                raise BrowserError("Chromium opened no page")
            time.sleep(0.1)
        attached = self.call(
            "Target.attachToTarget", {"targetId": pages[0]["targetId"], "flatten": True}
        )
        return str(attached["sessionId"])

    # ---- what the benchmark and the tests use ---------------------------------------------
    def screenshot(self) -> bytes:
        """A PNG of the page as it is drawn now."""
        result = self.call("Page.captureScreenshot", {"format": "png"})
        return base64.b64decode(result["data"])

    def watch_requests(self) -> None:
        """Record in :attr:`requests` the address of every request the page makes from now
        on (reload the page to see those of its start)."""
        self.call("Network.enable")

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page."""
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True})
        return result.get("result", {}).get("value")

    def close(self) -> None:
        """End the browser and remove its profile (safe to call twice)."""
        process = getattr(self, "_process", None)
        if process is not None:
            # The browser and the helper processes it started (renderer, GPU, zygote) share
            # the session started for it: end that group, which holds nothing else.
            for sig, wait in ((signal.SIGTERM, 15.0), (signal.SIGKILL, 15.0)):
                try:
                    os.killpg(process.pid, sig)
                except (ProcessLookupError, PermissionError):
                    break
                try:
                    process.wait(timeout=wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
            if process.poll() is None:
                process.kill()
                process.wait()
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline and _group_alive(process.pid):
                time.sleep(0.05)
        for fd in ("_to_browser", "_from_browser"):
            value = getattr(self, fd, None)
            if value is not None:
                try:
                    os.close(value)
                except OSError:
                    pass
                setattr(self, fd, None)
        self._profile.cleanup()

    def __enter__(self) -> HeadlessChromium:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


# ---- the viewer's state ---------------------------------------------------------------------


def _varint(data: bytes, at: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        if at >= len(data) or shift > 63:
            raise ValueError("truncated varint")
        byte = data[at]
        at += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            return value, at


def _fields(data: bytes) -> list[tuple[int, int | bytes]]:
    """The fields of one protobuf message: ``(number, value)``, a varint or the bytes of a
    length-delimited field (fixed-size fields are skipped)."""
    out: list[tuple[int, int | bytes]] = []
    at = 0
    while at < len(data):
        key, at = _varint(data, at)
        number, kind = key >> 3, key & 7
        if kind == 0:
            value, at = _varint(data, at)
            out.append((number, value))
        elif kind == 2:
            length, at = _varint(data, at)
            if at + length > len(data):
                raise ValueError("truncated field")
            out.append((number, data[at : at + length]))
            at += length
        elif kind == 1:
            at += 8
        elif kind == 5:
            at += 4
        else:
            raise ValueError(f"unknown wire type {kind}")
    return out


def timeline_ranges(state: bytes) -> dict[str, tuple[int, int]]:
    """The loaded range ``(min, max)`` of every timeline in the web viewer's state (the
    bytes of ``window._handle.viewer_state()``, a protobuf message): for each message of
    the form ``{1: {1: name}, 2: kind, 3: {1: min, 2: max}}`` found at any depth."""
    found: dict[str, tuple[int, int]] = {}

    def walk(data: bytes, depth: int) -> None:
        if depth > 12:
            return
        try:
            fields = _fields(data)
        except ValueError:
            return
        named = dict(fields)
        name, kind, span = named.get(1), named.get(2), named.get(3)
        if isinstance(name, bytes) and isinstance(kind, int) and isinstance(span, bytes):
            try:
                inner = dict(_fields(name))
                bounds = dict(_fields(span))
            except ValueError:
                inner, bounds = {}, {}
            label = inner.get(1)
            if isinstance(label, bytes):
                low, high = bounds.get(1, 0), bounds.get(2, 0)
                if isinstance(low, int) and isinstance(high, int):
                    text = label.decode("utf-8", "replace")
                    old = found.get(text)
                    found[text] = (
                        (low, high) if old is None else (min(old[0], low), max(old[1], high))
                    )
        for _, value in fields:
            if isinstance(value, bytes) and len(value) > 1:
                walk(value, depth + 1)

    walk(state, 0)
    return found
