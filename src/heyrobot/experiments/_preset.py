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

from dataclasses import replace

from heyrobot.mpc import MPCConfig, PlannerKind, TopologyPlanner, TopologySettings
from heyrobot.scenarios import PAPER_LIMITS, PAPER_ROBOT_RADIUS

__all__ = [
    "FAITHFUL_SETTINGS",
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

PAPER_QP_MIN_STEP = 1e-3
"""hpipm's smallest step length in the paper preset (``MPCConfig.qp_min_step``; the authors'
acados leaves hpipm's 1e-12). A QP that cannot be solved then stops after a few
interior-point iterations instead of running to the cap of 50, which the authors' ten solver
threads can afford and two cores cannot: on ``paper_corridor`` the solve p99 went from 15-23
ms to 13-15 ms (docs/mpc.md). ``faithful=True`` keeps hpipm's default."""

PAPER_RTI_ITERATIONS = 10
"""SQP-RTI iterations the authors' solver takes per tick at most, stopping earlier when the
planning time runs out (``solver_settings: acados: iterations: 10``, ``settings.yaml``
17-18; ``mpc_planner_solver/src/acados_solver_interface.cpp`` 99-116)."""


def paper_mpc_config(*, n_humans: int = 8, faithful: bool = False) -> MPCConfig:
    """The authors' planning problem: horizon N = 30 of 0.2 s (6 s), their bounds and radii
    (``tud-amr/mpc_planner``, ``mpc_planner_jackalsimulator/config/settings.yaml``).

    The people's radii come from the observations (0.3 m in the paper scenarios); the 0.1 m
    by which the authors' planner inflates them is the ``safety_margin``, so the collision
    constraint keeps the centres ``0.325 + 0.3 + 0.1 = 0.725`` m apart, the authors'
    ``r = r_r + r_h`` with ``r_h = 0.4`` (deterministic predictions:
    ``pedestrian_simulator/config/configuration.yaml`` 21; the ellipsoid constraint,
    ``mpc_planner_modules/scripts/ellipsoid_constraints.py`` 100). (``MPCConfig`` has one
    margin for people and walls: the walls get the same 0.1 m.) As in the authors' planner
    there is no clearance growing with the robot's speed (``human_deviation_*``), no stepping
    out of people's way (``yield_time``), no terminal
    stop (passive motion safety's, docs/safety.md: every number measured with this preset is
    without it) and no converging fallback solver (their acados SQP-RTI has none). The
    tick's deadline stays the library's (``max_wall_time``, 0.5 s), so that a run on the
    simulated clock is the same on a busy machine; on a real base, set it to the period's
    budget. Their planner is :func:`paper_planner`.

    Three things of heyrobot's stay, each measured in docs/reproducing.md and docs/mpc.md:
    the clearance is kept between the nodes too (``inflate_between_nodes``), one RTI step
    per tick, and a QP that cannot be solved stops early (:data:`PAPER_QP_MIN_STEP`). With
    ``faithful=True`` they go as well, and a robot with no plan brakes straight at
    :data:`PAPER_BRAKING` instead of taking the clearest of heyrobot's braking manoeuvres at
    its bound (the simulated base of the paper scenarios, like the planner, is bounded at
    2 m/s^2): up to :data:`PAPER_RTI_ITERATIONS` RTI steps, the node clearance only,
    hpipm's default step length.

    Args:
        n_humans: Human slots of the MPC (the authors use up to 12, filled with dummies; 8
            people share the paper corridor).
        faithful: The authors' settings where the preset keeps heyrobot's (see above).

    Raises:
        ConfigError: For a bad slot count.
    """
    config = MPCConfig(
        horizon=30,
        dt=0.2,
        limits=PAPER_LIMITS,
        robot_radius=PAPER_ROBOT_RADIUS,
        human_radius=PAPER_HUMAN_RADIUS,
        safety_margin=PAPER_HUMAN_INFLATION,
        n_humans=n_humans,
        human_deviation_speed=0.0,
        human_deviation_acceleration=0.0,
        yield_time=0.0,
        terminal_stop=False,
        fallback_nlp_solver=None,
        qp_min_step=PAPER_QP_MIN_STEP,
    )
    if not faithful:
        return config
    return replace(
        config,
        inflate_between_nodes=False,
        brake_deceleration=PAPER_BRAKING,
        brake_turns=False,
        rti_iterations=PAPER_RTI_ITERATIONS,
        qp_min_step=MPCConfig.qp_min_step,
    )


PAPER_GUIDED_ITERATIONS = 5
"""RTI steps a guided MPC of the paper preset takes per tick at most. The authors' take up to
:data:`PAPER_RTI_ITERATIONS`, each planner on its own thread of a desktop processor
(``#pragma omp parallel for num_threads(8)``, ``guidance_constraints.cpp`` 279); on two cores
five candidates of ten steps each do not fit a tick, so a guided candidate not usable yet
goes on from its iterate at the next tick."""

PAPER_SETTINGS = TopologySettings(
    n_guided=4,
    guided_iterations=PAPER_GUIDED_ITERATIONS,
    give_up_after=2,
    cold_starts=2,
    consistency_bonus=0.25,
    consistency_unguided=False,
    avoid_dead_ends=False,
)
"""The T-MPC of the paper preset: 4 guided MPCs plus the unguided one (T-MPC++:
``config/guidance_planner.yaml`` ``n_paths: 4``, ``settings.yaml`` ``use_t-mpc++: true``),
ranked as the authors': the guided candidate of the class executed last tick has its
objective multiplied by 0.75 (``guidance_planner.yaml`` 36-37,
``mpc_planner_modules/src/guidance_constraints.cpp`` 358-359; none after the unguided plan
was executed, ``guidance_planner`` ``src/global_guidance.cpp`` 714-739) and the cheapest
feasible plan wins (``guidance_constraints.cpp`` 416-434). The class constraints and the
walls stay heyrobot's (:data:`FAITHFUL_SETTINGS` has the authors'). For the time per tick on
two cores, a guided MPC takes :data:`PAPER_GUIDED_ITERATIONS` RTI steps per tick at most, at
most two new classes start from their guidance per tick (the others wait a tick), and once the
unguided MPC has an optimal plan a guided one still not usable after two steps stops there
(``give_up_after``: its QPs mostly cannot be solved, and each such step costs 3-7 ms;
docs/mpc.md)."""

FAITHFUL_SETTINGS = replace(
    PAPER_SETTINGS,
    class_rows=8,
    class_constraints="linearized",
    corridor_constraints=False,
)
"""The authors' T-MPC++ with their class constraints and no walls: each guided MPC is kept in
its class by one halfspace per person and stage, the plane 1 mm plus the robot's radius from
the person's centre facing the guidance (``mpc_planner_modules/scripts/guidance_constraints.py``
37-41, ``src/linearized_constraints.cpp`` 20-22 and 61-105; 8 rows for the 8 people of the
paper corridor, the authors' other 4 of ``max_obstacles: 12`` being dummies), and the MPCs
have no static constraints (``mpc_planner_jackalsimulator/scripts/
generate_jackalsimulator_solver.py`` 36-58 and 94-103, ``linearized_constraints:
add_halfspaces: 0``, ``settings.yaml`` 42-43): the corridor only bounds the guidance."""


def paper_planner(*, faithful: bool = False) -> PlannerKind:
    """The authors' planner as a value: the topology-guided MPC with :data:`PAPER_SETTINGS`
    (``faithful``: :data:`FAITHFUL_SETTINGS`). Build it with
    ``paper_planner()(paper_mpc_config())``."""
    return PlannerKind(TopologyPlanner, settings=FAITHFUL_SETTINGS if faithful else PAPER_SETTINGS)
