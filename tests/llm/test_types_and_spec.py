"""Messages, image sniffing, spec strings and the public surface of heyrobot.llm."""

from __future__ import annotations

import pytest

from heyrobot.errors import ConfigError
from heyrobot.llm import Message, OpenAIClient, image_mime_type
from heyrobot.llm_spec import from_spec


def test_image_mime_types_are_sniffed(png: bytes, jpeg: bytes) -> None:
    assert image_mime_type(png) == "image/png"
    assert image_mime_type(jpeg) == "image/jpeg"
    message = Message(role="user", text="look", images=(png, jpeg))
    assert message.image_mime_types == ("image/png", "image/jpeg")


@pytest.mark.parametrize("data", [b"GIF89a....", b"", b"<svg/>", b"RIFF\x00\x00WEBP"])
def test_other_images_are_rejected(data: bytes) -> None:
    with pytest.raises(ConfigError, match="PNG or JPEG"):
        Message(role="user", text="look", images=(data,))
    with pytest.raises(ValueError):
        image_mime_type(data)


def test_message_validation(png: bytes) -> None:
    with pytest.raises(ConfigError, match="role"):
        Message(role="tool", text="x")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="only allowed on user"):
        Message(role="system", text="x", images=(png,))
    with pytest.raises(ConfigError, match="tuple"):
        Message(role="user", text="x", images=[png])  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="str"):
        Message(role="user", text=b"x")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        Message("user", "x")  # type: ignore[call-arg]


def test_spec_openai_with_default_endpoint() -> None:
    client = from_spec(" openai:gpt-4o-mini ")
    assert isinstance(client, OpenAIClient)
    with client:
        assert (client.model, client.base_url) == ("gpt-4o-mini", "https://api.openai.com/v1")


@pytest.mark.parametrize(
    ("spec", "model", "base_url"),
    [
        ("openai:llama3.1@http://localhost:11434/v1", "llama3.1", "http://localhost:11434/v1"),
        (
            "openai:llama3.1:8b@http://localhost:11434/v1",
            "llama3.1:8b",
            "http://localhost:11434/v1",
        ),
        (
            "openai:Qwen/Qwen2.5-7B@http://127.0.0.1:8000/v1/",
            "Qwen/Qwen2.5-7B",
            "http://127.0.0.1:8000/v1",
        ),
        ("openai:m@https://u:p@host.example/v1", "m", "https://u:p@host.example/v1"),
    ],
)
def test_spec_with_base_url(spec: str, model: str, base_url: str) -> None:
    client = from_spec(spec)
    assert isinstance(client, OpenAIClient)
    with client:
        assert (client.model, client.base_url) == (model, base_url)


def test_spec_options_reach_the_client() -> None:
    client = from_spec("openai:m@http://127.0.0.1:9/v1", timeout=3.0, response_format="json_object")
    assert isinstance(client, OpenAIClient)
    with client:
        assert client.response_format == "json_object"
        assert "timeout=3.0" in repr(client)
    with pytest.raises(ConfigError, match="into the spec"):
        from_spec("openai:m", base_url="http://x/v1")
    with pytest.raises(ConfigError, match="no options"):
        from_spec("stub", timeout=1.0)
    with pytest.raises(TypeError):
        from_spec("openai:m@http://127.0.0.1:9/v1", tiemout=1.0)


def test_spec_stub_builds_the_offline_client() -> None:
    from heyrobot.assistants.offline import StubClient

    assert isinstance(from_spec("stub"), StubClient)


@pytest.mark.parametrize(
    "spec",
    [
        "",
        "scripted",
        "anthropic:claude",
        "openai:",
        "openai",
        "openai:m@localhost:1234",
        "openai:a b",
    ],
)
def test_bad_specs_name_the_valid_forms(spec: str) -> None:
    with pytest.raises(ConfigError, match="openai:MODEL@BASE_URL"):
        from_spec(spec)


def test_a_huge_spec_is_one_short_config_error() -> None:
    with pytest.raises(ConfigError, match="at most 2000 characters") as info:
        from_spec("openai:" + "m" * 5000)
    assert len(str(info.value)) < 500
