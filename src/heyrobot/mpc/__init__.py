"""Model predictive control with hard human and static-obstacle constraints.

:class:`MPCSolver` transcribes the second-order unicycle with RK4 direct multiple shooting in
CasADi Opti. Human predictions, the safe-flight-corridor halfspaces, the reference path, the
goal, the cost weights and the tunable parameters are all parameters of one compiled
problem, so only a change of the cost *structure* needs a new solver.

A planner is a value: anything implementing :class:`Planner` (the single :class:`MPCSolver`,
the topology-guided :class:`TopologyPlanner`, or your own) is handed to the Navigator, which
gets the one it drives with from :func:`make_planner`.
"""

from heyrobot.mpc._config import MPCConfig, NLPSolverName, TopologySettings
from heyrobot.mpc._context import MPCContext
from heyrobot.mpc._make import make_planner
from heyrobot.mpc._path import Polyline
from heyrobot.mpc._plan import Plan, PlanStatus
from heyrobot.mpc._planner import Planner, PlannerFactory, PlannerKind, WarmStart, planner_label
from heyrobot.mpc._ranking import CandidateResult, TopologyChoice
from heyrobot.mpc._safety import brake_inputs, rollout
from heyrobot.mpc._solver import MPCSolver
from heyrobot.mpc._topology import GuidedWarmStart, TopologyPlanner, TopologyWarmStart
from heyrobot.mpc.corridor import safe_flight_corridor

__all__ = [
    "CandidateResult",
    "GuidedWarmStart",
    "MPCConfig",
    "MPCContext",
    "MPCSolver",
    "NLPSolverName",
    "Plan",
    "PlanStatus",
    "Planner",
    "PlannerFactory",
    "PlannerKind",
    "Polyline",
    "TopologyChoice",
    "TopologyPlanner",
    "TopologySettings",
    "TopologyWarmStart",
    "WarmStart",
    "brake_inputs",
    "make_planner",
    "planner_label",
    "rollout",
    "safe_flight_corridor",
]
