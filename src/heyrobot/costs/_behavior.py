"""A behaviour: the active cost, the importance rating of each term and parameter values."""

from __future__ import annotations

import logging
import math
import numbers
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

from heyrobot._validate import is_real
from heyrobot.costs._compile import normalize_spec
from heyrobot.costs._limits import DEFAULT_LIMITS, CostLimits
from heyrobot.costs._spec import CostSpec
from heyrobot.costs._templates import MANDATORY_TEMPLATES, reference_spec
from heyrobot.errors import CostSpecError

__all__ = [
    "DEFAULT_RATING",
    "MAX_RATING",
    "MIN_MANDATORY_RATING",
    "Behavior",
    "weights_from_ratings",
]

logger = logging.getLogger(__name__)

MAX_RATING = 10
"""Largest importance rating (ratings are integers 0..MAX_RATING)."""
DEFAULT_RATING = 5
"""Rating given to terms nobody rated yet."""
MIN_MANDATORY_RATING = 1
"""Smallest rating of a mandatory term (velocity, acceleration, angular velocity): a lower
one is raised to this. These terms keep the problem well-posed (with a zero weight on the
inputs, the optimisation can be singular); a language model may still answer 0 for them."""


def _raise_mandatory(ratings: dict[str, int], mandatory: Collection[str]) -> dict[str, int]:
    """``ratings`` with every mandatory term rated at least ``MIN_MANDATORY_RATING``."""
    low = MIN_MANDATORY_RATING
    raised = [name for name in mandatory if ratings.get(name, low) < low]
    if not raised:
        return ratings
    logger.info(
        "rating of %s raised to %d: the velocity, acceleration and angular velocity terms "
        "always count",
        ", ".join(raised),
        MIN_MANDATORY_RATING,
    )
    return {
        name: max(value, MIN_MANDATORY_RATING) if name in raised else value
        for name, value in ratings.items()
    }


