"""The authors' planner settings as presets: the problem (:func:`paper_mpc_config`) and the
planner (:func:`paper_planner`).

From ``tud-amr/mpc_planner``: ``mpc_planner_jackalsimulator/config/settings.yaml`` (``N: 30``,
``integrator_step: 0.2``, ``control_frequency: 20``, ``robot_radius: 0.325``,
``obstacle_radius: 0.4``, ``max_obstacles: 12``), ``config/guidance_planner.yaml``
(``n_paths: 4`` guidance trajectories, T-MPC++ with the unguided planner in parallel) and
``solver_generator/solver_model.py`` (``ContouringSecondOrderUnicycleModel``: ``a`` in
[-2, 2] m/s^2, ``|w| <= 0.8`` rad/s, ``v`` in [-0.01, 3] m/s).
"""

from __future__ import annotations

from heyrobot.mpc import MPCConfig, PlannerKind, TopologyPlanner, TopologySettings
from heyrobot.scenarios import PAPER_LIMITS, PAPER_ROBOT_RADIUS

__all__ = ["PAPER_HUMAN_INFLATION", "PAPER_HUMAN_RADIUS", "paper_mpc_config", "paper_planner"]

PAPER_HUMAN_RADIUS = 0.3
"""A person's radius in the authors' metric [m] (``jackal_socialsim/scripts/metrics.py``:
``safe_radius = 0.3 + 0.325``)."""

PAPER_HUMAN_INFLATION = 0.1
"""How much the authors' planner inflates a person over the metric's radius [m]
(``obstacle_radius: 0.4`` in the planner settings)."""


def paper_mpc_config(*, n_humans: int = 8) -> MPCConfig:
    """The authors' planning problem: horizon N = 30 of 0.2 s (6 s), their bounds and radii.

    The people's radii come from the observations (0.3 m in the paper scenarios); the 0.1 m
    by which the authors' planner inflates them is the ``safety_margin``, so the collision
    constraint keeps the centres ``0.325 + 0.3 + 0.1 = 0.725`` m apart, the authors'
    ``r = r_r + r_h`` with ``r_h = 0.4``. (``MPCConfig`` has one margin for people and walls:
    the walls get the same 0.1 m.) Where ``MPCConfig`` has a speed-dependent clearance from
    people (``human_deviation_speed``, ``human_deviation_acceleration``), the preset turns
    both off: the authors' planner keeps the fixed clearance only; likewise ``yield_time``
    (the rest point kept out of people's paths). The terminal stop of passive motion safety
    (docs/safety.md) is not a setting and stays. Their planner is
    :func:`paper_planner`.

    Args:
        n_humans: Human slots of the MPC (the authors use up to 12; 8 people share the
            paper corridor).

    Raises:
        ConfigError: For a bad slot count.
    """
    return MPCConfig(
        horizon=30,
        dt=0.2,
        limits=PAPER_LIMITS,
        robot_radius=PAPER_ROBOT_RADIUS,
        human_radius=PAPER_HUMAN_RADIUS,
        safety_margin=PAPER_HUMAN_INFLATION,
        n_humans=n_humans,
        # The authors' planner keeps a fixed clearance from people, not one that grows with
        # the robot's speed (the terminal stop of passive safety stays: no setting lifts it).
        human_deviation_speed=0.0,
        human_deviation_acceleration=0.0,
        # Nor does it keep its rest point out of people's predicted paths.
        yield_time=0.0,
    )


def paper_planner() -> PlannerKind:
    """The authors' planner as a value: the topology-guided MPC executing the cheapest
    feasible candidate, as the authors' does (``TopologySettings(avoid_dead_ends=False)``;
    ranking unguided plans that head into a squeeze last is this library's addition,
    docs/safety.md). Build it with ``paper_planner()(paper_mpc_config())``."""
    return PlannerKind(TopologyPlanner, settings=TopologySettings(avoid_dead_ends=False))
