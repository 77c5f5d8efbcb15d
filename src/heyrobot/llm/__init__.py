"""Language models behind one protocol: the transport layer.

Every client implements :class:`LLMClient`: messages (text and images) plus a pydantic
response model in, a validated instance of that model out, with typed errors from
:mod:`heyrobot.errors`. Clients here: :class:`OpenAIClient` (any OpenAI-compatible server)
and :class:`ScriptedClient` (tests, replays). The offline model, which imitates the
assistants with their own local rules, lives beside them
(:mod:`heyrobot.assistants.offline`); a spec string such as ``"openai:gpt-4o-mini"`` or
``"stub"`` names any of them (:func:`heyrobot.llm_spec.from_spec`).
"""

from __future__ import annotations

from heyrobot.llm._openai import (
    DEFAULT_BASE_URL,
    OpenAIClient,
)
from heyrobot.llm._openai import MAX_RESPONSE_BYTES as MAX_RESPONSE_BYTES
from heyrobot.llm._openai import ResponseFormat as ResponseFormat
from heyrobot.llm._prompts import PROMPTS_DIR_ENV as PROMPTS_DIR_ENV
from heyrobot.llm._prompts import PromptTemplate, list_prompts, load_prompt
from heyrobot.llm._schema import MAX_ANSWER_CHARS as MAX_ANSWER_CHARS
from heyrobot.llm._schema import MAX_JSON_DEPTH as MAX_JSON_DEPTH
from heyrobot.llm._schema import parse_answer
from heyrobot.llm._schema import strict_json_schema as strict_json_schema
from heyrobot.llm._scripted import ScriptedClient, ScriptedRequest, ScriptedResponse
from heyrobot.llm._types import CallLog, CallStats, LLMClient, Message
from heyrobot.llm._types import image_mime_type as image_mime_type
from heyrobot.llm._url import mask_url

__all__ = [
    "DEFAULT_BASE_URL",
    "MAX_ANSWER_CHARS",
    "MAX_JSON_DEPTH",
    "MAX_RESPONSE_BYTES",
    "PROMPTS_DIR_ENV",
    "CallLog",
    "CallStats",
    "LLMClient",
    "Message",
    "OpenAIClient",
    "PromptTemplate",
    "ResponseFormat",
    "ScriptedClient",
    "ScriptedRequest",
    "ScriptedResponse",
    "image_mime_type",
    "list_prompts",
    "load_prompt",
    "mask_url",
    "parse_answer",
    "strict_json_schema",
]
