"""The default reward of the Gymnasium environments and its weights."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from heyrobot._validate import is_number
from heyrobot.errors import ConfigError

__all__ = ["RewardWeights"]


@dataclass(frozen=True, kw_only=True)
class RewardWeights:
    """Weights of the reward terms; every weight is a finite number >= 0 (0 drops the term).

    The reward of one step is::

        progress * (metres gained along the path, or towards the goal or the followed person)
      + success * (1 on the step the task is reached)
      - contact_at_fault * (contacts with people that began this step, robot at fault)
      - contact_passive * (contacts with people that began this step, passive)
      - wall_contact * (contacts with walls or furniture that began this step)
      - discomfort * dt * (intrusion of the closest person into the 0.45 m intimate zone, 0..1)
      - effort * dt * ((a / a_scale)^2 + (omega / omega_max)^2)

    where the intrusion is ``(0.45 - gap) / 0.45`` clipped to ``[0, 1]`` for the smallest free
    space ``gap`` between the robot's and a person's discs, and ``a_scale`` is the larger of
    ``|a_min|`` and ``a_max``. See ``docs/gym.md`` for the exact definitions.
    """

    progress: float = 1.0
    """Reward per metre of progress [1/m]."""
    success: float = 10.0
    """Bonus when the task is reached (once per episode)."""
    contact_at_fault: float = 10.0
    """Penalty per contact with a person that is the robot's fault
    (:func:`heyrobot.metrics.classify_contact`)."""
    contact_passive: float = 1.0
    """Penalty per contact with a person who walked into a robot standing still or moving
    away."""
    wall_contact: float = 10.0
    """Penalty per contact with a wall or furniture."""
    discomfort: float = 1.0
    """Penalty per second spent with the closest person fully inside the intimate zone [1/s]."""
    effort: float = 0.05
    """Penalty per second of full-scale control effort [1/s]."""

    def __post_init__(self) -> None:
        for item in dataclasses.fields(self):
            value = getattr(self, item.name)
            if not is_number(value):
                raise ConfigError(f"RewardWeights.{item.name} must be a number, got {value!r}")
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(
                    f"RewardWeights.{item.name} must be finite and >= 0, got {value!r}"
                )
