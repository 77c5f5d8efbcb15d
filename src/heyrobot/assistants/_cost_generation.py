"""The cost generation assistant: a new cost function for a new task."""

from __future__ import annotations

import math
import os
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

from heyrobot._validate import is_int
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
from heyrobot.assistants._weight_retrieval import ClampedParam
from heyrobot.costs import (
    BUILTIN_PARAMS,
    DEFAULT_LIMITS,
    FUNCTIONS,
    MANDATORY_TEMPLATES,
    Behavior,
    CompiledCost,
    CostLimits,
    CostSpec,
    TemplateScaling,
    builtin_param,
    compile_cost,
    library_terms,
    normalize_spec,
    symbol_reference,
    template_formula,
)
from heyrobot.errors import ConfigError
from heyrobot.llm import LLMClient, Message

__all__ = [
    "PAPER_TEMPLATES",
    "CostGenerationAssistant",
    "Draft",
    "GeneratedCost",
    "TemplateSet",
    "carry_over",
    "compile_cached",
    "offered_templates",
]

TemplateSet = Literal["full", "paper"]
"""Which library terms the cost generation assistant offers as ready templates: ``"full"``
(the whole library) or ``"paper"`` (only the paper's base terms; human following, keeping
away from people and a safe distance must then be written as expressions)."""

PAPER_TEMPLATES: tuple[str, ...] = (
    "contour",
    "lag",
    "goal",
    "velocity",
    "acceleration",
    "angular_velocity",
)
"""The terms the paper gives its cost generation assistant: J_c, J_l, J_g, J_v, J_a and
J_omega (section "Cost Generation Assistant")."""