def _rating(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise CostSpecError(
            f"the rating of {name!r} must be an integer from 0 to {MAX_RATING}, got {value!r}"
        )
    rating = int(value)
    if not 0 <= rating <= MAX_RATING:
        raise CostSpecError(
            f"the rating of {name!r} must be between 0 and {MAX_RATING}, got {rating}"
        )
    return rating


def weights_from_ratings(
    ratings: Mapping[str, int], *, mandatory: Collection[str] = ()
) -> dict[str, float]:
    """Turn importance ratings into weights: ``w_i = z_i / mean(z)``, as in the paper.

    The weights average to 1, keep the ratings' proportions and are invariant to scaling
    all ratings by the same factor.

    Args:
        ratings: One integer from 0 to 10 per term name (``bool`` is refused, although
            Python counts ``True`` as an integer).
        mandatory: Names of terms that always count: a rating below
            ``MIN_MANDATORY_RATING`` is raised to it (logged at INFO level).
            :class:`Behavior` passes its velocity, acceleration and angular-velocity terms.

    Raises:
        CostSpecError: If there are no ratings, a rating is not an integer in range, or all
            ratings are 0.
    """
    if not isinstance(ratings, Mapping) or not ratings:
        raise CostSpecError("give at least one rating (a mapping of term name to 0..10)")
    checked = {str(name): _rating(str(name), value) for name, value in ratings.items()}
    checked = _raise_mandatory(checked, mandatory)
    mean = sum(checked.values()) / len(checked)
    if mean == 0:
        raise CostSpecError(
            "all ratings are 0, so no term would count: rate at least one term above 0"
        )
    return {name: value / mean for name, value in checked.items()}


@dataclass(frozen=True, kw_only=True)
class Behavior:
    """The active cost with its ratings and parameter values.

    On construction the spec is normalised (mandatory terms added, built-in parameter bounds
    from ``limits``, values clamped) and the spec's parameter values are replaced by
    :attr:`params`, so ``behavior.spec.to_source()`` shows the current values.
    """

    spec: CostSpec
    """The cost specification (normalised)."""
    ratings: Mapping[str, int]
    """One importance rating 0..10 per term name of the (normalised) spec (integers, not
    ``bool``). The mandatory terms (templates ``velocity``, ``acceleration``,
    ``angular_velocity``) are rated at least ``MIN_MANDATORY_RATING``: a 0 is raised to 1
    (and logged), because those terms always count."""
    params: Mapping[str, float] = field(default_factory=dict)
    """Parameter values; missing ones take the spec's values. Clamped to the bounds."""
    limits: CostLimits = DEFAULT_LIMITS
    """Bounds of the built-in parameters."""

    def __post_init__(self) -> None:
        spec = normalize_spec(self.spec, limits=self.limits)
        term_names = [term.name for term in spec.terms]
        if not isinstance(self.ratings, Mapping):
            raise CostSpecError("ratings must be a mapping of term name to 0..10")
        missing = [name for name in term_names if name not in self.ratings]
        unknown = sorted(set(self.ratings) - set(term_names))
        if missing or unknown:
            raise CostSpecError(
                f"ratings must name exactly the terms {', '.join(term_names)}"
                + (f"; missing: {', '.join(missing)}" if missing else "")
                + (f"; unknown: {', '.join(unknown)}" if unknown else "")
            )
        ratings = {name: _rating(name, self.ratings[name]) for name in term_names}
        mandatory = [term.name for term in spec.terms if term.template in MANDATORY_TEMPLATES]
        ratings = _raise_mandatory(ratings, mandatory)
        weights_from_ratings(ratings)  # rejects all-zero ratings
        if not isinstance(self.params, Mapping):
            raise CostSpecError("params must be a mapping of parameter name to value")
        declared = {param.name: param for param in spec.params}
        unknown = sorted(set(self.params) - set(declared))
        if unknown:
            raise CostSpecError(
                f"unknown parameter(s) {', '.join(unknown)}; the cost declares "
                f"{', '.join(declared) or 'no parameters'}"
            )
        params: dict[str, float] = {}
        for name, param in declared.items():
            raw: object = self.params.get(name, param.value)
            if not is_real(raw):
                raise CostSpecError(f"parameter {name!r} must be a number, got {raw!r}")
            value = float(raw)
            if not math.isfinite(value):
                raise CostSpecError(f"parameter {name!r} must be finite, got {value}")
            params[name] = param.clamped(value)
        spec = spec.model_copy(
            update={
                "params": tuple(
                    param.model_copy(update={"value": params[param.name]}) for param in spec.params
                )
            }
        )
        object.__setattr__(self, "spec", spec)
        object.__setattr__(self, "ratings", MappingProxyType(ratings))
        object.__setattr__(self, "params", MappingProxyType(params))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # The read-only mappings cannot be copied or pickled as they are.
        return (_rebuild, (self.spec, dict(self.ratings), dict(self.params), self.limits))

    @property
    def weights(self) -> dict[str, float]:
        """The weights ``w_i = z_i / mean(z)``, keyed by term name."""
        return weights_from_ratings(self.ratings)

    @classmethod
    def default(
        cls, task: Literal["path", "goal"] = "path", *, limits: CostLimits = DEFAULT_LIMITS
    ) -> Behavior:
        """The paper's default behaviours, every rating 5 and the default ``v_ref``.

        Args:
            task: ``"path"`` for J_path (contour, lag, velocity, acceleration, angular
                velocity) or ``"goal"`` for J_goal (goal, velocity, acceleration, angular
                velocity).
            limits: Bounds and defaults of the built-in parameters.

        Raises:
            CostSpecError: For another task.
        """
        if task not in ("path", "goal"):
            raise CostSpecError(f"task must be 'path' or 'goal', got {task!r}")
        return cls.from_spec(reference_spec(task, limits=limits), limits=limits)

    @classmethod
    def from_spec(
        cls,
        spec: CostSpec,
        *,
        ratings: Mapping[str, int] | None = None,
        params: Mapping[str, float] | None = None,
        limits: CostLimits = DEFAULT_LIMITS,
    ) -> Behavior:
        """A behaviour for ``spec`` where unrated terms get rating 5.

        Args:
            spec: The cost (normalised here: mandatory terms added).
            ratings: Ratings 0..10 of some or all terms; the others get 5.
            params: Values of some or all parameters; the others keep the spec's values.
            limits: Bounds of the built-in parameters.

        Raises:
            CostSpecError: For unknown names or invalid values.
        """
        normalized = normalize_spec(spec, limits=limits)
        given = dict(ratings or {})
        full = {term.name: given.pop(term.name, DEFAULT_RATING) for term in normalized.terms}
        if given:
            raise CostSpecError(
                f"ratings for unknown term(s) {', '.join(sorted(given))}; the terms are "
                f"{', '.join(full)}"
            )
        return cls(spec=normalized, ratings=full, params=dict(params or {}), limits=limits)

    def with_ratings(self, ratings: Mapping[str, int]) -> Behavior:
        """A copy with some ratings replaced (the others are kept).

        Args:
            ratings: New ratings 0..10, keyed by term name.

        Raises:
            CostSpecError: For unknown terms or invalid ratings.
        """
        unknown = sorted(set(ratings) - set(self.ratings))
        if unknown:
            raise CostSpecError(
                f"ratings for unknown term(s) {', '.join(unknown)}; the terms are "
                f"{', '.join(self.ratings)}"
            )
        merged = {**self.ratings, **ratings}
        return Behavior(spec=self.spec, ratings=merged, params=self.params, limits=self.limits)

    def with_params(self, params: Mapping[str, float]) -> Behavior:
        """A copy with some parameter values replaced (clamped to their bounds).

        Args:
            params: New values, keyed by parameter name.

        Raises:
            CostSpecError: For unknown parameters or non-finite values.
        """
        merged = {**self.params, **params}
        return Behavior(spec=self.spec, ratings=self.ratings, params=merged, limits=self.limits)

    def to_source(self) -> str:
        """The cost's source (with current parameter values) followed by ratings and weights."""
        weights = self.weights
        lines = [self.spec.to_source().rstrip("\n"), "# importance ratings (0-10) and weights:"]
        for name, rating in self.ratings.items():
            lines.append(f"#   {name}: rating {rating}, w_{name} = {weights[name]:.3g}")
        return "\n".join(lines) + "\n"


def _rebuild(
    spec: CostSpec, ratings: dict[str, int], params: dict[str, float], limits: CostLimits
) -> Behavior:
    return Behavior(spec=spec, ratings=ratings, params=params, limits=limits)
