"""OpenAIClient against a hostile chat-completions server on 127.0.0.1.

The server speaks raw HTTP over a socket, so it can do what a well-behaved HTTP library never
does: trickle its status line and headers one byte at a time, drain the request slowly, send
a gzip bomb, lie about the body's length, echo the API key everywhere. Every call must end
within its budget, in bounded memory, with a ``HeyRobotError`` that does not show the key.
"""

from __future__ import annotations

import base64
import gzip
import json
import logging
import socket
import struct
import threading
import time
import traceback
import tracemalloc
import zlib
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from heyrobot.errors import (
    HeyRobotError,
    LLMConnectionError,
    LLMError,
    LLMInvalidResponse,
    LLMTimeout,
)
from heyrobot.llm import Message, OpenAIClient

USER = [Message(role="user", text="follow the closest human")]
KEY = "sk-planted-5f1c0e9a7d3b42c8a6e1f0b9d2c4a7e3"


class Route(BaseModel):
    """What to do with a query."""

    action: str
    reason: str


GOOD = json.dumps({"action": "retune", "reason": "slower"})

Handler = Callable[["RawServer", socket.socket], None]


class RawServer:
    """A TCP server on 127.0.0.1 whose connections are handled by a test function."""

    def __init__(self, handler: Handler) -> None:
        self.handler = handler
        self.stopped = threading.Event()
        self.requests: list[bytes] = []
        self._listener = socket.socket()
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind(("127.0.0.1", 0))
        self._listener.listen(16)
        self._threads: list[threading.Thread] = []
        self._acceptor = threading.Thread(target=self._accept, daemon=True)
        self._acceptor.start()

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self._listener.getsockname()[1]}/v1"

    def _accept(self) -> None:
        while not self.stopped.is_set():
            try:
                conn, _ = self._listener.accept()
            except OSError:
                return
            thread = threading.Thread(target=self._serve, args=(conn,), daemon=True)
            self._threads.append(thread)
            thread.start()

    def _serve(self, conn: socket.socket) -> None:
        with conn:
            try:
                self.handler(self, conn)
            except OSError:  # the client gave up and closed its end
                pass

    def read_request(self, conn: socket.socket) -> bytes:
        """Read one request; return its head (the body is read and dropped)."""
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = conn.recv(65536)
            if not chunk:
                return data
            data += chunk
        head, _, body = data.partition(b"\r\n\r\n")
        length = 0
        for line in head.split(b"\r\n")[1:]:
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                length = int(value)
        while len(body) < length:
            chunk = conn.recv(65536)
            if not chunk:
                break
            body += chunk
        self.requests.append(head)
        return head

    def trickle(self, conn: socket.socket, data: bytes, pause_s: float) -> None:
        for index in range(len(data)):
            if self.stopped.is_set():
                return
            conn.sendall(data[index : index + 1])
            time.sleep(pause_s)

    def close(self) -> None:
        self.stopped.set()
        self._listener.close()
        for thread in self._threads:
            thread.join(timeout=5)


@pytest.fixture
def serve() -> Iterator[Callable[[Handler], RawServer]]:
    servers: list[RawServer] = []

    def start(handler: Handler) -> RawServer:
        server = RawServer(handler)
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.close()


def envelope(content: str | None = GOOD, **message: Any) -> dict[str, Any]:
    return {
        "model": "fake",
        "choices": [
            {
                "message": {"role": "assistant", "content": content, **message},
                "finish_reason": "stop",
            }
        ],
        "usage": {"prompt_tokens": 1, "completion_tokens": 1},
    }


def http_response(
    body: bytes,
    *,
    status: str = "200 OK",
    headers: dict[str, str] | None = None,
    length: bool = True,
) -> bytes:
    lines = [f"HTTP/1.1 {status}", "Content-Type: application/json"]
    if length:
        lines.append(f"Content-Length: {len(body)}")
    lines.extend(f"{key}: {value}" for key, value in (headers or {}).items())
    return ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body


def make_client(server: RawServer, **options: Any) -> OpenAIClient:
    settings: dict[str, Any] = {
        "base_url": server.base_url,
        "timeout": 1.0,
        "max_retries": 0,
        "backoff_base_s": 0.01,
        "max_backoff_s": 0.05,
    }
    settings.update(options)
    return OpenAIClient("fake", **settings)


