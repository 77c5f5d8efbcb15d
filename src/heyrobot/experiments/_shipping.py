"""heyrobot's own planner and safety on the paper's robot: ``--setup heyrobot``.

The paper-faithful setup (:func:`~heyrobot.experiments.paper_mpc_config`,
:func:`~heyrobot.experiments.paper_planner`) reproduces the authors' planner: a 6 s horizon,
a fixed clearance from people, the cheapest feasible candidate executed. This one runs the
same robot (the authors' Jackal: its bounds and radius) with what heyrobot ships: the
default horizon (N = 20, dt = 0.1 s), the speed-dependent, prediction-aware clearance, the
rest point kept out of people's way (docs/safety.md) and the topology-guided planner with
its default settings (unguided plans into a squeeze ranked last).
"""

from __future__ import annotations

from heyrobot.experiments._preset import PAPER_HUMAN_RADIUS
from heyrobot.mpc import MPCConfig, PlannerKind, TopologyPlanner
from heyrobot.scenarios import PAPER_LIMITS, PAPER_ROBOT_RADIUS

__all__ = ["SETUPS", "heyrobot_mpc_config", "heyrobot_planner"]

SETUPS: tuple[str, ...] = ("paper", "heyrobot")
"""The setups ``heyrobot reproduce navigation --setup`` runs: the authors' planner
(``"paper"``) or heyrobot's own (``"heyrobot"``)."""


def heyrobot_mpc_config() -> MPCConfig:
    """heyrobot's default problem and safety for the authors' robot: their bounds and radii
    (a person's radius from the observations), everything else :class:`MPCConfig`'s
    defaults."""
    return MPCConfig(
        limits=PAPER_LIMITS, robot_radius=PAPER_ROBOT_RADIUS, human_radius=PAPER_HUMAN_RADIUS
    )


def heyrobot_planner() -> PlannerKind:
    """heyrobot's topology-guided planner with its default settings, as a value. Build it
    with ``heyrobot_planner()(heyrobot_mpc_config())``."""
    return PlannerKind(TopologyPlanner)
