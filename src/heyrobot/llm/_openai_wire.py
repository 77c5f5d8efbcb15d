"""The chat-completions wire format under :class:`~heyrobot.llm.OpenAIClient`.

Building the request body (messages, images, the requested response format) and reading
the server's answer (the envelope, error statuses, refusals, truncation) into either a
validated answer, a retryable failure (:class:`_Transient`) or a typed error. Nothing here
sends or receives anything, and nothing here is public API.
"""

from __future__ import annotations

import base64
import json
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import httpx
from pydantic import BaseModel

from heyrobot.errors import (
    ConfigError,
    LLMAuthError,
    LLMConnectionError,
    LLMError,
    LLMHTTPError,
    LLMInvalidResponse,
    LLMRateLimited,
    LLMRefusal,
    LLMTruncated,
)
from heyrobot.llm._http import parse_retry_after
from heyrobot.llm._schema import (
    bounded_text,
    load_json,
    parse_answer,
    plain_json_schema,
    schema_name,
    strict_json_schema,
)
from heyrobot.llm._types import Message, T, image_mime_type

__all__ = [
    "ResponseFormat",
    "build_payload",
    "error_text",
    "read_answer",
    "should_downgrade",
    "status_error",
]

_log = logging.getLogger("heyrobot.llm.openai")  # the client's logger, wherever it logs from

ResponseFormat = Literal["json_schema", "json_object"]
"""How the answer's structure is requested: a (strict) JSON schema, or plain JSON mode."""

_RETRY_STATUSES = frozenset({408, 409, 429})
_DOWNGRADE_STATUSES = frozenset({400, 422})
_DOWNGRADE_HINTS = ("response_format", "json_schema")
# A server that supports json_schema but rejected this particular schema.
_SCHEMA_REJECTED_HINTS = ("invalid schema", "schema for response_format")
_MAX_ERROR_TEXT = 500
_MAX_SERVER_MODEL = 200

Redact = Callable[[str], str]
"""Takes the API key out of a text (see ``_openai_secret``)."""


@dataclass(frozen=True)
class _Transient:
    """A failed attempt that may be retried: the error to raise if no retry is left."""

    error: LLMError
    retry_after_s: float | None = None


class _Answer:
    __slots__ = ("body", "headers", "status")

    def __init__(self, status: int, headers: httpx.Headers, body: bytes) -> None:
        self.status = status
        self.headers = headers
        self.body = body


# -- request building -----------------------------------------------------------------------


def wire_message(message: Message, image_detail: str | None) -> dict[str, Any]:
    """One message as the chat-completions API takes it (images as ``data:`` URLs)."""
    if not isinstance(message, Message):
        raise ConfigError(f"messages must be heyrobot.llm.Message objects, got {message!r}")
    if not message.images:
        return {"role": message.role, "content": message.text}
    parts: list[dict[str, Any]] = [{"type": "text", "text": message.text}]
    for image in message.images:
        data = bytes(image)
        url = f"data:{image_mime_type(data)};base64,{base64.b64encode(data).decode('ascii')}"
        image_url: dict[str, str] = {"url": url}
        if image_detail is not None:
            image_url["detail"] = image_detail
        parts.append({"type": "image_url", "image_url": image_url})
    return {"role": message.role, "content": parts}


def build_payload(
    messages: Sequence[Message],
    response_model: type[BaseModel],
    mode: ResponseFormat,
    *,
    model: str,
    extra_body: Mapping[str, Any],
    temperature: float | None,
    max_tokens: int | None,
    image_detail: str | None,
) -> bytes:
    """The JSON body of one ``/chat/completions`` request.

    Raises:
        ConfigError: If there is no message, a message is not a :class:`Message`, or the
            response model has no JSON schema.
    """
    plain = plain_json_schema(response_model)
    try:
        schema = strict_json_schema(response_model)
        strict = True
    except ConfigError as exc:
        _log.warning("sending a non-strict schema for %s: %s", response_model.__name__, exc)
        schema, strict = plain, False
    wire = [wire_message(message, image_detail) for message in messages]
    if not wire:
        raise ConfigError("complete() needs at least one message")
    payload: dict[str, Any] = dict(extra_body)
    payload["model"] = model
    if mode == "json_schema":
        payload["response_format"] = {
            "type": "json_schema",
            "json_schema": {
                "name": schema_name(response_model),
                "schema": schema,
                "strict": strict,
            },
        }
    else:
        instruction = (
            "Answer with one JSON object and nothing else (no prose, no code fence). "
            "It must validate against this JSON schema:\n"
            + json.dumps(schema, separators=(",", ":"))
        )
        if wire[0]["role"] == "system" and isinstance(wire[0]["content"], str):
            wire[0] = {"role": "system", "content": f"{wire[0]['content']}\n\n{instruction}"}
        else:
            wire.insert(0, {"role": "system", "content": instruction})
        payload["response_format"] = {"type": "json_object"}
    payload["messages"] = wire
    if temperature is not None:
        payload["temperature"] = temperature
    if max_tokens is not None:
        payload["max_tokens"] = max_tokens
    return json.dumps(payload).encode("utf-8")


