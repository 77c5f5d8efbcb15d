"""The offline client: finds the context block and hands it to the right answer."""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from heyrobot.assistants.offline._answers import (
    answer_capability,
    answer_cost_and_weights,
    answer_cost_generation,
    answer_weights,
)
from heyrobot.assistants.offline._scene import answer_camera
from heyrobot.errors import ConfigError, HeyRobotError, LLMError, LLMInvalidResponse, LLMRefusal
from heyrobot.llm import CallLog, CallStats, Message

T = TypeVar("T", bound=BaseModel)

__all__ = ["StubClient"]

_CONTEXT_BLOCK = re.compile(r"```context[ \t]*\r?\n(.*?)\r?\n[ \t]*```", re.DOTALL)


class StubClient:
    """Offline, deterministic :class:`~heyrobot.llm.LLMClient` for the four assistants.

    Args:
        delay_s: Seconds to sleep before each answer, to imitate a model's latency.
        model: The model name recorded in :attr:`calls`.

    Raises:
        ConfigError: If ``delay_s`` is negative.

    Example:
        >>> from heyrobot.assistants.offline import interpret_query
        >>> interpret_query("Don't go so fast.").speed < 0
        True
    """

    def __init__(self, *, delay_s: float = 0.0, model: str = "stub") -> None:
        if not delay_s >= 0.0:
            raise ConfigError(f"delay_s must be >= 0, got {delay_s!r}")
        self._delay_s = float(delay_s)
        self._model = model
        self._calls = CallLog()

    def __repr__(self) -> str:
        return f"StubClient(delay_s={self._delay_s})"

    @property
    def calls(self) -> tuple[CallStats, ...]:
        """Per-call statistics, oldest first."""
        return self._calls.snapshot()

    def complete(self, messages: Sequence[Message], response_model: type[T]) -> T:
        """Answer from the last context block in ``messages`` (and their images).

        Raises:
            LLMRefusal: If no message holds a context block, or the response model is not one
                the stub knows how to answer.
            LLMInvalidResponse: If the stub's answer does not validate (a stub bug).
            LLMError: If anything else goes wrong (the cause is chained).
        """
        started = time.monotonic()
        error: BaseException | None = None
        try:
            if self._delay_s:
                time.sleep(self._delay_s)
            context = _find_context(messages)
            kind = _assistant_kind(response_model)
            images = [img for m in messages for img in m.images]
            if kind == "capability":
                data = answer_capability(context)
            elif kind == "cost_generation":
                data = answer_cost_generation(context)
            elif kind == "weight_retrieval":
                data = answer_weights(context)
            elif kind == "cost_and_weights":
                data = answer_cost_and_weights(context)
            elif kind == "camera_and_weights":
                data = answer_camera_and_weights(context, images)
            else:
                data = answer_camera(context, images)
            try:
                return response_model.model_validate(data)
            except ValidationError as exc:
                raw = json.dumps(data)
                raise LLMInvalidResponse(
                    f"the stub's answer does not match {response_model.__name__}: {exc}",
                    raw_text=raw,
                    validation_error=str(exc),
                ) from exc
        except HeyRobotError as exc:
            error = exc
            raise
        except Exception as exc:  # a request the stub's parser did not foresee
            error = LLMError(
                f"the stub cannot answer this request ({type(exc).__name__}: {str(exc)[:200]})"
            )
            raise error from exc
        except BaseException as exc:
            error = exc
            raise
        finally:
            self._calls.record_local(
                model=self._model, response_model=response_model, started=started, error=error
            )


def _find_context(messages: Sequence[Message]) -> dict[str, Any]:
    for message in reversed(messages):
        blocks = _CONTEXT_BLOCK.findall(message.text)
        if blocks:
            try:
                data = json.loads(blocks[-1])
            except json.JSONDecodeError as exc:
                raise LLMRefusal(f"the stub cannot read the context block: {exc}") from exc
            if not isinstance(data, dict):
                raise LLMRefusal("the stub needs the context block to hold one JSON object")
            return data
    raise LLMRefusal(
        "the stub backend found no ```context block in the messages; it only answers the "
        "prompts of heyrobot's assistants"
    )


def answer_camera_and_weights(context: dict[str, Any], images: Sequence[bytes]) -> dict[str, Any]:
    """The camera answer, then the weight answer with its bullets as the request (the user's
    words join the history), as the two separate assistants are asked."""
    camera = answer_camera(context, images)
    description = "\n".join(f"- {b.strip()}" for b in camera["bullets"] if b.strip())
    history = [*list(context.get("history") or ()), str(context.get("query") or "")]
    weights = answer_weights(
        {**context, "query": description, "source": "camera", "history": history}
    )
    return {"camera": camera, "weights": weights}


def _assistant_kind(response_model: type[BaseModel]) -> str:
    fields = set(response_model.model_fields)
    if {"cost", "weights"} <= fields:
        return "cost_and_weights"
    if {"camera", "weights"} <= fields:
        return "camera_and_weights"
    if "route" in fields:
        return "capability"
    if "terms" in fields:
        return "cost_generation"
    if "ratings" in fields:
        return "weight_retrieval"
    if "bullets" in fields:
        return "camera"
    raise LLMRefusal(
        f"the stub does not know how to answer {response_model.__name__} (fields: "
        f"{', '.join(sorted(fields))})"
    )