def run_bounded(call: Callable[[], object], seconds: float) -> tuple[float, BaseException | None]:
    """Run ``call`` in a daemon thread; fail (instead of hanging) after ``seconds``."""
    outcome: dict[str, Any] = {}

    def run() -> None:
        started = time.monotonic()
        try:
            call()
        except BaseException as exc:
            outcome["error"] = exc
        outcome["elapsed"] = time.monotonic() - started

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(seconds)
    if worker.is_alive():
        pytest.fail(f"the call was still running after {seconds} s")
    return outcome["elapsed"], outcome.get("error")


# -- the time budget is total wall time ------------------------------------------------------


def test_a_server_trickling_its_headers_cannot_stretch_the_budget(
    serve: Callable[[Handler], RawServer],
) -> None:
    # Before, each byte reset httpx's per-read timeout: a 2 s call stayed alive 37.6 s.
    padding = "".join(f"X-Pad-{i}: {'y' * 20}\r\n" for i in range(200))
    head = f"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n{padding}".encode()

    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        server.trickle(conn, head, 0.02)

    client = make_client(serve(handler), timeout=1.0)
    with client:
        elapsed, error = run_bounded(lambda: client.complete(USER, Route), 30.0)
    assert isinstance(error, LLMTimeout)
    assert elapsed < 2.0
    assert client.calls[0].error == "LLMTimeout"


def test_a_server_trickling_its_status_line_with_retries_left(
    serve: Callable[[Handler], RawServer],
) -> None:
    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        server.trickle(conn, b"HTTP/1.1 200 OK" + b" " * 5000, 0.02)

    client = make_client(serve(handler), timeout=1.5, attempt_timeout=0.5, max_retries=5)
    with client:
        elapsed, error = run_bounded(lambda: client.complete(USER, Route), 30.0)
    assert isinstance(error, LLMTimeout)
    assert elapsed < 2.5
    assert client.calls[0].attempts >= 2  # each attempt ended by its own deadline


def test_a_server_trickling_its_body_ends_in_time(serve: Callable[[Handler], RawServer]) -> None:
    body = json.dumps(envelope()).encode()

    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(http_response(b"", length=False).replace(b"\r\n\r\n", b"\r\n"))
        conn.sendall(f"Content-Length: {len(body)}\r\n\r\n".encode())
        server.trickle(conn, body, 0.05)

    client = make_client(serve(handler), timeout=1.0)
    with client:
        elapsed, error = run_bounded(lambda: client.complete(USER, Route), 30.0)
    assert isinstance(error, LLMTimeout)
    assert elapsed < 2.0


def test_a_server_that_drains_the_request_slowly_cannot_stretch_the_budget(
    serve: Callable[[Handler], RawServer],
) -> None:
    # A large request and a server that reads a little at a time: each send() makes progress,
    # so a per-operation timeout alone would never fire.
    def handler(server: RawServer, conn: socket.socket) -> None:
        conn.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        while not server.stopped.is_set():
            if not conn.recv(512):
                return
            time.sleep(0.005)

    client = make_client(serve(handler), timeout=1.0)
    big = [Message(role="user", text="x" * (16 * 1024 * 1024))]
    with client:
        elapsed, error = run_bounded(lambda: client.complete(big, Route), 60.0)
    assert isinstance(error, LLMTimeout)
    assert elapsed < 2.5


def test_nobody_answering_at_all_ends_in_time(serve: Callable[[Handler], RawServer]) -> None:
    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        server.stopped.wait(30.0)

    client = make_client(serve(handler), timeout=0.8)
    with client:
        elapsed, error = run_bounded(lambda: client.complete(USER, Route), 30.0)
    assert isinstance(error, LLMTimeout)
    assert 0.7 <= elapsed < 1.6


def test_the_connection_is_reused_and_a_good_answer_still_arrives(
    serve: Callable[[Handler], RawServer],
) -> None:
    body = json.dumps(envelope()).encode()

    def handler(server: RawServer, conn: socket.socket) -> None:
        while not server.stopped.is_set() and server.read_request(conn):
            conn.sendall(http_response(body))

    server = serve(handler)
    with make_client(server, timeout=2.0) as client:
        for _ in range(3):
            assert client.complete(USER, Route).action == "retune"
    assert len(server.requests) == 3


