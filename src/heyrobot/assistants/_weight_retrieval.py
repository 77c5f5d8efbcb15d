"""The weight retrieval assistant: importance ratings and parameter values for a query."""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from heyrobot.assistants._base import (
    AnswerRejected,
    Asked,
    AssistantBase,
    ask_validated,
    cost_context,
    render_prompt,
)
from heyrobot.assistants._models import WeightAnswer
from heyrobot.costs import MAX_RATING, Behavior
from heyrobot.llm import Message

__all__ = [
    "ClampedParam",
    "RetrievedWeights",
    "WeightRetrievalAssistant",
    "apply_weights",
    "clamp_note",
    "weights_context",
]

QuerySource = Literal["user", "camera"]
"""Where the query text comes from: the user, or the camera assistant's description."""


@dataclass(frozen=True, kw_only=True)
class ClampedParam:
    """A parameter value a model asked for that lies outside the parameter's bounds.

    Bounds of built-in parameters come from the robot (:class:`~heyrobot.costs.CostLimits`),
    never from the model, so "keep 50 m" becomes the largest safe distance the robot allows;
    the outcome says so instead of pretending the request was met.
    """

    name: str
    """The parameter."""
    asked: float
    """The value the model answered."""
    value: float
    """The value used: ``asked`` clamped to ``[low, high]``."""
    low: float
    """The parameter's lower bound."""
    high: float
    """The parameter's upper bound."""
    unit: str
    """The parameter's unit (``"-"`` for none)."""

    def describe(self) -> str:
        """One phrase, e.g. ``"d_safe 50 m is above its bound 3 m: set to 3 m"``."""
        unit = f" {self.unit}" if self.unit and self.unit != "-" else ""
        side, bound = ("above", self.high) if self.asked > self.high else ("below", self.low)
        return (
            f"{self.name} {_number(self.asked)}{unit} is {side} its bound "
            f"{_number(bound)}{unit}: set to {_number(self.value)}{unit}"
        )


def _number(value: float) -> str:
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.4g}"


def clamp_note(clamps: Sequence[ClampedParam]) -> str:
    """The sentence a summary adds for clamped values (empty when there are none)."""
    if not clamps:
        return ""
    return "Not as asked: " + "; ".join(c.describe() for c in clamps) + "."


@dataclass(frozen=True, kw_only=True)
class RetrievedWeights:
    """A validated answer applied to the cost."""

    answer: WeightAnswer
    """What the model answered."""
    behavior: Behavior
    """The new behaviour: the same cost with the new ratings and (clamped) parameters."""
    clamps: tuple[ClampedParam, ...] = ()
    """Answered values that were outside their bounds, and the values used instead."""

    @property
    def clamped(self) -> tuple[str, ...]:
        """Names of the parameters in :attr:`clamps`."""
        return tuple(c.name for c in self.clamps)


def weights_context(
    query: str,
    behavior: Behavior,
    *,
    history: Sequence[str] = (),
    source: QuerySource = "user",
    new_terms: Collection[str] = (),
) -> dict[str, Any]:
    """The weight retrieval assistant's context block: the request and the rated cost.

    Terms in ``new_terms`` are shown with a ``null`` rating (never rated yet).
    """
    ratings: dict[str, int | None] = {
        name: (None if name in new_terms else rating) for name, rating in behavior.ratings.items()
    }
    return {
        "assistant": "weight_retrieval",
        "query": query,
        "source": source,
        "history": list(history),
        "cost": cost_context(behavior.spec, ratings=ratings),
    }


