"""The cost generation assistant: a new cost function for a new task."""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from heyrobot.assistants._base import (
    DEFAULT_MAX_RETRIES,
    AnswerRejected,
    Asked,
    AssistantBase,
    ask_validated,
    behavior_context,
    render_prompt,
)
from heyrobot.assistants._models import CostGenerationAnswer
from heyrobot.costs import (
    BUILTIN_PARAMS,
    DEFAULT_LIMITS,
    FUNCTIONS,
    MANDATORY_TEMPLATES,
    Behavior,
    CompiledCost,
    CostLimits,
    CostSpec,
    builtin_param,
    compile_cost,
    library_terms,
    normalize_spec,
    symbol_reference,
)
from heyrobot.errors import ConfigError
from heyrobot.llm import LLMClient, Message

__all__ = ["CostGenerationAssistant", "GeneratedCost", "compile_cached"]

_CACHE_SIZE = 64
_cache: OrderedDict[tuple[str, int, CostLimits], CompiledCost] = OrderedDict()
_cache_lock = threading.Lock()


def compile_cached(
    spec: CostSpec, *, n_humans: int = 6, limits: CostLimits = DEFAULT_LIMITS
) -> CompiledCost:
    """:func:`~heyrobot.costs.compile_cost`, memoised on the cost's structure.

    Parameter values do not change the compiled structure, so a spec that only differs in
    values reuses the validated compilation (the returned ``spec`` is the first one compiled).

    Raises:
        CostSpecError: If the spec is rejected.
    """
    key = (normalize_spec(spec, limits=limits, n_humans=n_humans).structure_key(), n_humans,
           limits)
    with _cache_lock:
        hit = _cache.get(key)
        if hit is not None:
            _cache.move_to_end(key)
            return hit
    compiled = compile_cost(spec, n_humans=n_humans, limits=limits)
    with _cache_lock:
        _cache[key] = compiled
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return compiled


@dataclass(frozen=True, kw_only=True)
class GeneratedCost:
    """A validated new cost."""

    answer: CostGenerationAnswer
    """What the model answered."""
    spec: CostSpec
    """The answer as a normalised spec (mandatory terms added, parameters clamped)."""


class CostGenerationAssistant(AssistantBase):
    """Writes a new :class:`~heyrobot.costs.CostSpec` for a query.

    Answers are compiled with the allowlisted cost compiler; a rejected cost (unknown
    symbols, forbidden syntax, negative or non-finite terms...) is sent back to the model with
    the compiler's message, at most ``max_retries`` times.

    Args:
        llm: The language model.
        max_retries: Retries after an invalid answer.
        limits: Bounds of the built-in parameters and validation region.
        n_humans: Human slots of the MPC context.
        prompt_dir: A directory whose ``cost_generation.md`` overrides the packaged prompt.

    Raises:
        ConfigError: For an invalid ``max_retries`` or ``n_humans``.
    """

    prompt_name = "cost_generation"

    def __init__(
        self,
        llm: LLMClient,
        *,
        max_retries: int = DEFAULT_MAX_RETRIES,
        limits: CostLimits = DEFAULT_LIMITS,
        n_humans: int = 6,
        prompt_dir: str | os.PathLike[str] | None = None,
    ) -> None:
        if isinstance(n_humans, bool) or not isinstance(n_humans, int) or n_humans < 1:
            raise ConfigError(f"n_humans must be a positive integer, got {n_humans!r}")
        super().__init__(llm, max_retries=max_retries, prompt_dir=prompt_dir)
        self._limits = limits
        self._n_humans = n_humans

    def messages(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> list[Message]:
        """The messages sent for ``query``."""
        context: dict[str, Any] = {
            "assistant": "cost_generation",
            "query": query,
            "history": list(history),
            "cost": behavior_context(behavior),
            "templates": [
                {"name": t.template, "formula": t.formula, "description": t.description}
                for t in library_terms()
            ],
            "mandatory": list(MANDATORY_TEMPLATES),
            "symbols": [
                {"name": s.name, "unit": s.unit, "description": s.description}
                for s in symbol_reference(self._n_humans)
            ],
            "functions": [f"{name}/{arity}" for name, arity in FUNCTIONS.items()],
            "builtin_params": [
                {
                    "name": p.name,
                    "value": p.value,
                    "min": p.min,
                    "max": p.max,
                    "unit": p.unit,
                    "description": p.description,
                }
                for p in (builtin_param(n, limits=self._limits) for n in BUILTIN_PARAMS)
            ],
        }
        text = render_prompt(self.prompt_name, context, prompt_dir=self._prompt_dir)
        return [Message(role="user", text=text)]

    def generate(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> GeneratedCost:
        """A new cost for ``query``.

        Raises:
            AssistantError: If no valid cost came within the retries.
            LLMError: If the model could not be reached or refused.
        """
        return self.ask(query, behavior, history=history).value

    def ask(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> Asked[GeneratedCost]:
        """Like :meth:`generate`, also reporting the number of calls made."""
        return ask_validated(
            self._llm,
            self.messages(query, behavior, history=history),
            CostGenerationAnswer,
            self._check,
            max_retries=self._max_retries,
            assistant="cost generation",
        )

    def _check(self, answer: CostGenerationAnswer) -> GeneratedCost:
        if not answer.terms:
            raise AnswerRejected("the cost has no terms: give at least the task's terms")
        spec = answer.to_spec()
        compile_cached(spec, n_humans=self._n_humans, limits=self._limits)
        normalized = normalize_spec(spec, limits=self._limits, n_humans=self._n_humans)
        return GeneratedCost(answer=answer, spec=normalized)
