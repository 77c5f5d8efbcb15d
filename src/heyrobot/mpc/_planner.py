"""What a controller asks of a planner, the warm start handed from one to the next, and
planner factories (:class:`PlannerFactory`, :class:`PlannerKind`).

:class:`Planner` is the protocol every planner implements: :class:`~heyrobot.mpc.MPCSolver`
(one local MPC), :class:`~heyrobot.mpc.TopologyPlanner` (T-MPC: several in parallel), or a
planner of your own handed to the Navigator (``Navigator(robot, planner=...)``). A planner is
built for one cost *structure*; for another, :meth:`Planner.rebuild` returns one built for it
(off the control thread), which continues from the old one's warm start, a plain frozen value
taken with :meth:`Planner.warm_start` at swap time. Each planner owns its warm start's type
(a :class:`WarmStart` or a subclass of it); a planner handed another planner's warm start
takes what it can use from it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

if TYPE_CHECKING:
    from heyrobot.costs import CostLimits, CostSpec, WeightedCost
    from heyrobot.mpc._config import MPCConfig
    from heyrobot.mpc._context import MPCContext
    from heyrobot.mpc._path import Polyline
    from heyrobot.mpc._plan import Plan
    from heyrobot.state import RobotState

__all__ = ["Planner", "PlannerFactory", "PlannerKind", "WarmStart", "planner_label"]


@dataclass(frozen=True, kw_only=True)
class WarmStart:
    """Where a planner continues from: the previous plan and the solver's bookkeeping.

    Taken with :meth:`Planner.warm_start` and handed to another planner of the same horizon
    with :meth:`Planner.set_warm_start` (a different horizon is ignored). Arrays are
    read-only copies, so the value stays valid while the planner it came from keeps solving.
    A planner may return a subclass carrying more (the topology-guided planner's
    :class:`~heyrobot.mpc.TopologyWarmStart`); every planner understands these fields.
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


def frozen_copy(array: FloatArray | None) -> FloatArray | None:
    """A read-only copy of ``array`` (``None`` stays ``None``)."""
    if array is None:
        return None
    copy: FloatArray = np.array(array, dtype=float, copy=True)
    copy.setflags(write=False)
    return copy


@runtime_checkable
class Planner(Protocol):
    """What the Navigator (and the gym ``MPCPolicy``) asks of a planner: a plan per tick, a
    planner for another cost when the cost structure changes.

    Implemented by :class:`~heyrobot.mpc.MPCSolver` and
    :class:`~heyrobot.mpc.TopologyPlanner`; any object with these members can be handed to
    ``Navigator(robot, planner=...)`` (``docs/extending.md`` shows a planner of a dozen
    lines). Numerical failures never raise; they show in :attr:`Plan.status`. A planner is
    used by one control loop (thread) at a time.
    """

    build_time_s: float
    """Time it took to build the planner [s]."""

    @property
    def config(self) -> MPCConfig:
        """The problem the planner solves: horizon and time step of its plans, the robot's
        limits and radii, the number of people it considers."""
        ...

    @property
    def diagnostics(self) -> object | None:
        """What the planner decided at the last :meth:`solve`, for logs and the live view
        (the topology-guided planner: its :class:`~heyrobot.mpc.TopologyChoice`), or
        ``None``."""
        ...

    def solve(
        self, state: FloatArray | RobotState, context: MPCContext, behavior: WeightedCost
    ) -> Plan:
        """Plan from ``state`` for this tick's ``context`` under ``behavior``."""
        ...

    def rebuild(self, cost_spec: CostSpec, *, cost_limits: CostLimits | None = None) -> Planner:
        """A new planner of the same kind and configuration for ``cost_spec`` (checked with
        ``cost_limits``; ``None``: the limits this planner was built with), starting from
        this planner's warm start. Never this planner itself, and it must not disturb this
        one: it is called off the control thread while this one keeps solving, and on a
        planner handed in as a prototype."""
        ...

    def warm_start(self) -> WarmStart:
        """The warm start as a plain value (read-only copies)."""
        ...

    def set_warm_start(self, warm_start: WarmStart) -> None:
        """Continue from ``warm_start`` (taken from this or another planner)."""
        ...

    def reset_warm_start(self) -> None:
        """Forget the previous plan; the next tick starts cold."""
        ...

    def close(self) -> None:
        """Release the planner's resources (threads); safe to call twice."""
        ...


class PlannerFactory(Protocol):
    """How to build a planner: called as ``factory(config, cost_spec, cost_limits=limits)``.

    A planner class is one (``MPCSolver``, ``TopologyPlanner``), and so is a
    :class:`PlannerKind` (``PlannerKind(TopologyPlanner, settings=TopologySettings(
    n_guided=2))``, a picklable value that compares equal to an equal one, which experiments
    send to the process that runs an episode) or a ``functools.partial`` of a class.
    """

    def __call__(
        self,
        config: MPCConfig,
        cost_spec: CostSpec | None = None,
        *,
        cost_limits: CostLimits | None = None,
    ) -> Planner:
        """Build a planner for ``config`` and ``cost_spec`` (checked with ``cost_limits``)."""
        ...


@dataclass(frozen=True)
class PlannerKind:
    """A planner class and its keyword options as one value: a :class:`PlannerFactory` that
    compares by value and pickles, so an experiment's jobs can carry it to worker processes
    and still compare equal (``PlannerKind(TopologyPlanner, settings=TopologySettings(...))``).

    Args:
        planner: The planner class (called as ``planner(config, cost_spec,
            cost_limits=..., **options)``).
        **options: Its keyword options (hashable values: frozen settings, numbers).
    """

    planner: type
    """The planner class."""
    options: tuple[tuple[str, object], ...]
    """Its keyword options, sorted by name."""

    def __init__(self, planner: type, **options: object) -> None:
        if not isinstance(planner, type):
            raise ConfigError(f"PlannerKind needs a planner class, got {planner!r}")
        object.__setattr__(self, "planner", planner)
        object.__setattr__(self, "options", tuple(sorted(options.items())))

    def __call__(
        self,
        config: MPCConfig,
        cost_spec: CostSpec | None = None,
        *,
        cost_limits: CostLimits | None = None,
    ) -> Planner:
        """Build the planner for ``config`` and ``cost_spec``."""
        built: Planner = self.planner(
            config, cost_spec, cost_limits=cost_limits, **dict(self.options)
        )
        return built


def planner_label(planner: object) -> str:
    """A short name for a planner, a planner class or a ``functools.partial`` of one, for
    logs, tables and recordings: the class's ``label`` (``"single"`` for
    :class:`~heyrobot.mpc.MPCSolver`, ``"tmpc"`` for :class:`~heyrobot.mpc.TopologyPlanner`)
    when it declares one, else the class name."""
    while isinstance(planner, (functools.partial, PlannerKind)):
        planner = planner.func if isinstance(planner, functools.partial) else planner.planner
    cls = planner if isinstance(planner, type) else type(planner)
    for base in cls.__mro__:
        label = base.__dict__.get("label")
        if isinstance(label, str):
            return label
    return cls.__name__
