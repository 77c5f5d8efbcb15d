"""Language models behind one protocol.

Every client implements :class:`LLMClient`: messages (text and images) plus a pydantic
response model in, a validated instance of that model out, with typed errors from
:mod:`heyrobot.errors`. Backends: :class:`OpenAIClient` (any OpenAI-compatible server),
``heyrobot.llm.stub.StubClient`` (offline) and :class:`ScriptedClient` (tests, replays).
Pick one from a spec string with :func:`from_spec`; :func:`offline_client` is the offline
default for code that needs a model when none is given.

``StubClient`` is loaded on first access: the offline backend answers with the assistants'
local interpreter (:mod:`heyrobot.assistants`), which itself builds on this package.
"""

from __future__ import annotations

import typing
from typing import Any

from heyrobot.llm._default import offline_client
from heyrobot.llm._prompts import PROMPTS_DIR_ENV, PromptTemplate, list_prompts, load_prompt
from heyrobot.llm._schema import (
    MAX_ANSWER_CHARS,
    MAX_JSON_DEPTH,
    parse_answer,
    strict_json_schema,
)
from heyrobot.llm._spec import SPEC_FORMS, from_spec
from heyrobot.llm._types import CallStats, LLMClient, Message, image_mime_type
from heyrobot.llm.openai import (
    DEFAULT_BASE_URL,
    MAX_RESPONSE_BYTES,
    OpenAIClient,
    ResponseFormat,
    parse_retry_after,
)
from heyrobot.llm.scripted import ScriptedClient, ScriptedRequest, ScriptedResponse

if typing.TYPE_CHECKING:  # the attribute is loaded lazily, by __getattr__ below
    from heyrobot.llm.stub import StubClient

__all__ = [
    "CallStats",
    "DEFAULT_BASE_URL",
    "LLMClient",
    "MAX_ANSWER_CHARS",
    "MAX_JSON_DEPTH",
    "MAX_RESPONSE_BYTES",
    "Message",
    "OpenAIClient",
    "PROMPTS_DIR_ENV",
    "PromptTemplate",
    "ResponseFormat",
    "SPEC_FORMS",
    "ScriptedClient",
    "ScriptedRequest",
    "ScriptedResponse",
    "StubClient",
    "from_spec",
    "image_mime_type",
    "list_prompts",
    "load_prompt",
    "offline_client",
    "parse_answer",
    "parse_retry_after",
    "strict_json_schema",
]


def __getattr__(name: str) -> Any:
    if name == "StubClient":
        from heyrobot.llm.stub import StubClient

        globals()["StubClient"] = StubClient
        return StubClient
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
