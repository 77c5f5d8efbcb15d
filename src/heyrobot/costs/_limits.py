"""Bounds that come from the robot's configuration, never from a language model."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import cast

import numpy as np

from heyrobot._validate import is_int, is_real
from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError

__all__ = ["DEFAULT_LIMITS", "MAX_WORKSPACE", "CostLimits", "Workspace"]

Workspace = tuple[float, float, float, float]
"""A box ``(x_min, x_max, y_min, y_max)`` [m]."""

MAX_WORKSPACE = 1e5
"""Largest accepted coordinate of a workspace corner [m]."""


def is_number(value: object) -> bool:
    """Whether ``value`` is a real number (``bool`` is not, although Python counts it)."""
    return is_real(value)


def _check_range(name: str, value: tuple[float, float]) -> None:
    if (
        not isinstance(value, (tuple, list))
        or len(value) != 2
        or not all(is_number(v) for v in value)
        or not all(math.isfinite(v) for v in value)
        or value[0] > value[1]
    ):
        raise ConfigError(f"CostLimits.{name} must be a finite (low, high) pair, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class CostLimits:
    """Bounds of built-in cost parameters and the region where costs are validated.

    Built-in parameters (``v_ref``, ``d_safe``, ``d_follow``) always take their bounds from
    here; bounds a specification gives for them are replaced. Use :meth:`from_unicycle` to
    derive the speed-related fields from a robot's limits.
    """

    v_ref: tuple[float, float] = (0.0, 3.0)
    """Bounds of the reference speed ``v_ref`` [m/s] (the MPC passes ``(0, v_max)``)."""
    d_safe: tuple[float, float] = (0.0, 3.0)
    """Bounds of the safe distance ``d_safe`` [m] of the ``safe_distance`` term."""
    v_ref_default: float = 2.5
    """Value of ``v_ref`` when a specification uses it without declaring it [m/s]."""
    d_safe_default: float = 1.0
    """Value of ``d_safe`` when a specification uses it without declaring it [m]."""
    d_follow: tuple[float, float] = (0.3, 5.0)
    """Bounds of the following standoff ``d_follow`` [m] of the ``follow_standoff`` term
    (free space to the followed person)."""
    d_follow_default: float = 1.0
    """Value of ``d_follow`` when a specification uses it without declaring it [m]."""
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
    workspace: Workspace = (-15.0, 15.0, -15.0, 15.0)
    """The box ``(x_min, x_max, y_min, y_max)`` [m] where the robot can be: costs are
    validated over all of it (its corners, edges, a grid and random points), with the goal,
    the path point and people placed over it too, and a cost undefined anywhere in it is
    rejected. The default is the square of half width 15 m around the origin; set it to the
    scene (see :meth:`with_workspace_around`): a cost is not checked outside. A single
    number ``h`` is accepted as the square ``(-h, h, -h, h)``."""
    n_samples: int = 64
    """Number of deterministic random sample points at which a cost is validated (64 to
    4096), in addition to a regular grid over the workspace (see :attr:`workspace`)."""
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
        for name in ("v_ref", "d_safe", "d_follow", "speed", "acceleration", "angular_velocity"):
            _check_range(name, getattr(self, name))
        object.__setattr__(self, "workspace", _workspace(self.workspace))
        positive = {
            "absent_human_distance": self.absent_human_distance,
            "clearance": self.clearance,
            "parked_human_position": self.parked_human_position,
            "max_term_value": self.max_term_value,
            "custom_param_bound": self.custom_param_bound,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"CostLimits.{name} must be positive and finite, got {value!r}")
        for name in ("v_ref_default", "d_safe_default", "d_follow_default"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"CostLimits.{name} must be finite")
        for name in ("n_samples", "max_terms", "max_params"):
            value = getattr(self, name)
            if not is_int(value):
                raise ConfigError(f"CostLimits.{name} must be an integer, got {value!r}")
        if not 64 <= self.n_samples <= 4096:
            raise ConfigError(f"CostLimits.n_samples must be from 64 to 4096, got {self.n_samples}")
        if self.max_terms < 3 or self.max_params < 0:
            raise ConfigError("CostLimits.max_terms must be >= 3 and max_params >= 0")

    def with_workspace_around(self, points: object, *, margin: float = 5.0) -> CostLimits:
        """A copy whose workspace is the bounding box of ``points`` grown by ``margin``.

        For a scene: pass the robot's start, the path's way-points, the goal and the walls'
        corners; the margin covers where the robot can get beyond them (overshoot, detours
        round people).

        Args:
            points: Positions ``(x, y)``, an array-like of shape ``(M, 2)`` with ``M >= 1``.
            margin: Distance [m] added on every side (>= 0; the box must not be empty).

        Raises:
            ConfigError: For non-finite or badly shaped points, a negative margin, or an
                empty or too large box.
        """
        if not is_number(margin):
            raise ConfigError(f"margin must be a number of metres, got {margin!r}")
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ConfigError(f"margin must be finite and >= 0, got {margin!r}")
        try:
            pts = np.array(points, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ConfigError(f"points must be (x, y) positions: {exc}") from None
        if pts.ndim == 1 and pts.shape[0] == 2:
            pts = pts.reshape(1, 2)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] == 0:
            raise ConfigError(f"points must have shape (M, 2) with M >= 1, got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ConfigError("points must be finite (no NaN or inf)")
        low = pts.min(axis=0) - margin
        high = pts.max(axis=0) + margin
        box = (float(low[0]), float(high[0]), float(low[1]), float(high[1]))
        return replace(self, workspace=box)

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


def _workspace(value: object) -> Workspace:
    """The workspace box from a box or a half width; raises ConfigError."""
    if is_number(value):
        half = float(cast(float, value))
        if not (math.isfinite(half) and 0.0 < half <= MAX_WORKSPACE):
            raise ConfigError(
                f"CostLimits.workspace as a half width must be positive and at most "
                f"{MAX_WORKSPACE:g} m, got {value!r}"
            )
        return (-half, half, -half, half)
    if not isinstance(value, (tuple, list)) or len(value) != 4:
        raise ConfigError(
            f"CostLimits.workspace must be a box (x_min, x_max, y_min, y_max), got {value!r}"
        )
    if not all(is_number(v) for v in value):
        raise ConfigError(f"CostLimits.workspace must hold 4 numbers, got {value!r}")
    x_min, x_max, y_min, y_max = (float(v) for v in value)
    if not all(math.isfinite(v) and abs(v) <= MAX_WORKSPACE for v in (x_min, x_max, y_min, y_max)):
        raise ConfigError(
            f"CostLimits.workspace corners must be finite and within {MAX_WORKSPACE:g} m, "
            f"got {value!r}"
        )
    if not (x_min < x_max and y_min < y_max):
        raise ConfigError(
            f"CostLimits.workspace must have x_min < x_max and y_min < y_max, got {value!r}"
        )
    return (x_min, x_max, y_min, y_max)


DEFAULT_LIMITS = CostLimits()
"""The default limits (a Jackal-like robot with ``v_max = 3`` m/s)."""