class WeightRetrievalAssistant(AssistantBase):
    """Rates every term 0-10 (``w = z / mean(z)``) and sets the tunable parameters.

    Args:
        llm: The language model.
        max_retries: Retries after an invalid answer.
        prompt_dir: A directory whose ``weight_retrieval.md`` overrides the packaged prompt.

    Raises:
        ConfigError: For an invalid ``max_retries``.
    """

    prompt_name = "weight_retrieval"

    def messages(
        self,
        query: str,
        behavior: Behavior,
        *,
        history: Sequence[str] = (),
        source: QuerySource = "user",
        new_terms: Collection[str] = (),
    ) -> list[Message]:
        """The messages sent for ``query``."""
        context = weights_context(
            query, behavior, history=history, source=source, new_terms=new_terms
        )
        text = render_prompt(self.prompt_name, context, prompt_dir=self._prompt_dir)
        return [Message(role="user", text=text)]

    def retrieve(
        self,
        query: str,
        behavior: Behavior,
        *,
        history: Sequence[str] = (),
        source: QuerySource = "user",
        new_terms: Collection[str] = (),
    ) -> RetrievedWeights:
        """New ratings and parameter values of ``behavior``'s cost for ``query``.

        Args:
            query: The user's request, or the camera description.
            behavior: The cost with its current ratings and parameter values.
            history: Earlier queries, oldest first.
            source: ``"camera"`` when ``query`` is a camera description.
            new_terms: Terms of a just-generated cost that were never rated (shown as such).

        Raises:
            AssistantError: If no valid answer came within the retries.
            LLMError: If the model could not be reached or refused.
        """
        return self.ask(query, behavior, history=history, source=source, new_terms=new_terms).value

    def ask(
        self,
        query: str,
        behavior: Behavior,
        *,
        history: Sequence[str] = (),
        source: QuerySource = "user",
        new_terms: Collection[str] = (),
    ) -> Asked[RetrievedWeights]:
        """Like :meth:`retrieve`, also reporting the number of calls made."""

        def check(answer: WeightAnswer) -> RetrievedWeights:
            return apply_weights(answer, behavior)

        return ask_validated(
            self._llm,
            self.messages(query, behavior, history=history, source=source, new_terms=new_terms),
            WeightAnswer,
            check,
            max_retries=self._max_retries,
            assistant="weight retrieval",
        )


def apply_weights(answer: WeightAnswer, behavior: Behavior) -> RetrievedWeights:
    """Check ``answer`` against ``behavior``'s cost and apply it.

    Every term must be rated exactly once with an integer from 0 to 10 (not all 0); parameter
    names must exist; values must be finite numbers and are clamped to the bounds (each
    clamped value is reported in :attr:`RetrievedWeights.clamps`). Parameters the answer
    leaves out keep their value. The checks hold also for an answer built without
    validation (``model_construct``).

    Raises:
        AnswerRejected: Naming every problem found.
    """
    terms = list(behavior.ratings)
    problems: list[str] = []
    ratings: dict[str, int] = {}
    for item in answer.ratings:
        if item.term not in behavior.ratings:
            problems.append(f"unknown term {item.term!r}")
        elif item.term in ratings:
            problems.append(f"term {item.term!r} is rated twice")
        elif isinstance(item.rating, bool) or not isinstance(item.rating, int):
            problems.append(f"the rating of {item.term!r} must be an integer from 0 to 10")
        elif not 0 <= item.rating <= MAX_RATING:
            problems.append(
                f"the rating of {item.term!r} is {item.rating}, outside 0..{MAX_RATING}"
            )
        else:
            ratings[item.term] = item.rating
    missing = [
        name
        for name in terms
        if name not in ratings and not any(r.term == name for r in answer.ratings)
    ]
    if missing:
        problems.append(f"no rating for {', '.join(missing)}")
    if ratings and len(ratings) == len(terms) and not any(ratings.values()):
        problems.append("all ratings are 0; rate at least one term above 0")
    declared = {p.name: p for p in behavior.spec.params}
    params: dict[str, float] = {}
    clamped: list[ClampedParam] = []
    for value in answer.params:
        if value.name not in declared:
            problems.append(f"unknown parameter {value.name!r}")
        elif value.name in params:
            problems.append(f"parameter {value.name!r} is given twice")
        elif (
            isinstance(value.value, bool)
            or not isinstance(value.value, (int, float))
            or not math.isfinite(value.value)
        ):
            problems.append(f"parameter {value.name!r} must be a finite number")
        else:
            spec = declared[value.name]
            params[value.name] = spec.clamped(value.value)
            if not spec.min <= value.value <= spec.max:
                clamped.append(
                    ClampedParam(
                        name=value.name,
                        asked=value.value,
                        value=params[value.name],
                        low=spec.min,
                        high=spec.max,
                        unit=spec.unit,
                    )
                )
    if problems:
        raise AnswerRejected(
            "; ".join(problems)
            + f". The terms are {', '.join(terms)}; the parameters are "
            + (", ".join(declared) or "none")
            + "."
        )
    new = behavior.with_ratings(ratings).with_params(params)
    return RetrievedWeights(answer=answer, behavior=new, clamps=tuple(clamped))