# -- memory: the decoded body is capped while it streams -------------------------------------


def gzip_bomb(decoded_mib: int) -> bytes:
    """A valid gzip stream of ``decoded_mib`` MiB of zeros, made in milliseconds."""
    block = b"\0" * (1 << 20)
    packer = zlib.compressobj(9, zlib.DEFLATED, -zlib.MAX_WBITS)
    first = packer.compress(block) + packer.flush(zlib.Z_SYNC_FLUSH)
    steady = packer.compress(block) + packer.flush(zlib.Z_SYNC_FLUSH)
    assert packer.compress(block) + packer.flush(zlib.Z_SYNC_FLUSH) == steady
    crc = 0
    for _ in range(decoded_mib):
        crc = zlib.crc32(block, crc)
    header = b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\xff"
    trailer = struct.pack("<II", crc, (decoded_mib << 20) & 0xFFFFFFFF)
    return header + first + steady * (decoded_mib - 1) + packer.flush() + trailer


def peak_memory_of(call: Callable[[], object]) -> tuple[int, BaseException | None]:
    error: BaseException | None = None
    tracemalloc.start()
    try:
        call()
    except BaseException as exc:
        error = exc
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    return peak, error


def test_a_gzip_bomb_is_cut_off_in_bounded_memory(serve: Callable[[Handler], RawServer]) -> None:
    bomb = gzip_bomb(256)  # about 260 KB on the wire, 256 MiB decoded
    assert len(bomb) < 300_000

    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(http_response(bomb, headers={"Content-Encoding": "gzip"}))

    client = make_client(serve(handler), timeout=20.0)
    with client:
        peak, error = peak_memory_of(lambda: client.complete(USER, Route))
    assert isinstance(error, LLMInvalidResponse)
    assert "reading stopped" in str(error)
    assert peak < 32 * 1024 * 1024  # the cap is 1 MiB; before, the whole 256 MiB was held


def test_a_double_gzip_bomb_is_cut_off_too(serve: Callable[[Handler], RawServer]) -> None:
    bomb = gzip.compress(gzip_bomb(256))

    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(http_response(bomb, headers={"Content-Encoding": "gzip, gzip"}))

    client = make_client(serve(handler), timeout=20.0)
    with client:
        peak, error = peak_memory_of(lambda: client.complete(USER, Route))
    assert isinstance(error, LLMInvalidResponse)
    assert peak < 32 * 1024 * 1024


def test_a_declared_oversized_body_is_rejected_before_reading(
    serve: Callable[[Handler], RawServer],
) -> None:
    # A valid answer of 20 MB: it used to be read whole (300 MB bodies were accepted).
    body = json.dumps(envelope(json.dumps({"action": "a", "reason": "x" * 20_000_000}))).encode()

    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(http_response(body))

    client = make_client(serve(handler), timeout=20.0)
    with client:
        peak, error = peak_memory_of(lambda: client.complete(USER, Route))
    assert isinstance(error, LLMInvalidResponse)
    assert peak < 32 * 1024 * 1024


def test_an_oversized_chunked_body_is_cut_off(serve: Callable[[Handler], RawServer]) -> None:
    piece = b"x" * 65536

    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(
            b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n"
            b"Transfer-Encoding: chunked\r\n\r\n"
        )
        for _ in range(200):  # 13 MB, never announced
            if server.stopped.is_set():
                return
            conn.sendall(b"%x\r\n%s\r\n" % (len(piece), piece))
        conn.sendall(b"0\r\n\r\n")

    client = make_client(serve(handler), timeout=20.0)
    with client:
        peak, error = peak_memory_of(lambda: client.complete(USER, Route))
    assert isinstance(error, LLMInvalidResponse)
    assert peak < 32 * 1024 * 1024


@pytest.mark.parametrize(
    ("encoding", "encode"),
    [
        ("gzip", gzip.compress),
        ("gzip, gzip", lambda data: gzip.compress(gzip.compress(data))),
        ("deflate", zlib.compress),
        ("deflate", lambda data: zlib.compress(data)[2:-4]),  # raw deflate, no zlib wrapper
        ("identity", lambda data: data),
    ],
)
def test_compressed_answers_are_decoded(
    serve: Callable[[Handler], RawServer], encoding: str, encode: Callable[[bytes], bytes]
) -> None:
    body = encode(json.dumps(envelope()).encode())

    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(http_response(body, headers={"Content-Encoding": encoding}))

    with make_client(serve(handler)) as client:
        assert client.complete(USER, Route).action == "retune"


