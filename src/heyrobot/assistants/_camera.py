"""The camera assistant: what the robot's camera image means for driving there."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from heyrobot.assistants._base import (
    AnswerRejected,
    Asked,
    AssistantBase,
    ask_validated,
    behavior_context,
    render_prompt,
)
from heyrobot.assistants._models import CameraAnswer
from heyrobot.costs import Behavior
from heyrobot.errors import AssistantError, ConfigError
from heyrobot.llm import Message, image_mime_type

__all__ = ["CameraAssistant", "check_camera", "checked_image"]

_MAX_BULLETS = 10
_MAX_BULLET_CHARS = 300


class CameraAssistant(AssistantBase):
    """Describes the camera image as short bullets about how to drive there.

    Args:
        llm: A vision-capable language model.
        max_retries: Retries after an invalid answer.
        prompt_dir: A directory whose ``camera.md`` overrides the packaged prompt.

    Raises:
        ConfigError: For an invalid ``max_retries``.
    """

    prompt_name = "camera"

    def messages(
        self, image: bytes, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> list[Message]:
        """The messages sent for ``image``.

        Raises:
            AssistantError: If ``image`` is not PNG or JPEG bytes.
        """
        image = checked_image(image)
        context = self.context(query, behavior, history=history)
        text = render_prompt(self.prompt_name, context, prompt_dir=self._prompt_dir)
        return [Message(role="user", text=text, images=(image,))]

    def context(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> dict[str, Any]:
        """The context block sent with the image: the request and the current cost."""
        return {
            "assistant": "camera",
            "query": query,
            "history": list(history),
            "cost": behavior_context(behavior),
        }

    def describe(
        self, image: bytes, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> CameraAnswer:
        """Describe ``image``; the answer's ``description`` feeds weight retrieval.

        Raises:
            AssistantError: If the image is unusable or no valid answer came.
            LLMError: If the model could not be reached or refused.
        """
        return self.ask(image, query, behavior, history=history).value

    def ask(
        self, image: bytes, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> Asked[CameraAnswer]:
        """Like :meth:`describe`, also reporting the number of calls made."""
        return ask_validated(
            self._llm,
            self.messages(image, query, behavior, history=history),
            CameraAnswer,
            _check,
            max_retries=self._max_retries,
            assistant="camera",
        )


def checked_image(image: object) -> bytes:
    """``image`` as bytes, if it is a PNG or JPEG image.

    Raises:
        AssistantError: If it is not.
    """
    if not isinstance(image, (bytes, bytearray)) or not image:
        raise AssistantError("the camera assistant needs the image as PNG or JPEG bytes")
    try:
        image_mime_type(bytes(image))
    except ConfigError as exc:
        raise AssistantError(f"the camera image cannot be sent: {exc}") from exc
    return bytes(image)


def check_camera(answer: CameraAnswer) -> CameraAnswer:
    """Validate a camera answer: 1 to 10 non-empty bullets, each short.

    Raises:
        AnswerRejected: Saying what to fix.
    """
    return _check(answer)


def _check(answer: CameraAnswer) -> CameraAnswer:
    bullets = [b for b in answer.bullets if b.strip()]
    if not bullets:
        raise AnswerRejected("give at least one non-empty bullet point")
    if len(bullets) > _MAX_BULLETS:
        raise AnswerRejected(f"give at most {_MAX_BULLETS} bullet points")
    long = [b for b in bullets if len(b) > _MAX_BULLET_CHARS]
    if long:
        raise AnswerRejected(f"keep each bullet under {_MAX_BULLET_CHARS} characters")
    return answer
