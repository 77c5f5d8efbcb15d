"""What a planner needs of a behaviour, and the one thing besides a :class:`Behavior` that
provides it: a :class:`BlendedCost` (weights and parameter values between two behaviours).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Protocol, runtime_checkable

from heyrobot.costs._behavior import Behavior
from heyrobot.costs._limits import CostLimits
from heyrobot.costs._spec import CostSpec

__all__ = ["BlendedCost", "WeightedCost"]


@runtime_checkable
class WeightedCost(Protocol):
    """A cost structure with its weights and parameter values: what a planner solves.

    :class:`Behavior` (validated, built from ratings) and :class:`BlendedCost` (a step of a
    blend between two behaviours) are the two kinds.
    """

    @property
    def spec(self) -> CostSpec:
        """The cost structure (normalised)."""
        ...

    @property
    def ratings(self) -> Mapping[str, int]:
        """The importance ratings the weights come from (the target's, while blending)."""
        ...

    @property
    def weights(self) -> Mapping[str, float]:
        """Weight per term."""
        ...

    @property
    def params(self) -> Mapping[str, float]:
        """Value per cost parameter."""
        ...

    @property
    def limits(self) -> CostLimits:
        """Bounds the cost was validated with."""
        ...


@dataclass(frozen=True, kw_only=True, eq=False)
class BlendedCost:
    """Weights and parameter values on their way from one behaviour to ``target``.

    Built every control tick while a blend runs (and when a distance request is relaxed),
    from behaviours validated already: every weight and parameter is a convex combination of
    two in-bound values (or a value inside the parameter's bounds), so it is not validated
    again (0.24 ms for a :class:`Behavior` against a few microseconds). It is not a
    :class:`Behavior`: it never becomes the navigator's behaviour, only what the planner
    solves for one tick.

    Build one with :meth:`of`.
    """

    target: Behavior
    """The behaviour this cost belongs to (its structure, ratings and bounds)."""
    weights: Mapping[str, float]
    """Weight per term, in effect this tick."""
    params: Mapping[str, float]
    """Value per parameter, in effect this tick."""

    @classmethod
    def of(
        cls,
        target: Behavior,
        *,
        weights: Mapping[str, float] | None = None,
        params: Mapping[str, float] | None = None,
    ) -> BlendedCost:
        """``target`` with some weights or parameter values replaced (read-only copies).

        Args:
            target: The behaviour the cost belongs to.
            weights: Weight per term (default: the target's).
            params: Value per parameter (default: the target's).
        """
        return cls(
            target=target,
            weights=MappingProxyType(dict(target.weights if weights is None else weights)),
            params=MappingProxyType(dict(target.params if params is None else params)),
        )

    @property
    def spec(self) -> CostSpec:
        """The target's cost structure."""
        return self.target.spec

    @property
    def ratings(self) -> Mapping[str, int]:
        """The target's ratings."""
        return self.target.ratings

    @property
    def limits(self) -> CostLimits:
        """The target's bounds."""
        return self.target.limits
