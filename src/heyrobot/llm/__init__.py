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
from heyrobot.llm._prompts import PROMPTS_DIR_ENV as PROMPTS_DIR_ENV
from heyrobot.llm._prompts import PromptTemplate, list_prompts, load_prompt
from heyrobot.llm._schema import MAX_ANSWER_CHARS as MAX_ANSWER_CHARS
from heyrobot.llm._schema import MAX_JSON_DEPTH as MAX_JSON_DEPTH
from heyrobot.llm._schema import parse_answer
from heyrobot.llm._schema import strict_json_schema as strict_json_schema
from heyrobot.llm._spec import SPEC_FORMS as SPEC_FORMS
from heyrobot.llm._spec import from_spec
from heyrobot.llm._types import CallStats, LLMClient, Message
from heyrobot.llm._types import image_mime_type as image_mime_type
from heyrobot.llm._url import mask_spec as mask_spec
from heyrobot.llm.openai import (
    DEFAULT_BASE_URL,
    OpenAIClient,
)
from heyrobot.llm.openai import MAX_RESPONSE_BYTES as MAX_RESPONSE_BYTES
from heyrobot.llm.openai import ResponseFormat as ResponseFormat
from heyrobot.llm.openai import parse_retry_after as parse_retry_after
from heyrobot.llm.scripted import ScriptedClient, ScriptedRequest, ScriptedResponse

if typing.TYPE_CHECKING:  # the attribute is loaded lazily, by __getattr__ below
    from heyrobot.llm.stub import StubClient

__all__ = [
    "DEFAULT_BASE_URL",
    "CallStats",
    "LLMClient",
    "Message",
    "OpenAIClient",
    "PromptTemplate",
    "ScriptedClient",
    "ScriptedRequest",
    "ScriptedResponse",
    "StubClient",
    "from_spec",
    "list_prompts",
    "load_prompt",
    "offline_client",
    "parse_answer",
]


def __getattr__(name: str) -> Any:
    if name == "StubClient":
        from heyrobot.llm.stub import StubClient

        globals()["StubClient"] = StubClient
        return StubClient
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
