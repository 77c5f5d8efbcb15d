"""Bounds that come from the robot's configuration, never from a language model."""

from __future__ import annotations

import math
from dataclasses import dataclass

from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError

__all__ = ["DEFAULT_LIMITS", "CostLimits"]


def _check_range(name: str, value: tuple[float, float]) -> None:
    if len(value) != 2 or not all(math.isfinite(v) for v in value) or value[0] > value[1]:
        raise ConfigError(f"CostLimits.{name} must be a finite (low, high) pair, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class CostLimits:
    """Bounds of built-in cost parameters and the region where costs are validated.

    Built-in parameters (``v_ref``, ``d_safe``) always take their bounds from here; bounds a
    specification gives for them are replaced. Use :meth:`from_unicycle` to derive the
    speed-related fields from a robot's limits.
    """

    v_ref: tuple[float, float] = (0.0, 3.0)
    """Bounds of the reference speed ``v_ref`` [m/s] (the MPC passes ``(0, v_max)``)."""
    d_safe: tuple[float, float] = (0.0, 3.0)
    """Bounds of the safe distance ``d_safe`` [m] of the ``safe_distance`` term."""
    v_ref_default: float = 2.5
    """Value of ``v_ref`` when a specification uses it without declaring it [m/s]."""
    d_safe_default: float = 1.0
    """Value of ``d_safe`` when a specification uses it without declaring it [m]."""
    absent_human_distance: float = 20.0
    """Distance [m] the closest-human helpers report when no human slot is active."""
    clearance: float = 0.6
    """Robot radius plus human radius [m]: subtracted from the centre distance to give
    ``closest_human_gap``, the free space between the robot's and the person's discs (what
    people mean by "keep 1.5 m from people", and what the navigation metrics measure)."""
    parked_human_position: float = 1000.0
    """Coordinate [m] written into the context for inactive human slots."""
    speed: tuple[float, float] = (0.0, 3.0)
    """Range of the speed ``v`` [m/s] where costs are validated."""
    acceleration: tuple[float, float] = (-3.0, 2.0)
    """Range of the acceleration ``a`` [m/s^2] where costs are validated."""
    angular_velocity: tuple[float, float] = (-1.5, 1.5)
    """Range of the angular speed ``omega`` [rad/s] where costs are validated."""
    workspace: float = 15.0
    """Half width [m] of the square around the origin where positions are sampled."""
    n_samples: int = 64
    """Number of deterministic sample points at which a cost is validated (at least 64)."""
    max_term_value: float = 1e9
    """Largest accepted magnitude of a term value at the sample points."""
    custom_param_bound: float = 1e4
    """Bounds of custom parameters are clipped to ``[-custom_param_bound, custom_param_bound]``."""
    require_nonnegative: bool = True
    """Reject terms that are negative at a sample point (terms are penalties to minimise)."""
    max_terms: int = 16
    """Largest accepted number of terms (after adding the mandatory ones)."""
    max_params: int = 16
    """Largest accepted number of parameters."""

    def __post_init__(self) -> None:
        for name in ("v_ref", "d_safe", "speed", "acceleration", "angular_velocity"):
            _check_range(name, getattr(self, name))
        positive = {
            "absent_human_distance": self.absent_human_distance,
            "clearance": self.clearance,
            "parked_human_position": self.parked_human_position,
            "workspace": self.workspace,
            "max_term_value": self.max_term_value,
            "custom_param_bound": self.custom_param_bound,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"CostLimits.{name} must be positive and finite, got {value!r}")
        for name in ("v_ref_default", "d_safe_default"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"CostLimits.{name} must be finite")
        if self.n_samples < 64:
            raise ConfigError(f"CostLimits.n_samples must be at least 64, got {self.n_samples}")
        if self.max_terms < 3 or self.max_params < 0:
            raise ConfigError("CostLimits.max_terms must be >= 3 and max_params >= 0")

    @classmethod
    def from_unicycle(cls, limits: UnicycleLimits, **overrides: object) -> CostLimits:
        """Limits matching a unicycle robot: ``v_ref`` in ``[0, v_max]`` and its input ranges.

        Args:
            limits: The robot's actuator and speed limits.
            **overrides: Any other :class:`CostLimits` field.

        Raises:
            ConfigError: For an unknown field or an invalid value.
        """
        fields = {
            "v_ref": (max(0.0, limits.v_min), limits.v_max),
            "speed": (limits.v_min, limits.v_max),
            "acceleration": (limits.a_min, limits.a_max),
            "angular_velocity": (-limits.omega_max, limits.omega_max),
        }
        unknown = set(overrides) - set(cls.__dataclass_fields__)
        if unknown:
            raise ConfigError(f"unknown CostLimits field(s): {', '.join(sorted(unknown))}")
        fields.update(overrides)  # type: ignore[arg-type]
        return cls(**fields)  # type: ignore[arg-type]


DEFAULT_LIMITS = CostLimits()
"""The default limits (a Jackal-like robot with ``v_max = 3`` m/s)."""