def test_an_unknown_encoding_is_a_connection_error(serve: Callable[[Handler], RawServer]) -> None:
    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(http_response(b"\x00\x01\x02", headers={"Content-Encoding": "br"}))

    with make_client(serve(handler)) as client, pytest.raises(LLMConnectionError, match="br"):
        client.complete(USER, Route)


# -- only HeyRobotError leaves complete() ----------------------------------------------------

HOSTILE_BODIES: list[tuple[str, bytes]] = [
    ("200 OK", b"[" * 100_000 + b"]" * 100_000),  # was a raw RecursionError
    (
        "200 OK",
        json.dumps({"choices": [{"message": {"content": GOOD}}]}).encode()[:-1] + b"[" * 50_000,
    ),
    ("200 OK", b'{"choices": [{"message": {"content": "x"}}], "usage": ' + b"9" * 5000 + b"}"),
    ("200 OK", b'{"choices": NaN}'),
    ("200 OK", json.dumps(envelope('{"action": ' + "[" * 5000 + "]" * 5000 + "}")).encode()),
    ("200 OK", json.dumps(envelope('{"action": ' + "7" * 5000 + "}")).encode()),
    ("200 OK", json.dumps(envelope("```" + " " * 4000)).encode()),
    ("200 OK", json.dumps(envelope([{"text": 5}, {"text": None}, 3, "x"])).encode()),  # type: ignore[arg-type]
    ("200 OK", json.dumps(envelope(None, refusal=["a list"])).encode()),
    ("200 OK", json.dumps({"choices": [{"message": "text"}]}).encode()),
    ("200 OK", json.dumps({"choices": [5]}).encode()),
    ("200 OK", json.dumps({"model": {"a": 1}, "choices": [], "error": [1, 2]}).encode()),
    ("200 OK", b"\xff\xfe\x00garbage"),
    ("200 OK", b""),
    ("500 Oops", b"[" * 60_000),
    ("400 Bad", json.dumps({"error": {"message": "response_format" + "[" * 40_000}}).encode()),
    ("401 No", b'{"error": ' + b"[" * 60_000 + b"}"),
    ("429 Slow", b"{}"),
]


