"""The pipeline through OpenAIClient against a mock OpenAI server backed by the stub.

This checks what a real model would receive: strict JSON schemas for every response model,
the prompts as chat messages, camera images as data URLs, and answers parsed back.
"""

from __future__ import annotations

import base64
import json
from typing import Any

import httpx
import pytest
from pydantic import BaseModel

from heyrobot.assistants import (
    CameraAnswer,
    CapabilityAnswer,
    CostAndWeightsAnswer,
    CostGenerationAnswer,
    Pipeline,
    SceneAndWeightsAnswer,
    WeightAnswer,
)
from heyrobot.assistants.offline import StubClient
from heyrobot.costs import Behavior
from heyrobot.llm import Message
from heyrobot.llm._openai import OpenAIClient

MODELS: dict[str, type[BaseModel]] = {
    m.__name__: m
    for m in (
        CapabilityAnswer,
        CostGenerationAnswer,
        CameraAnswer,
        WeightAnswer,
        CostAndWeightsAnswer,
        SceneAndWeightsAnswer,
    )
}


class StubServer:
    """An OpenAI-compatible chat completions endpoint answering with the stub."""

    def __init__(self) -> None:
        self.stub = StubClient()
        self.requests: list[dict[str, Any]] = []

    def __call__(self, request: httpx.Request) -> httpx.Response:
        body = json.loads(request.content)
        self.requests.append(body)
        fmt = body["response_format"]["json_schema"]
        assert fmt["strict"] is True
        messages = []
        for wire in body["messages"]:
            content = wire["content"]
            if isinstance(content, str):
                messages.append(Message(role=wire["role"], text=content))
                continue
            text = "".join(p["text"] for p in content if p["type"] == "text")
            images = tuple(
                base64.b64decode(p["image_url"]["url"].split(",", 1)[1])
                for p in content
                if p["type"] == "image_url"
            )
            messages.append(Message(role=wire["role"], text=text, images=images))
        answer = self.stub.complete(messages, MODELS[fmt["name"]])
        return httpx.Response(
            200,
            json={
                "id": "x",
                "object": "chat.completion",
                "model": body["model"],
                "choices": [
                    {
                        "index": 0,
                        "finish_reason": "stop",
                        "message": {"role": "assistant", "content": answer.model_dump_json()},
                    }
                ],
                "usage": {"prompt_tokens": 100, "completion_tokens": 20, "total_tokens": 120},
            },
        )


@pytest.mark.parametrize(
    ("query", "route"),
    [
        ("Be faster.", "update"),
        ("Go to the goal while keeping a safe distance from humans.", "new_cost"),
        ("Adapt to the environment.", "perceive"),
    ],
)
def test_pipeline_over_the_openai_wire(
    query: str, route: str, camera_images: dict[str, bytes]
) -> None:
    server = StubServer()
    client = OpenAIClient(
        "test-model",
        base_url="http://llm.invalid/v1",
        api_key="test",
        transport=httpx.MockTransport(server),
    )
    image = camera_images["narrow_crowded"]
    pipeline = Pipeline(client, image_source=lambda: image)
    result = pipeline.process(query, Behavior.default())
    assert result.route == route
    names = {r["response_format"]["json_schema"]["name"] for r in server.requests}
    assert "CapabilityAnswer" in names and "WeightAnswer" in names
    if route == "perceive":
        camera = [
            r
            for r in server.requests
            if r["response_format"]["json_schema"]["name"]
            in {"CameraAnswer", "SceneAndWeightsAnswer"}
        ]
        parts = camera[0]["messages"][0]["content"]
        assert parts[1]["image_url"]["url"].startswith("data:image/png;base64,")
    assert all(c.prompt_tokens == 100 for c in client.calls)
