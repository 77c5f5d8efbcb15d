"""Response models of the four assistants.

Every model is written for a strict JSON-schema structured output: every field is required,
no free-form mappings (lists of named items instead), and a short ``reason`` comes first so
the model states its reasoning before it commits to an answer.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from heyrobot.costs import CostSpec, ParamSpec, TermSpec

__all__ = [
    "CameraAnswer",
    "CapabilityAnswer",
    "CostGenerationAnswer",
    "ParamValue",
    "Rating",
    "Route",
    "WeightAnswer",
]

Route = Literal["new_cost", "perceive", "update"]
"""Where the capability assistant sends a query."""


class _Answer(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class CapabilityAnswer(_Answer):
    """Whether the current cost can satisfy the query, and where the query goes next."""

    reason: str
    """One sentence: what the query needs and whether the current cost has it."""
    route: Route
    """``"new_cost"``, ``"perceive"`` or ``"update"``."""


class CostGenerationAnswer(_Answer):
    """A new cost function for the query."""

    reason: str
    """One sentence: which terms the query needs and why."""
    terms: tuple[TermSpec, ...]
    """The terms of the cost (velocity, acceleration and angular velocity always included)."""
    params: tuple[ParamSpec, ...]
    """Tunable parameters the terms use (``v_ref`` and, where used, ``d_safe`` and others)."""

    def to_spec(self) -> CostSpec:
        """The answer as a :class:`~heyrobot.costs.CostSpec` (not yet validated)."""
        return CostSpec(terms=self.terms, params=self.params)


class CameraAnswer(_Answer):
    """What the camera image means for driving there."""

    reason: str
    """One sentence: what is visible in the image."""
    bullets: tuple[str, ...]
    """Short bullet points for the robot's motion (narrow or open, crowded or empty, place)."""

    @property
    def description(self) -> str:
        """The bullets as one text, the query handed to weight retrieval."""
        return "\n".join(f"- {b.strip()}" for b in self.bullets if b.strip())


class Rating(_Answer):
    """The importance rating of one cost term."""

    term: str
    """Name of the term, exactly as in the cost."""
    rating: int
    """Importance from 0 (no effect) to 10 (most important)."""


class ParamValue(_Answer):
    """The new value of one tunable parameter."""

    name: str
    """Name of the parameter, exactly as in the cost."""
    value: float
    """New value, in the parameter's unit, within its bounds."""


class WeightAnswer(_Answer):
    """Importance ratings of every term and values of the tunable parameters."""

    reason: str
    """One sentence: what the query asks for and which terms and parameters it affects."""
    ratings: tuple[Rating, ...]
    """One rating per term of the cost."""
    params: tuple[ParamValue, ...]
    """One value per tunable parameter of the cost."""
