"""What every assistant shares: its prompt, the context block, and validated retries."""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from pydantic import BaseModel

from heyrobot.costs import Behavior, CostSpec
from heyrobot.errors import (
    AssistantError,
    ConfigError,
    CostSpecError,
    HeyRobotError,
    LLMInvalidResponse,
)
from heyrobot.llm import LLMClient, Message, load_prompt

__all__ = ["AnswerRejected", "Asked", "ask_validated", "cost_context", "render_prompt"]

_log = logging.getLogger(__name__)

A = TypeVar("A", bound=BaseModel)
R = TypeVar("R")

CONTEXT_FENCE = "```context"
"""How the machine-readable context block at the end of every prompt opens."""

DEFAULT_MAX_RETRIES = 2
"""Retries after an invalid answer (so at most three calls per assistant)."""


class AnswerRejected(ValueError):
    """An answer parsed but failed an assistant's semantic check (fed back to the model)."""


@dataclass(frozen=True, kw_only=True)
class Asked(Generic[R]):
    """A validated result and how many calls it took."""

    value: R
    """The validated result."""
    attempts: int
    """Number of LLM calls made, including the rejected ones."""


def check_retries(max_retries: int) -> int:
    """Validate a retry count.

    Raises:
        ConfigError: If it is not an integer from 0 to 10.
    """
    if (
        isinstance(max_retries, bool)
        or not isinstance(max_retries, int)
        or not (0 <= max_retries <= 10)
    ):
        raise ConfigError(f"max_retries must be an integer from 0 to 10, got {max_retries!r}")
    return max_retries


def render_prompt(
    name: str,
    context: Mapping[str, Any],
    *,
    prompt_dir: str | os.PathLike[str] | None,
    **parts: str,
) -> str:
    """Render prompt ``name`` with ``context`` as the JSON of its context block (and any
    other placeholder filled from ``parts``)."""
    text = json.dumps(context, indent=1, ensure_ascii=False, allow_nan=False)
    return load_prompt(name, override_dir=prompt_dir).render(context=text, **parts)


def cost_context(
    spec: CostSpec,
    *,
    ratings: Mapping[str, int | None] | None = None,
) -> dict[str, Any]:
    """The current cost for a context block: its source, terms and parameters.

    Args:
        spec: The (normalised) cost.
        ratings: If given, each term's current rating (``None`` for a term not rated yet).
    """
    terms: list[dict[str, Any]] = []
    for term in spec.terms:
        item: dict[str, Any] = {
            "name": term.name,
            "template": term.template,
            "expr": term.expr,
            "description": term.description,
        }
        if ratings is not None:
            item["rating"] = ratings.get(term.name)
        terms.append(item)
    params = [
        {
            "name": p.name,
            "value": p.value,
            "min": p.min,
            "max": p.max,
            "unit": p.unit,
            "description": p.description,
        }
        for p in spec.params
    ]
    return {"source": spec.to_source(), "terms": terms, "params": params}


def behavior_context(behavior: Behavior) -> dict[str, Any]:
    """The cost of ``behavior`` for a context block (without ratings)."""
    return cost_context(behavior.spec)


_MAX_FEEDBACK_CHARS = 4000
"""How much of a rejected answer, and of the problem with it, is shown back to the model."""


def _bounded(text: str | None, limit: int) -> str:
    if not text:
        return ""
    return text if len(text) <= limit else text[:limit] + " ...(cut)"


def ask_validated(
    llm: LLMClient,
    messages: Sequence[Message],
    response_model: type[A],
    validate: Callable[[A], R],
    *,
    max_retries: int,
    assistant: str,
) -> Asked[R]:
    """Ask ``llm`` and validate the answer; retry with the error fed back.

    An answer that does not parse (:class:`~heyrobot.errors.LLMInvalidResponse`) or that
    ``validate`` rejects (:class:`AnswerRejected`, :class:`~heyrobot.errors.CostSpecError`)
    is shown back to the model with what was wrong, at most ``max_retries`` times.

    Raises:
        AssistantError: If no answer was valid; the last problem is the ``__cause__``.
        LLMError: Transport errors, unchanged.
    """
    conversation = list(messages)
    problem = ""
    last: Exception | None = None
    for attempt in range(1, max_retries + 2):
        try:
            answer = llm.complete(conversation, response_model)
        except LLMInvalidResponse as exc:
            raw, problem, last = exc.raw_text, exc.validation_error or str(exc), exc
        except HeyRobotError:
            raise
        except Exception as exc:  # a client that breaks the LLMClient contract
            raise AssistantError(
                f"the {assistant} assistant's language model failed unexpectedly: "
                f"{type(exc).__name__}"
            ) from exc
        else:
            try:
                return Asked(value=validate(answer), attempts=attempt)
            except (AnswerRejected, CostSpecError, ValueError) as exc:
                raw, problem, last = answer.model_dump_json(), str(exc), exc
        raw = _bounded(raw, _MAX_FEEDBACK_CHARS)
        problem = _bounded(problem, _MAX_FEEDBACK_CHARS)
        _log.info("%s answer %d rejected: %s", assistant, attempt, problem)
        conversation.append(Message(role="assistant", text=raw or "(empty answer)"))
        conversation.append(
            Message(
                role="user",
                text=(
                    f"Your answer was rejected: {problem}\n"
                    "Fix this and answer again with the complete JSON object."
                ),
            )
        )
    raise AssistantError(
        f"the {assistant} assistant gave no valid answer in {max_retries + 1} attempt(s); "
        f"last problem: {problem}"
    ) from last


class AssistantBase:
    """What every assistant holds: the language model, the retry budget and the prompt.

    Args:
        llm: The language model.
        max_retries: Retries after an invalid answer.
        prompt_dir: A directory whose prompt file (``<prompt_name>.md``) overrides the
            packaged one.

    Raises:
        ConfigError: For an invalid ``max_retries``.
    """

    prompt_name: str = ""
    """Name of the assistant's prompt file in ``prompts/`` (without ``.md``)."""

    def __init__(
        self,
        llm: LLMClient,
        *,
        max_retries: int = DEFAULT_MAX_RETRIES,
        prompt_dir: str | os.PathLike[str] | None = None,
    ) -> None:
        self._llm = llm
        self._max_retries = check_retries(max_retries)
        self._prompt_dir = prompt_dir

    def instructions(self) -> str:
        """The assistant's prompt without its context block.

        A request that asks two assistants at once (one round trip) quotes each one's
        instructions and ends with one context block for both.

        Raises:
            PromptError: If the prompt cannot be loaded.
        """
        text = load_prompt(self.prompt_name, override_dir=self._prompt_dir).text
        cut = text.rfind(CONTEXT_FENCE)
        return (text[:cut] if cut >= 0 else text).strip()
