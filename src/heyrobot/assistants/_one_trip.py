"""Two assistants' work in one round trip: a new cost with its weights, or a camera
description with the weights it implies.

The paper chains its assistants: the weight retrieval assistant rates a new cost only after
the cost generation assistant has written it, and a camera description only after the camera
assistant has given it. Each link is a round trip to the model. Here one request carries both
assistants' instructions (each quoted from its own prompt, :meth:`AssistantBase.instructions`)
and one context block, and the answer holds both answers side by side
(:class:`~heyrobot.assistants.CostAndWeightsAnswer`,
:class:`~heyrobot.assistants.SceneAndWeightsAnswer`). Each part is validated exactly as its
own assistant validates it; a problem in either part is sent back to the model, which answers
both again.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from heyrobot.assistants._base import (
    AnswerRejected,
    Asked,
    ask_validated,
    check_retries,
    cost_context,
    render_prompt,
)
from heyrobot.assistants._camera import CameraAssistant, check_camera, checked_image
from heyrobot.assistants._cost_generation import (
    CostGenerationAssistant,
    Draft,
    GeneratedCost,
    carry_over,
)
from heyrobot.assistants._models import (
    CameraAnswer,
    CostAndWeightsAnswer,
    SceneAndWeightsAnswer,
)
from heyrobot.assistants._weight_retrieval import (
    ClampedParam,
    RetrievedWeights,
    WeightRetrievalAssistant,
    apply_weights,
    weights_context,
)
from heyrobot.costs import Behavior, CostLimits
from heyrobot.errors import CostSpecError
from heyrobot.llm import LLMClient, Message

__all__ = ["OneTrip", "RatedScene", "WeightedCost", "new_cost_clamps"]

COST_AND_WEIGHTS_PROMPT = "cost_and_weights"
"""The prompt that asks for a new cost and its weights at once."""
CAMERA_AND_WEIGHTS_PROMPT = "camera_and_weights"
"""The prompt that asks for a camera description and the weights it implies at once."""


@dataclass(frozen=True, kw_only=True)
class WeightedCost:
    """A validated new cost with its ratings and parameter values."""

    generated: GeneratedCost
    """The cost part, as the cost generation assistant validates it."""
    draft: Draft
    """The new cost with what carried over from the current behaviour, before weighing."""
    weights: RetrievedWeights
    """The weights part applied to the draft: the new behaviour."""

    @property
    def clamps(self) -> tuple[ClampedParam, ...]:
        """Values asked for outside their bounds, and the values used instead."""
        return new_cost_clamps(self.generated, self.draft, self.weights)


@dataclass(frozen=True, kw_only=True)
class RatedScene:
    """A validated camera description with the weights of the current cost for it."""

    camera: CameraAnswer
    """The camera part, as the camera assistant validates it."""
    weights: RetrievedWeights
    """The weights part applied to the current behaviour: the new behaviour."""


def new_cost_clamps(
    generated: GeneratedCost, draft: Draft, weights: RetrievedWeights
) -> tuple[ClampedParam, ...]:
    """The clamped values of a new cost: the weight answer's, and those of the generated
    cost that still count (neither carried over nor set again by the weight answer)."""
    answered = {p.name for p in weights.answer.params}
    kept = tuple(
        c for c in generated.clamps if c.name not in draft.carried_params and c.name not in answered
    )
    return (*kept, *weights.clamps)


class OneTrip:
    """Asks for a new cost and its weights, or a camera description and its weights, at once.

    Args:
        llm: The language model.
        generation: The cost generation assistant (its instructions, context and checks).
        camera: The camera assistant.
        weights: The weight retrieval assistant.
        limits: Bounds of the built-in parameters (for the draft of a new cost).
        max_retries: Retries after an invalid answer.
        prompt_dir: A directory whose prompt files override the packaged ones.

    Raises:
        ConfigError: For an invalid ``max_retries``.
    """

    def __init__(
        self,
        llm: LLMClient,
        *,
        generation: CostGenerationAssistant,
        camera: CameraAssistant,
        weights: WeightRetrievalAssistant,
        limits: CostLimits,
        max_retries: int,
        prompt_dir: str | os.PathLike[str] | None = None,
    ) -> None:
        self._llm = llm
        self._generation = generation
        self._camera = camera
        self._weights = weights
        self._limits = limits
        self._max_retries = check_retries(max_retries)
        self._prompt_dir = prompt_dir

    def cost_messages(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> list[Message]:
        """The request for a new cost and its weights: the cost generation context, with
        the current cost's ratings (what a kept term starts from)."""
        context: dict[str, Any] = {
            **self._generation.context(query, behavior, history=history),
            "assistant": COST_AND_WEIGHTS_PROMPT,
            "cost": cost_context(behavior.spec, ratings=behavior.ratings),
        }
        text = render_prompt(
            COST_AND_WEIGHTS_PROMPT,
            context,
            prompt_dir=self._prompt_dir,
            cost_generation=self._generation.instructions(),
            weight_retrieval=self._weights.instructions(),
        )
        return [Message(role="user", text=text)]

    def ask_cost(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> Asked[WeightedCost]:
        """A new cost for ``query`` and its weights, in one round trip (plus retries).

        Raises:
            AssistantError: If no valid answer came within the retries.
            LLMError: If the model could not be reached or refused.
        """

        def check(answer: CostAndWeightsAnswer) -> WeightedCost:
            try:
                generated = self._generation.check(answer.cost)
            except (AnswerRejected, CostSpecError, ValueError) as exc:
                raise AnswerRejected(f"in `cost`: {exc}") from exc
            draft = carry_over(behavior, generated, self._limits)
            try:
                weights = apply_weights(answer.weights, draft.behavior)
            except AnswerRejected as exc:
                raise AnswerRejected(f"in `weights`: {exc}") from exc
            return WeightedCost(generated=generated, draft=draft, weights=weights)

        return ask_validated(
            self._llm,
            self.cost_messages(query, behavior, history=history),
            CostAndWeightsAnswer,
            check,
            max_retries=self._max_retries,
            assistant="cost generation and weight retrieval",
        )

    def scene_messages(
        self, image: bytes, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> list[Message]:
        """The request for a camera description and the current cost's weights for it.

        Raises:
            AssistantError: If ``image`` is not PNG or JPEG bytes.
        """
        image = checked_image(image)
        context = {
            **weights_context(query, behavior, history=history, source="camera"),
            "assistant": CAMERA_AND_WEIGHTS_PROMPT,
        }
        text = render_prompt(
            CAMERA_AND_WEIGHTS_PROMPT,
            context,
            prompt_dir=self._prompt_dir,
            camera=self._camera.instructions(),
            weight_retrieval=self._weights.instructions(),
        )
        return [Message(role="user", text=text, images=(image,))]

    def ask_scene(
        self, image: bytes, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> Asked[RatedScene]:
        """A description of ``image`` and the weights it implies, in one round trip.

        Raises:
            AssistantError: If the image is unusable or no valid answer came.
            LLMError: If the model could not be reached or refused.
        """

        def check(answer: SceneAndWeightsAnswer) -> RatedScene:
            try:
                camera = check_camera(answer.camera)
            except AnswerRejected as exc:
                raise AnswerRejected(f"in `camera`: {exc}") from exc
            try:
                weights = apply_weights(answer.weights, behavior)
            except AnswerRejected as exc:
                raise AnswerRejected(f"in `weights`: {exc}") from exc
            return RatedScene(camera=camera, weights=weights)

        return ask_validated(
            self._llm,
            self.scene_messages(image, query, behavior, history=history),
            SceneAndWeightsAnswer,
            check,
            max_retries=self._max_retries,
            assistant="camera and weight retrieval",
        )
