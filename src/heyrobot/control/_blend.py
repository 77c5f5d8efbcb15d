"""Blending: a change of weights or parameters is spread over ``blend_time_s``.

A new cost structure switches at once (with the previous plan as warm start); a new set of
weights or parameter values for the same structure is interpolated linearly from the values
in effect to the target's, so the robot does not jerk when it is told to slow down.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from heyrobot.costs import Behavior, BlendedCost

__all__ = ["Blend"]


@dataclass(frozen=True, kw_only=True)
class Blend:
    """A blend in progress: from the weights/parameters in effect at ``start`` to ``target``."""

    start: float
    """Robot time the blend started [s]."""
    duration: float
    """Blend time [s] (> 0)."""
    weights: Mapping[str, float]
    """Weights in effect when the blend started."""
    params: Mapping[str, float]
    """Parameter values in effect when the blend started."""
    target: Behavior
    """The behaviour blended towards."""

    def finished(self, now: float) -> bool:
        """Whether the blend is over at ``now``."""
        return (now - self.start) / self.duration >= 1.0 - 1e-9

    def at(self, now: float) -> Behavior | BlendedCost:
        """The behaviour the solver uses at ``now`` (the target once the blend is over)."""
        alpha = (now - self.start) / self.duration
        if alpha >= 1.0 - 1e-9:
            return self.target
        alpha = max(alpha, 0.0)
        target = self.target
        mixed_w = {
            name: (1 - alpha) * self.weights.get(name, value) + alpha * value
            for name, value in target.weights.items()
        }
        mixed_p = {
            name: (1 - alpha) * self.params.get(name, value) + alpha * value
            for name, value in target.params.items()
        }
        return BlendedCost.of(target, weights=mixed_w, params=mixed_p)
