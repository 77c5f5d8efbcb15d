"""Configuration of the :class:`~heyrobot.Navigator`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from heyrobot._validate import is_int, is_number
from heyrobot.errors import ConfigError

__all__ = [
    "Clock",
    "FixedLatency",
    "LatencyModel",
    "MeasuredLatency",
    "NavigatorConfig",
    "RoundTripLatency",
]

Clock = Literal["auto", "simulated", "wall"]
"""How the control loop keeps time: ``"simulated"`` (as fast as possible, queries take effect
after a modelled latency, deterministic), ``"wall"`` (paced by the wall clock, queries take
effect as soon as they are ready), or ``"auto"`` (simulated for the simulator, wall otherwise)."""


def _non_negative(value: float, what: str) -> None:
    if not is_number(value) or not math.isfinite(value):
        raise ConfigError(f"{what} must be a finite number, got {value!r}")
    if value < 0:
        raise ConfigError(f"{what} must be >= 0, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class MeasuredLatency:
    """A query takes effect after the wall time the assistants and the solver build took."""

    def latency_s(self, *, round_trips: int, rebuilt: bool, measured_s: float) -> float:
        """The latency of one reconfiguration [s]."""
        return measured_s


@dataclass(frozen=True, kw_only=True)
class FixedLatency:
    """Every query takes effect a fixed time after it was asked."""

    seconds: float = 2.0
    """Latency of every reconfiguration [s]."""

    def __post_init__(self) -> None:
        _non_negative(self.seconds, "FixedLatency.seconds")

    def latency_s(self, *, round_trips: int, rebuilt: bool, measured_s: float) -> float:
        """The latency of one reconfiguration [s]."""
        return self.seconds


@dataclass(frozen=True, kw_only=True)
class RoundTripLatency:
    """Latency from the number of sequential LLM round trips, like a remote model.

    The defaults follow the paper's measured times with GPT-4o-mini (about 1.2-1.9 s per
    assistant call, about 4 s for cost generation), so a simulated run shows the delay a
    real robot would see, while staying deterministic.
    """

    per_round_trip_s: float = 1.5
    """Time of one sequential round trip to the language model [s]."""
    build_s: float = 0.1
    """Extra time when the solver is rebuilt for a new cost structure [s]."""

    def __post_init__(self) -> None:
        _non_negative(self.per_round_trip_s, "RoundTripLatency.per_round_trip_s")
        _non_negative(self.build_s, "RoundTripLatency.build_s")

    def latency_s(self, *, round_trips: int, rebuilt: bool, measured_s: float) -> float:
        """The latency of one reconfiguration [s]."""
        return round_trips * self.per_round_trip_s + (self.build_s if rebuilt else 0.0)


LatencyModel = MeasuredLatency | FixedLatency | RoundTripLatency
"""When a query takes effect in simulated time."""


@dataclass(frozen=True, kw_only=True)
class NavigatorConfig:
    """How the navigator runs its two loops."""

    clock: Clock = "auto"
    """Time keeping of the control loop (see :data:`Clock`)."""
    latency: LatencyModel = RoundTripLatency()
    """When a query takes effect with the simulated clock (ignored with the wall clock,
    where a query takes effect at the first tick after it is ready)."""
    blend_time_s: float = 1.0
    """Weight and parameter changes are blended linearly over this time [s] to avoid jerks;
    0 switches at once. A new cost structure always switches at once."""
    speculative: bool = True
    """Run the likely next assistant concurrently with the capability decision."""
    max_retries: int = 2
    """Retries of each assistant after an invalid answer."""
    wait_timeout_s: float = 600.0
    """Simulated clock only: how long a tick waits (in wall time) for a query being processed
    before the query is abandoned with a :class:`~heyrobot.errors.ReconfigurationError`."""
    relax_distance: bool = True
    """Relax a distance request (``d_safe``) the scene cannot meet while the robot is held
    up, and restore it when there is room (docs/safety.md); ``False`` keeps the request as
    asked (the robot may then stall, as the paper's did). Either way
    :attr:`Navigator.unmet` reports a request that is not met."""
    keep_ticks: int | None = None
    """How many of the latest ticks :meth:`Navigator.episode` keeps; ``None`` keeps every
    tick since the last reset. A node that runs for hours (``heyrobot ros2``) keeps a
    window, so its memory stays bounded (a tick is a few kilobytes: 10 Hz for an hour is
    tens of megabytes)."""

    def __post_init__(self) -> None:
        if self.clock not in ("auto", "simulated", "wall"):
            raise ConfigError(f"clock must be 'auto', 'simulated' or 'wall', got {self.clock!r}")
        if not isinstance(self.latency, (MeasuredLatency, FixedLatency, RoundTripLatency)):
            raise ConfigError(
                "latency must be MeasuredLatency(), FixedLatency(seconds=...) or "
                f"RoundTripLatency(...), got {self.latency!r}"
            )
        if not isinstance(self.relax_distance, bool):
            raise ConfigError(f"relax_distance must be a bool, got {self.relax_distance!r}")
        _non_negative(self.blend_time_s, "blend_time_s")
        _non_negative(self.wait_timeout_s, "wait_timeout_s")
        if not is_int(self.max_retries):
            raise ConfigError(f"max_retries must be an integer, got {self.max_retries!r}")
        if self.max_retries < 0:
            raise ConfigError(f"max_retries must be >= 0, got {self.max_retries}")
        if self.keep_ticks is not None and (not is_int(self.keep_ticks) or self.keep_ticks < 1):
            raise ConfigError(
                f"keep_ticks must be a positive integer or None, got {self.keep_ticks!r}"
            )