# -- answer interpretation ------------------------------------------------------------------


def error_text(answer: _Answer, redact: Redact) -> str:
    """The server's error message from an error body, on one line, bounded, without the key."""
    text = answer.body.decode("utf-8", errors="replace")
    try:
        data = load_json(text)
    except ValueError:
        data = None
    if isinstance(data, dict):
        error = data.get("error", data.get("message", data))
        if isinstance(error, dict):
            error = error.get("message", error)
        text = error if isinstance(error, str) else json.dumps(error)
    text = redact(" ".join(text.split()))
    if len(text) > _MAX_ERROR_TEXT:
        text = text[:_MAX_ERROR_TEXT] + "..."
    return text


def should_downgrade(answer: _Answer, mode: ResponseFormat, auto_downgrade: bool) -> bool:
    """Whether an error status says that the server does not take ``json_schema``."""
    if mode != "json_schema" or not auto_downgrade:
        return False
    if answer.status not in _DOWNGRADE_STATUSES:
        return False
    text = answer.body.decode("utf-8", errors="replace").lower()
    return any(hint in text for hint in _DOWNGRADE_HINTS)


def status_error(answer: _Answer, endpoint: str, redact: Redact) -> _Transient:
    """The retryable failure for an error status.

    Raises:
        LLMAuthError: On 401 and 403.
        LLMHTTPError: On any other status that is not worth a retry.
    """
    status = answer.status
    detail = error_text(answer, redact)
    where = f"{endpoint} answered HTTP {status}"
    if status in (401, 403):
        raise LLMAuthError(f"{where}: {detail}; check OPENAI_API_KEY / api_key")
    retry_after = parse_retry_after(answer.headers)
    if status == 429:
        return _Transient(LLMRateLimited(f"{where} (rate limited): {detail}"), retry_after)
    error = LLMHTTPError(f"{where}: {detail}", status_code=status)
    if status in _RETRY_STATUSES or status >= 500:
        return _Transient(error, retry_after)
    raise error


def read_answer(
    answer: _Answer,
    response_model: type[T],
    stats: dict[str, Any],
    endpoint: str,
    redact: Redact,
) -> T | _Transient:
    """The validated answer in a success body, or a retryable failure for a cut-off one.

    Fills ``stats["usage"]`` and ``stats["server_model"]`` from the envelope.

    Raises:
        LLMRefusal: The model refused, or a content filter stopped the answer.
        LLMTruncated: The answer hit the token limit.
        LLMInvalidResponse: Not a chat-completions envelope, or the answer does not validate.
    """
    # The key is taken out before anything is parsed, cut or kept in an error.
    text = redact(answer.body.decode("utf-8", errors="replace"))
    try:
        envelope = load_json(text)
    except json.JSONDecodeError as exc:
        # A cut-off body (no Content-Length, connection closed early) lands here.
        return _Transient(
            LLMConnectionError(
                f"{endpoint} sent an incomplete or non-JSON answer ({exc}); "
                "the connection may have dropped mid-answer"
            )
        )
    except ValueError as exc:  # over a limit of the JSON reader
        raise _bad_envelope(text, str(exc)) from None
    if not isinstance(envelope, dict):
        raise _bad_envelope(text, "the answer is not a JSON object")
    stats["usage"] = envelope.get("usage")
    server_model = envelope.get("model")
    if isinstance(server_model, str):
        stats["server_model"] = bounded_text(redact(server_model), _MAX_SERVER_MODEL)
    choices = envelope.get("choices")
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
        if "error" in envelope:
            problem = f"the server reported an error: {error_text(answer, redact)}"
            raise _bad_envelope(text, problem)
        raise _bad_envelope(text, "the answer has no choices")
    choice = choices[0]
    message = choice.get("message")
    if not isinstance(message, dict):
        raise _bad_envelope(text, "the first choice has no message")
    finish = choice.get("finish_reason")
    content = redact(_content_text(message.get("content")))
    refusal = message.get("refusal")
    if isinstance(refusal, str) and refusal.strip():
        shown = bounded_text(redact(" ".join(refusal.split())), _MAX_ERROR_TEXT)
        raise LLMRefusal(f"the model refused: {shown}")
    if finish == "content_filter":
        raise LLMRefusal("a content filter stopped the answer (finish_reason content_filter)")
    if finish == "length":
        raise LLMTruncated(
            "the answer was cut off by the token limit (finish_reason length)",
            raw_text=bounded_text(content),
            validation_error="the answer was cut off; give a shorter answer",
        )
    return parse_answer(content, response_model)


def _bad_envelope(text: str, problem: str) -> LLMInvalidResponse:
    shown = text if len(text) <= _MAX_ERROR_TEXT else text[:_MAX_ERROR_TEXT] + "..."
    return LLMInvalidResponse(
        f"not a chat-completions answer: {problem}", raw_text=shown, validation_error=problem
    )


def _content_text(content: object) -> str:
    if isinstance(content, str):
        return content
    if isinstance(content, list):
        pieces = [
            part.get("text", "")
            for part in content
            if isinstance(part, dict) and isinstance(part.get("text"), str)
        ]
        return "".join(pieces)
    return ""