def offered_templates(templates: TemplateSet = "full") -> tuple[str, ...]:
    """The template names a template set offers, in library order.

    Raises:
        ConfigError: For an unknown set.
    """
    if templates not in get_args(TemplateSet):
        raise ConfigError(f"templates must be 'full' or 'paper', got {templates!r}")
    names = tuple(t.template for t in library_terms())
    return names if templates == "full" else tuple(n for n in names if n in PAPER_TEMPLATES)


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
    key = (normalize_spec(spec, limits=limits, n_humans=n_humans).structure_key(), n_humans, limits)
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
    clamps: tuple[ClampedParam, ...] = ()
    """Answered parameter values outside their bounds, and the values used instead."""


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
        templates: The library terms offered as ready templates (see :data:`TemplateSet`);
            an answer naming a template that is not offered is sent back to the model.

    Raises:
        ConfigError: For an invalid ``max_retries``, ``n_humans`` or ``templates``.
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
        templates: TemplateSet = "full",
    ) -> None:
        if not is_int(n_humans) or n_humans < 1:
            raise ConfigError(f"n_humans must be a positive integer, got {n_humans!r}")
        self._offered = offered_templates(templates)
        super().__init__(llm, max_retries=max_retries, prompt_dir=prompt_dir)
        self._limits = limits
        self._n_humans = n_humans
        self.templates: TemplateSet = templates
        self._scaling: TemplateScaling = "paper" if templates == "paper" else "library"
        """The template set offered."""

    def messages(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> list[Message]:
        """The messages sent for ``query``."""
        context = self.context(query, behavior, history=history)
        text = render_prompt(self.prompt_name, context, prompt_dir=self._prompt_dir)
        return [Message(role="user", text=text)]

    def context(
        self, query: str, behavior: Behavior, *, history: Sequence[str] = ()
    ) -> dict[str, Any]:
        """The context block for ``query``: the request, the current cost, the offered
        templates, the symbols, functions and built-in parameters."""
        return {
            "assistant": "cost_generation",
            "query": query,
            "history": list(history),
            "cost": behavior_context(behavior),
            "templates": [
                {
                    "name": t.template,
                    "formula": template_formula(t.template, self._scaling),
                    "description": t.description,
                }
                for t in library_terms()
                if t.template in self._offered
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
                for p in (builtin_param(n, limits=self._limits) for n in self._builtins())
            ],
        }

    def _builtins(self) -> tuple[str, ...]:
        """Built-in parameters shown: those an offered template uses, and ``v_ref``."""
        used = {p for t in library_terms() if t.template in self._offered for p in t.params}
        return tuple(n for n in BUILTIN_PARAMS if n == "v_ref" or n in used)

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

    def check(self, answer: CostGenerationAnswer) -> GeneratedCost:
        """Validate an answer: templates offered, the cost compiles, the parameters bounded.

        Raises:
            AnswerRejected: For a cost without terms or with a template not offered.
            CostSpecError: If the compiler rejects the cost.
        """
        return self._check(answer)

    def _check(self, answer: CostGenerationAnswer) -> GeneratedCost:
        if not answer.terms:
            raise AnswerRejected("the cost has no terms: give at least the task's terms")
        unavailable = sorted(
            {t.template for t in answer.terms if t.template is not None} - set(self._offered)
        )
        if unavailable:
            raise AnswerRejected(
                f"template(s) {', '.join(unavailable)} are not offered here: use only the "
                f"listed templates ({', '.join(self._offered)}) and write any other term as "
                "a custom expression"
            )
        spec = answer.to_spec()
        if self.templates == "paper":
            # The paper's templates as the authors offered them: normalised blocks.
            spec = spec.model_copy(update={"scaling": "paper"})
        compile_cached(spec, n_humans=self._n_humans, limits=self._limits)
        normalized = normalize_spec(spec, limits=self._limits, n_humans=self._n_humans)
        return GeneratedCost(answer=answer, spec=normalized, clamps=_clamps(answer, normalized))


def _clamps(answer: CostGenerationAnswer, spec: CostSpec) -> tuple[ClampedParam, ...]:
    """The answered parameter values that normalisation moved into their bounds."""
    used = {p.name: p for p in spec.params}
    clamps = []
    for param in answer.params:
        kept = used.get(param.name)
        if kept is not None and not math.isclose(param.value, kept.value, abs_tol=1e-9):
            clamps.append(
                ClampedParam(
                    name=param.name,
                    asked=param.value,
                    value=kept.value,
                    low=kept.min,
                    high=kept.max,
                    unit=kept.unit,
                )
            )
    return tuple(clamps)


@dataclass(frozen=True, kw_only=True)
class Draft:
    """A new cost before it is weighed: what carries over from the current behaviour."""

    behavior: Behavior
    """The new cost with the carried-over ratings and values (the others: rating 5 and the
    generated values); the base the weight retrieval assistant rates."""
    new_terms: tuple[str, ...]
    """Terms of the new cost never rated (shown to the weight retrieval assistant as such)."""
    carried_params: frozenset[str]
    """Parameters whose current value carried over (the generated value is not used)."""


def carry_over(behavior: Behavior, generated: GeneratedCost, limits: CostLimits) -> Draft:
    """The draft of a new cost: ratings and values of same-named terms and parameters carry
    over, so earlier requests keep counting; the other terms are new.

    A term carries its rating when the current cost has a term of the same name, template
    and expression; a parameter its value when the current cost has one of the same name and
    unit.

    Raises:
        CostSpecError: If the draft is invalid (it is built from a validated cost).
    """
    old_terms = {term.name: term for term in behavior.spec.terms}
    ratings: dict[str, int] = {}
    new_terms: list[str] = []
    for term in generated.spec.terms:
        old = old_terms.get(term.name)
        if old is not None and (old.template, old.expr) == (term.template, term.expr):
            ratings[term.name] = behavior.ratings[term.name]
        else:
            new_terms.append(term.name)
    old_params = {p.name: p for p in behavior.spec.params}
    params: dict[str, float] = {}
    for param in generated.spec.params:
        old_param = old_params.get(param.name)
        if old_param is not None and old_param.unit == param.unit:
            params[param.name] = behavior.params[param.name]
    draft = Behavior.from_spec(generated.spec, ratings=ratings, params=params, limits=limits)
    return Draft(behavior=draft, new_terms=tuple(new_terms), carried_params=frozenset(params))
