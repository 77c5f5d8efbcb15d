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

__all__ = [
    "PAPER_BRAKING",
    "PAPER_GUIDED_ITERATIONS",
    "PAPER_HUMAN_INFLATION",
    "PAPER_HUMAN_RADIUS",
    "PAPER_RTI_ITERATIONS",
    "PAPER_SETTINGS",
    "paper_mpc_config",
    "paper_planner",
]

PAPER_HUMAN_RADIUS = 0.3
"""A person's radius in the authors' metric [m] (``jackal_socialsim/scripts/metrics.py``:
``safe_radius = 0.3 + 0.325``)."""

PAPER_HUMAN_INFLATION = 0.1
"""How much the authors' planner inflates a person over the metric's radius [m]
(``obstacle_radius: 0.4`` in the planner settings)."""


PAPER_BRAKING = 3.0
"""How hard the authors' robot brakes when its MPC finds no plan [m/s^2]
(``deceleration_at_infeasible: 3.0``, ``mpc_planner_jackalsimulator/config/settings.yaml``
33), straight (``cmd.angular.z = 0``, ``src/ros1_jackalsimulator.cpp`` 190-201)."""

PAPER_RTI_ITERATIONS = 10
"""SQP-RTI iterations the authors' solver takes per tick at most, stopping earlier when the
planning time runs out (``solver_settings: acados: iterations: 10``, ``settings.yaml``
17-18; ``mpc_planner_solver/src/acados_solver_interface.cpp`` 99-116)."""


def paper_mpc_config(*, n_humans: int = 8) -> MPCConfig:
    """The authors' planning problem: horizon N = 30 of 0.2 s (6 s), their bounds, radii and
    solver settings (``tud-amr/mpc_planner``, ``mpc_planner_jackalsimulator``).

    The people's radii come from the observations (0.3 m in the paper scenarios); the 0.1 m
    by which the authors' planner inflates them is the ``safety_margin``, so the collision
    constraint keeps the centres ``0.325 + 0.3 + 0.1 = 0.725`` m apart at every node, the
    authors' ``r = r_r + r_h`` with ``r_h = 0.4`` (deterministic predictions:
    ``pedestrian_simulator/config/configuration.yaml`` 21, ``process_noise: [0.0, 0.0]``; the
    ellipsoid constraint, ``mpc_planner_modules/scripts/ellipsoid_constraints.py`` 100).
    (``MPCConfig`` has one margin for people and walls: the walls get the same 0.1 m.) What
    heyrobot's MPC adds for passive motion safety (docs/safety.md) is off, as the authors'
    planner has none of it: no clearance growing with the robot's speed
    (``human_deviation_*``), no inflation between nodes, no terminal stop. When no plan is
    found the robot brakes straight at :data:`PAPER_BRAKING`; RTI takes up to
    :data:`PAPER_RTI_ITERATIONS` steps per tick and there is no converging fallback solver
    (the authors' acados SQP-RTI has none). The tick's deadline stays the library's
    (``max_wall_time``, 0.5 s), so that a run on the simulated clock is the same on a busy
    machine; on a real base, set it to the period's budget. Their planner is
    :func:`paper_planner`.

    Args:
        n_humans: Human slots of the MPC (the authors use up to 12, filled with dummies; 8
            people share the paper corridor).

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
        human_deviation_speed=0.0,
        human_deviation_acceleration=0.0,
        inflate_between_nodes=False,
        terminal_stop=False,
        brake_deceleration=PAPER_BRAKING,
        brake_turns=False,
        rti_iterations=PAPER_RTI_ITERATIONS,
        fallback_nlp_solver=None,
    )


PAPER_GUIDED_ITERATIONS = 3
"""RTI steps a guided MPC of the paper preset takes per tick at most. The authors' take up to
:data:`PAPER_RTI_ITERATIONS`, each planner on its own thread of a desktop processor
(``#pragma omp parallel for num_threads(8)``, ``guidance_constraints.cpp`` 279); on two cores
five candidates of ten steps each would not fit a tick, so a guided candidate goes on from
its iterate at the next tick instead."""

PAPER_SETTINGS = TopologySettings(
    n_guided=4,
    guided_iterations=PAPER_GUIDED_ITERATIONS,
    class_rows=8,
    class_constraints="linearized",
    consistency_bonus=0.25,
    consistency_unguided=False,
    corridor_constraints=False,
    avoid_dead_ends=False,
)
"""The authors' T-MPC++ as :class:`~heyrobot.mpc.TopologySettings` (``tud-amr/mpc_planner``):
4 guided MPCs plus the unguided one (``n_paths: 4``, ``use_t-mpc++: true``); each guided
MPC is kept in its class by one halfspace per person and stage, the plane 1 mm plus the
robot's radius from the person's centre facing the guidance
(``mpc_planner_modules/scripts/guidance_constraints.py`` 37-41,
``src/linearized_constraints.cpp`` 20-22 and 61-105; 8 rows for the 8 people of the paper
corridor, the authors' other 4 of ``max_obstacles: 12`` being dummies); the guided
candidate of the class executed last tick has its objective multiplied by 0.75
(``config/guidance_planner.yaml`` 36-37, ``src/guidance_constraints.cpp`` 358-359; none
after the unguided plan was executed, ``guidance_planner`` ``src/global_guidance.cpp``
714-739) and the cheapest feasible plan wins (``guidance_constraints.cpp`` 416-434); the
MPCs have no static constraints (``scripts/generate_jackalsimulator_solver.py`` 36-58 and
94-103, ``linearized_constraints: add_halfspaces: 0``, ``settings.yaml`` 42-43): the
corridor only bounds the guidance."""


def paper_planner() -> PlannerKind:
    """The authors' planner as a value: the topology-guided MPC with
    :data:`PAPER_SETTINGS`. Build it with ``paper_planner()(paper_mpc_config())``."""
    return PlannerKind(TopologyPlanner, settings=PAPER_SETTINGS)