@pytest.mark.parametrize(("status", "body"), HOSTILE_BODIES)
def test_hostile_bodies_give_only_heyrobot_errors(
    serve: Callable[[Handler], RawServer], status: str, body: bytes
) -> None:
    def handler(server: RawServer, conn: socket.socket) -> None:
        server.read_request(conn)
        conn.sendall(http_response(body, status=status))

    client = make_client(serve(handler), timeout=5.0)
    with client:
        elapsed, error = run_bounded(lambda: client.complete(USER, Route), 30.0)
    assert error is not None
    assert isinstance(error, HeyRobotError), repr(error)
    assert elapsed < 2.0


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)
envelope_parts = st.fixed_dictionaries(
    {},
    optional={
        "choices": st.lists(
            st.fixed_dictionaries(
                {},
                optional={
                    "message": st.fixed_dictionaries(
                        {},
                        optional={
                            "content": json_values | st.just(GOOD),
                            "refusal": json_values,
                        },
                    )
                    | json_values,
                    "finish_reason": st.sampled_from(["stop", "length", "content_filter", None]),
                },
            )
            | json_values,
            max_size=2,
        ),
        "usage": json_values,
        "model": json_values,
        "error": json_values,
    },
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(envelope_parts, st.sampled_from([200, 400, 422, 500, 401]))
def test_random_envelopes_give_an_answer_or_a_heyrobot_error(
    body: dict[str, Any], status: int
) -> None:
    def reply(request: httpx.Request) -> httpx.Response:
        return httpx.Response(status, json=body)

    client = OpenAIClient(
        "fake",
        base_url="http://llm.test/v1",
        api_key=KEY,
        timeout=2.0,
        max_retries=0,
        transport=httpx.MockTransport(reply),
    )
    with client:
        try:
            client.complete(USER, Route)
        except Exception as exc:
            assert isinstance(exc, HeyRobotError), repr(exc)
            assert KEY not in "".join(traceback.format_exception(exc))


# -- the API key never shows -----------------------------------------------------------------


def _authorization(head: bytes) -> str:
    for line in head.split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"authorization":
            return value.strip().decode()
    return "(none)"


def _echo(auth: str) -> dict[str, Callable[[], bytes]]:
    """Every way a server can echo the Authorization header back, by name."""
    escaped = "".join(f"\\u{ord(char):04x}" for char in auth)  # not the key, byte for byte
    ok = {"X-Echo": auth}
    return {
        "error body 400": lambda: http_response(
            json.dumps({"error": {"message": f"bad key {auth}"}}).encode(), status="400 Bad"
        ),
        "error body 401": lambda: http_response(f"wrong key {auth}".encode(), status="401 No"),
        "error body 500": lambda: http_response(f"<html>{auth}</html>".encode(), status="500 X"),
        "error body 429": lambda: http_response(
            json.dumps({"error": auth}).encode(), status="429 Slow", headers=ok
        ),
        "downgrade hint": lambda: http_response(
            json.dumps({"error": {"message": f"response_format unsupported {auth}"}}).encode(),
            status="400 Bad",
        ),
        "reason phrase": lambda: http_response(b"{}", status=f"503 {auth}"),
        "refusal": lambda: http_response(
            json.dumps(envelope(None, refusal=f"I will not, {auth}")).encode(), headers=ok
        ),
        "content fails validation": lambda: http_response(
            json.dumps(envelope(json.dumps({"action": auth, "reason": 3}))).encode(), headers=ok
        ),
        "content wrong type": lambda: http_response(
            json.dumps(envelope(json.dumps({"action": {"k": auth}, "reason": [auth] * 3}))).encode()
        ),
        "content not json": lambda: http_response(json.dumps(envelope(f"echo {auth}")).encode()),
        "content too long": lambda: http_response(
            json.dumps(envelope(("a" * 16375 + auth) * 5)).encode()
        ),
        "content too deep": lambda: http_response(
            json.dumps(envelope("[" * 100 + json.dumps(auth) + "]" * 100)).encode()
        ),
        "truncated": lambda: http_response(
            json.dumps(
                {"choices": [{"message": {"content": auth}, "finish_reason": "length"}]}
            ).encode()
        ),
        "body not json": lambda: http_response(f"<html>{auth}".encode(), headers=ok),
        "envelope list": lambda: http_response(json.dumps([auth]).encode()),
        "no choices": lambda: http_response(json.dumps({"x": auth, "error": auth}).encode()),
        "server model": lambda: http_response(
            json.dumps({**envelope(), "model": auth}).encode(), headers=ok
        ),
        "escaped in json": lambda: http_response(
            b'{"choices": [{"message": {"content": "' + escaped.encode() + b'"}}]}'
        ),
        "deep envelope": lambda: http_response(
            b'{"k": "' + auth.encode() + b'", "v": ' + b"[" * 5000 + b"}"
        ),
        "too large": lambda: http_response(json.dumps({"k": auth, "v": "x" * 2_000_000}).encode()),
        "bad gzip": lambda: http_response(
            auth.encode(), headers={"Content-Encoding": "gzip", "X-Echo": auth}
        ),
        "bad header": lambda: (
            b"HTTP/1.1 200 OK\r\nX-Echo: " + auth.encode() + b"\r\n" + auth.encode() + b"\r\n\r\n"
        ),
        "bad status line": lambda: b"HTTP/1.1 " + auth.encode() + b"\r\n\r\n",
    }


MODES = sorted(_echo("x"))


def _texts_of(error: BaseException) -> list[str]:
    """Everything an exception can show: messages, attributes and the whole chain."""
    texts = ["".join(traceback.format_exception(error))]
    seen: set[int] = set()
    todo: list[BaseException | None] = [error]
    while todo:
        current = todo.pop()
        if current is None or id(current) in seen:
            continue
        seen.add(id(current))
        texts.extend([str(current), repr(current), repr(current.args)])
        for name in ("raw_text", "validation_error"):
            value = getattr(current, name, None)
            if isinstance(value, str):
                texts.append(value)
        texts.extend(str(note) for note in getattr(current, "__notes__", ()))
        todo.extend([current.__cause__, current.__context__])
    return texts


def _target(head: bytes) -> str:
    return head.split(b"\r\n", 1)[0].split(b" ")[1].decode()


URL_USER, URL_PASSWORD = "robot-operator", "pw-8c1e5b0d7f2a4936"
URL_QUERY_KEY = "qk-3e9d1c7b5a0f4286b1d9"
BASIC = base64.b64encode(f"{URL_USER}:{URL_PASSWORD}".encode()).decode()
PLACES: dict[str, tuple[str, ...]] = {
    # where the credential is: what must never show
    "api_key": (KEY, KEY[:20]),
    "url user info": (URL_PASSWORD, BASIC, f"{URL_USER}:{URL_PASSWORD}"),
    "url query": (URL_QUERY_KEY,),
    "all three": (KEY, URL_PASSWORD, BASIC, URL_QUERY_KEY),
}


def _client_with_credentials(server: RawServer, place: str) -> OpenAIClient:
    url = server.base_url
    options: dict[str, Any] = {"timeout": 3.0, "max_retries": 1}
    if place in ("api_key", "all three"):
        options["api_key"] = KEY
    if place in ("url user info", "all three"):
        url = url.replace("http://", f"http://{URL_USER}:{URL_PASSWORD}@")
    if place in ("url query", "all three"):
        url += f"?api-version=2024-06-01&api_key={URL_QUERY_KEY}"
    return make_client(server, base_url=url, **options)


@pytest.mark.parametrize("place", sorted(PLACES))
@pytest.mark.parametrize("mode", MODES)
def test_the_key_never_shows_whatever_the_server_echoes(
    serve: Callable[[Handler], RawServer],
    caplog: pytest.LogCaptureFixture,
    mode: str,
    place: str,
) -> None:
    def handler(server: RawServer, conn: socket.socket) -> None:
        head = server.read_request(conn)
        # Echo what the server saw: the Authorization header and the request target.
        conn.sendall(_echo(f"{_authorization(head)} {_target(head)}")[mode]())

    caplog.set_level(logging.DEBUG)
    server = serve(handler)
    client = _client_with_credentials(server, place)
    with client:
        try:
            client.complete(USER, Route)
        except Exception as exc:
            error: BaseException | None = exc
        else:
            error = None
        shown = [repr(client), repr(client.calls)]
    head = server.requests[0]
    if place == "api_key":
        assert _authorization(head) == f"Bearer {KEY}"  # the key was echoed
    elif place == "url user info":
        assert _authorization(head) == f"Basic {BASIC}"
    if "query" in place or place == "all three":
        # The endpoint keeps the query at its end, after the path.
        assert _target(head).startswith("/v1/chat/completions?api-version=2024-06-01&api_key=")
    if error is not None:  # a valid answer (with the key in a header or the model name) is fine
        assert isinstance(error, HeyRobotError), repr(error)
        shown.extend(_texts_of(error))
    shown.append(caplog.text)
    shown.extend(record.getMessage() for record in caplog.records)
    leaks = [text[:200] for text in shown if any(secret in text for secret in PLACES[place])]
    assert not leaks, leaks
    assert any(record.name.startswith("httpcore") for record in caplog.records)


def test_redaction_stops_when_the_client_is_closed() -> None:
    other = "sk-another-7e1d6b0c4a2f49e3b8c5d1a0f9e2b7c6"
    client = OpenAIClient("m", base_url="http://127.0.0.1:9/v1", api_key=other)
    record = logging.LogRecord("httpx", logging.DEBUG, __file__, 1, "key %s", (other,), None)
    logging.getLogger("httpx").handle(record)
    assert other not in record.getMessage()
    client.close()
    record = logging.LogRecord("httpx", logging.DEBUG, __file__, 1, "key %s", (other,), None)
    logging.getLogger("httpx").handle(record)
    assert other in record.getMessage()


def test_an_unexpected_failure_is_an_llm_error_without_the_key() -> None:
    def reply(request: httpx.Request) -> httpx.Response:
        raise RuntimeError(f"transport bug near {request.headers['authorization']}")

    client = OpenAIClient(
        "m", base_url="http://llm.test/v1", api_key=KEY, transport=httpx.MockTransport(reply)
    )
    with client, pytest.raises(LLMError, match="RuntimeError") as info:
        client.complete(USER, Route)
    assert not [text for text in _texts_of(info.value) if KEY in text]
    assert "RuntimeError" in str(info.value.__cause__)
