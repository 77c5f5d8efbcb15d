"""What the Navigator asks of a planner, and the warm start handed from one to the next.

:class:`Planner` is the protocol both :class:`~heyrobot.mpc.MPCSolver` (one local MPC) and
:class:`~heyrobot.mpc.TopologyPlanner` (T-MPC: several in parallel) implement. A planner is
built for one cost *structure*; for another, :meth:`Planner.rebuild` builds a new one (off the
control thread) and the new one continues from the old one's :class:`WarmStart`, a plain
frozen value taken with :meth:`Planner.warm_start` at swap time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from heyrobot._typing import FloatArray

if TYPE_CHECKING:
    from heyrobot.costs import CompiledCost, CostSpec, WeightedCost
    from heyrobot.mpc._config import MPCConfig
    from heyrobot.mpc._context import MPCContext
    from heyrobot.mpc._path import Polyline
    from heyrobot.mpc._plan import Plan
    from heyrobot.state import RobotState

__all__ = ["GuidedWarmStart", "Planner", "Sides", "WarmStart"]


Sides = tuple[tuple[int, int], ...]
"""A homotopy class as ``(person index, side)`` pairs (``+1`` left, ``-1`` right)."""


@dataclass(frozen=True, kw_only=True)
class WarmStart:
    """Where a planner continues from: the previous plan and the solver's bookkeeping.

    Taken with :meth:`Planner.warm_start` and handed to another planner of the same horizon
    with :meth:`Planner.set_warm_start` (a different horizon is ignored). Arrays are
    read-only copies, so the value stays valid while the planner it came from keeps solving.
    """

    horizon: int
    """The horizon ``N`` of the planner the warm start was taken from."""
    trajectory: FloatArray | None = None
    """The previous plan as the solver's decision vector per stage, shape
    ``(N + 1, 7)``: ``(x, y, theta, v, s, a, omega)`` (the last stage's inputs repeat the
    previous ones); ``None`` without a previous plan (the next tick starts cold)."""
    path: FloatArray | None = None
    """The reference path the previous plan was made for (as the context gave it)."""
    polyline: Polyline | None = None
    """That path as a polyline (so the next planner need not rebuild it)."""
    converge_next: bool = True
    """Whether the next tick should converge (after a cold start or a failed tick)."""
    failed_ticks: int = 0
    """Ticks failed in a row (the converging fallback runs on every third)."""
    guided: tuple[GuidedWarmStart, ...] | None = None
    """The guided solvers' warm starts of a topology-guided planner, in slot order;
    ``None`` when taken from a single MPC (the top-level fields are then the single MPC's;
    for a topology-guided planner they are its unguided MPC's)."""
    last_sides: Sides | None = None
    """The class executed at the previous tick (topology-guided planner only)."""
    last_states: FloatArray | None = None
    """The executed plan's states ``(N + 1, 4)`` (topology-guided planner only)."""


@dataclass(frozen=True, kw_only=True)
class GuidedWarmStart:
    """The warm start of one guided solver of a topology-guided planner."""

    solver: WarmStart
    """The guided solver's own warm start."""
    sides: Sides | None
    """The class that warm start is in (``None``: no usable warm start)."""


def frozen_copy(array: FloatArray | None) -> FloatArray | None:
    """A read-only copy of ``array`` (``None`` stays ``None``)."""
    if array is None:
        return None
    copy: FloatArray = np.array(array, dtype=float, copy=True)
    copy.setflags(write=False)
    return copy


@runtime_checkable
class Planner(Protocol):
    """What the Navigator asks of a planner: a plan per tick, a rebuild for another cost.

    Implemented by :class:`~heyrobot.mpc.MPCSolver` and
    :class:`~heyrobot.mpc.TopologyPlanner`; :func:`~heyrobot.mpc.make_planner` builds the one
    ``MPCConfig.planner`` names. Numerical failures never raise; they show in
    :attr:`Plan.status`.
    """

    build_time_s: float
    """Time it took to build the planner [s]."""

    @property
    def config(self) -> MPCConfig:
        """The configuration the planner was built with."""
        ...

    @property
    def cost(self) -> CompiledCost:
        """The compiled cost the planner minimises."""
        ...

    def solve(
        self, state: FloatArray | RobotState, context: MPCContext, behavior: WeightedCost
    ) -> Plan:
        """Plan from ``state`` for this tick's ``context`` under ``behavior``."""
        ...

    def rebuild(self, cost_spec: CostSpec) -> Planner:
        """A new planner of the same kind and configuration for another cost structure,
        starting from this planner's warm start."""
        ...

    def warm_start(self) -> WarmStart:
        """The warm start as a plain value (read-only copies)."""
        ...

    def set_warm_start(self, warm_start: WarmStart) -> None:
        """Continue from ``warm_start`` (taken from this or another planner)."""
        ...

    def copy_warm_start_from(self, other: Planner) -> None:
        """Take over another planner's warm start (``set_warm_start(other.warm_start())``)."""
        ...

    def reset_warm_start(self) -> None:
        """Forget the previous plan; the next tick starts cold."""
        ...

    def close(self) -> None:
        """Release the planner's resources (threads); safe to call twice."""
        ...
