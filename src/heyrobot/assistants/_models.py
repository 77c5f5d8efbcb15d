"""Response models of the four assistants.

Every model is written for a strict JSON-schema structured output: every field is required,
no free-form mappings (lists of named items instead), and a short ``reason`` comes first so
the model states its reasoning before it commits to an answer.

Every field is bounded, so no answer can carry more than a few kilobytes into the rest of the
program. ``reason`` is shown to people only (summaries, logs): a longer one is cut to
:data:`MAX_REASON_CHARS` characters and the answer stays usable. Everything else is content:
a list longer than :data:`MAX_ITEMS`, a bullet longer than :data:`MAX_BULLET_CHARS` or a name
longer than :data:`MAX_NAME_CHARS` is rejected with a validation error, which the assistants
show the model so that it answers again. Numbers must be finite; ratings are integers, never
booleans or strings, and every number must be a JSON number (``"7"`` and ``true`` are
rejected, also in a cost's parameters).

The two combined answers, :class:`CostAndWeightsAnswer` and :class:`SceneAndWeightsAnswer`,
hold two of the answers above side by side: one round trip writes (or sees) and weighs, and
each part is validated exactly as the separate assistant validates it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, field_validator

from heyrobot.costs import CostSpec, ParamSpec, TermSpec

__all__ = [
    "MAX_BULLET_CHARS",
    "MAX_ITEMS",
    "MAX_NAME_CHARS",
    "MAX_REASON_CHARS",
    "CameraAnswer",
    "CapabilityAnswer",
    "CostAndWeightsAnswer",
    "CostGenerationAnswer",
    "ParamValue",
    "Rating",
    "Route",
    "SceneAndWeightsAnswer",
    "WeightAnswer",
]

MAX_REASON_CHARS = 2000
"""Longest ``reason`` kept; a longer one is cut (and marked with an ellipsis)."""
MAX_ITEMS = 64
"""Most items accepted in any list of an answer (terms, parameters, ratings, bullets)."""
MAX_BULLET_CHARS = 2000
"""Longest camera bullet accepted (the camera assistant asks for far shorter ones)."""
MAX_NAME_CHARS = 200
"""Longest term or parameter name accepted in a rating or a parameter value."""


def _cut_reason(value: str) -> str:
    if len(value) <= MAX_REASON_CHARS:
        return value
    return value[: MAX_REASON_CHARS - 1].rstrip() + "\u2026"


Reason = Annotated[str, AfterValidator(_cut_reason)]
"""Free text for people: cut to :data:`MAX_REASON_CHARS` characters."""
Name = Annotated[str, Field(max_length=MAX_NAME_CHARS)]


def _an_integer(value: object) -> object:
    # Lax pydantic turns true into 1, "7" into 7 and 7.0 into 7; a rating is an integer.
    if isinstance(value, bool):
        raise ValueError("a rating must be an integer, not true or false")
    if isinstance(value, str):
        raise ValueError(f"a rating must be an integer, not the string {value[:20]!r}")
    if isinstance(value, float):
        raise ValueError(f"a rating must be an integer, not {value!r}")
    return value


def _a_number(value: object) -> object:
    if isinstance(value, bool):
        raise ValueError("a value must be a number, not true or false")
    if isinstance(value, str):
        raise ValueError(f"a value must be a number, not the string {value[:20]!r}")
    return value


RatingValue = Annotated[
    int,
    BeforeValidator(_an_integer),
    Field(strict=True, json_schema_extra={"minimum": 0, "maximum": 10}),
]
"""An integer rating: a JSON integer only (``true``, ``"7"`` and ``7.0`` are rejected). The
schema asks for 0..10; the range is checked where the rating is applied
(:func:`~heyrobot.assistants.apply_weights`), which names the term in its complaint."""
Number = Annotated[float, BeforeValidator(_a_number), Field(strict=True)]
"""A finite JSON number (integers are accepted; ``true`` and ``"1.5"`` are not)."""

_PARAM_NUMBERS = ("value", "min", "max")


def _numbers_are_numbers(params: object) -> object:
    """Reject parameters whose value or bounds are not JSON numbers (before pydantic's lax
    float conversion turns ``"3"`` into 3.0 and ``true`` into 1.0)."""
    if not isinstance(params, (list, tuple)):
        return params
    for index, item in enumerate(params):
        if not isinstance(item, Mapping):
            continue
        for key in _PARAM_NUMBERS:
            value = item.get(key)
            if key in item and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise ValueError(
                    f"params[{index}].{key} must be a number, not {type(value).__name__} {value!r}"
                )
    return params


Route = Literal["new_cost", "perceive", "update"]
"""Where the capability assistant sends a query."""


class _Answer(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class CapabilityAnswer(_Answer):
    """Whether the current cost can satisfy the query, and where the query goes next."""

    reason: Reason
    """One sentence: what the query needs and whether the current cost has it."""
    route: Route
    """``"new_cost"``, ``"perceive"`` or ``"update"``."""


class CostGenerationAnswer(_Answer):
    """A new cost function for the query."""

    reason: Reason
    """One sentence: which terms the query needs and why."""
    terms: Annotated[tuple[TermSpec, ...], Field(max_length=MAX_ITEMS)]
    """The terms of the cost (velocity, acceleration and angular velocity always included)."""
    params: Annotated[tuple[ParamSpec, ...], Field(max_length=MAX_ITEMS)]
    """Tunable parameters the terms use (``v_ref`` and, where used, ``d_safe`` and others)."""

    _check_numbers = field_validator("params", mode="before")(_numbers_are_numbers)

    def to_spec(self) -> CostSpec:
        """The answer as a :class:`~heyrobot.costs.CostSpec` (not yet validated)."""
        return CostSpec(terms=self.terms, params=self.params)


class CameraAnswer(_Answer):
    """What the camera image means for driving there."""

    reason: Reason
    """One sentence: what is visible in the image."""
    bullets: Annotated[
        tuple[Annotated[str, Field(max_length=MAX_BULLET_CHARS)], ...],
        Field(max_length=MAX_ITEMS),
    ]
    """Short bullet points for the robot's motion (narrow or open, crowded or empty, place)."""

    @property
    def description(self) -> str:
        """The bullets as one text, the query handed to weight retrieval."""
        return "\n".join(f"- {b.strip()}" for b in self.bullets if b.strip())


