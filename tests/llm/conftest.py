"""Fixtures for the llm tests: images and chat-completions answers shaped like OpenAI's."""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Callable
from typing import Any, Literal

import pytest


def make_png(width: int = 2, height: int = 1) -> bytes:
    """A tiny valid PNG image."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    raw = b"".join(b"\x00" + b"\xff\x00\x00" * width for _ in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


JPEG_BYTES = b"\xff\xd8\xff\xe0\x00\x10JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00\xff\xd9"
"""The start and end markers of a JPEG file (enough for MIME sniffing)."""

ROUTE_JSON = json.dumps({"action": "retune", "reason": "slower", "waypoints": [], "focus": None})
"""A valid answer for the ``Route`` model the tests define."""


def make_chat_answer(
    content: str | None = ROUTE_JSON,
    *,
    finish_reason: Literal["stop", "length", "content_filter"] = "stop",
    refusal: str | None = None,
    usage: dict[str, int] | None = None,
) -> dict[str, Any]:
    """A chat-completions answer shaped like OpenAI's."""
    return {
        "id": "chatcmpl-123",
        "object": "chat.completion",
        "created": 1_700_000_000,
        "model": "gpt-4o-mini-2024-07-18",
        "choices": [
            {
                "index": 0,
                "message": {"role": "assistant", "content": content, "refusal": refusal},
                "logprobs": None,
                "finish_reason": finish_reason,
            }
        ],
        "usage": usage
        if usage is not None
        else {"prompt_tokens": 42, "completion_tokens": 9, "total_tokens": 51},
        "system_fingerprint": "fp_test",
    }


@pytest.fixture
def png() -> bytes:
    """A tiny valid PNG image."""
    return make_png()


@pytest.fixture
def jpeg() -> bytes:
    """The start and end markers of a JPEG file."""
    return JPEG_BYTES


@pytest.fixture
def chat_answer() -> Callable[..., dict[str, Any]]:
    """The factory of chat-completions answers: ``chat_answer(content, finish_reason=...)``."""
    return make_chat_answer


@pytest.fixture
def route_json() -> str:
    """A valid JSON answer for the ``Route`` test model."""
    return ROUTE_JSON
