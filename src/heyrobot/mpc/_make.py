"""The one place a controller gets its planner from: :func:`make_planner`."""

from __future__ import annotations

from typing import TYPE_CHECKING

from heyrobot.errors import ConfigError
from heyrobot.mpc._planner import Planner, PlannerFactory
from heyrobot.mpc._solver import MPCSolver

if TYPE_CHECKING:
    from heyrobot.costs import CostLimits, CostSpec
    from heyrobot.mpc._config import MPCConfig

__all__ = ["make_planner"]


def make_planner(
    config: MPCConfig,
    cost_spec: CostSpec,
    *,
    cost_limits: CostLimits | None = None,
    planner: Planner | PlannerFactory | None = None,
) -> Planner:
    """A planner for ``cost_spec``, from a planner, a planner factory, or the default.

    The one place a controller gets its planner from:

    * ``planner`` a :class:`Planner` (used as a prototype: it is not solved with or closed
      here): ``planner.rebuild(cost_spec, cost_limits=cost_limits)``;
    * ``planner`` a :class:`PlannerFactory` (a planner class or a partial of one):
      ``planner(config, cost_spec, cost_limits=cost_limits)``;
    * ``None``: an :class:`~heyrobot.mpc.MPCSolver` for ``config``.

    Args:
        config: The MPC configuration (for a factory or the default planner).
        cost_spec: The cost to minimise.
        cost_limits: Bounds and workspace the cost is checked with.
        planner: The planner to build from, e.g.
            ``TopologyPlanner(config, settings=TopologySettings(n_guided=4))`` or
            ``functools.partial(TopologyPlanner, settings=...)``.

    Raises:
        ConfigError: If ``planner`` is neither a :class:`Planner` nor callable, or a factory
            does not return a :class:`Planner`.
        CostSpecError: If the cost does not compile.
        SolverError: If the planner cannot be built.
    """
    if planner is None:
        return MPCSolver(config, cost_spec, cost_limits=cost_limits)
    if isinstance(planner, Planner):
        rebuilt: Planner = planner.rebuild(cost_spec, cost_limits=cost_limits)
        return rebuilt
    if not callable(planner):
        raise ConfigError(
            "planner must implement heyrobot.mpc.Planner (solve, rebuild, warm_start, "
            "set_warm_start, reset_warm_start, close, config, diagnostics) or be a planner "
            f"class or factory, got {planner!r}"
        )
    built = planner(config, cost_spec, cost_limits=cost_limits)
    if not isinstance(built, Planner):
        raise ConfigError(f"the planner factory {planner!r} returned {built!r}, not a Planner")
    return built