class Rating(_Answer):
    """The importance rating of one cost term."""

    term: Name
    """Name of the term, exactly as in the cost."""
    rating: RatingValue
    """Importance from 0 (no effect) to 10 (most important)."""


class ParamValue(_Answer):
    """The new value of one tunable parameter."""

    name: Name
    """Name of the parameter, exactly as in the cost."""
    value: Number
    """New value, in the parameter's unit, within its bounds."""


class WeightAnswer(_Answer):
    """Importance ratings of every term and values of the tunable parameters."""

    reason: Reason
    """One sentence: what the query asks for and which terms and parameters it affects."""
    ratings: Annotated[tuple[Rating, ...], Field(max_length=MAX_ITEMS)]
    """One rating per term of the cost."""
    params: Annotated[tuple[ParamValue, ...], Field(max_length=MAX_ITEMS)]
    """One value per tunable parameter of the cost."""


class CostAndWeightsAnswer(_Answer):
    """A new cost and its ratings and parameter values, written in one answer.

    ``cost`` is what the cost generation assistant answers; ``weights`` is what the weight
    retrieval assistant would answer for that new cost (one rating per term of ``cost``, one
    value per parameter). The two parts are checked as the two assistants check them.
    """

    cost: CostGenerationAnswer
    """The new cost (the cost generation assistant's answer)."""
    weights: WeightAnswer
    """The ratings and parameter values of the new cost (the weight retrieval answer)."""


class SceneAndWeightsAnswer(_Answer):
    """A description of the camera image and the current cost weighed for it, in one answer.

    ``camera`` is what the camera assistant answers; ``weights`` is what the weight retrieval
    assistant would answer with that description as its request.
    """

    camera: CameraAnswer
    """The camera assistant's description."""
    weights: WeightAnswer
    """The ratings and parameter values of the current cost for the description."""
