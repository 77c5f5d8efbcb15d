"""A real language model, when one is configured: ``HEYROBOT_TEST_LLM=openai:MODEL@BASE_URL``.

Meant for local OpenAI-compatible servers (Ollama, vLLM, llama.cpp, LM Studio); the suite
removes API keys from the environment, so OpenAI's own endpoint cannot be reached from here.
"""

from __future__ import annotations

import os
from typing import Literal

import pytest
from pydantic import BaseModel

from heyrobot.llm import Message
from heyrobot.llm_spec import from_spec

SPEC = os.environ.get("HEYROBOT_TEST_LLM", "")


class Route(BaseModel):
    """Where a request goes."""

    action: Literal["new_cost", "perceive", "retune"]
    reason: str


@pytest.mark.network
@pytest.mark.skipif(not SPEC, reason="set HEYROBOT_TEST_LLM=openai:MODEL@BASE_URL to run")
def test_a_real_model_answers_with_the_schema() -> None:
    client = from_spec(SPEC, timeout=120.0)
    messages = [
        Message(role="system", text="Classify the robot request. 'retune' changes weights only."),
        Message(role="user", text="Please drive a bit slower."),
    ]
    route = client.complete(messages, Route)
    assert route.action in ("new_cost", "perceive", "retune")
    assert client.calls[-1].attempts >= 1
