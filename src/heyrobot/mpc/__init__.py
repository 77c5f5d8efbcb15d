"""Model predictive control with hard human and static-obstacle constraints.

:class:`MPCSolver` transcribes the second-order unicycle with RK4 direct multiple shooting in
CasADi Opti. Human predictions, the safe-flight-corridor halfspaces, the reference path, the
goal, the cost weights and the tunable parameters are all parameters of one compiled
problem, so only a change of the cost *structure* needs a new solver.
"""

from heyrobot.mpc._config import MPCConfig, SolverName, TopologySettings
from heyrobot.mpc._context import MPCContext
from heyrobot.mpc._path import Polyline
from heyrobot.mpc._plan import Plan, PlanStatus
from heyrobot.mpc._planner import GuidedWarmStart, Planner, WarmStart
from heyrobot.mpc._ranking import CandidateResult, TopologyChoice
from heyrobot.mpc._safety import brake_inputs, rollout
from heyrobot.mpc._solver import MPCSolver
from heyrobot.mpc.corridor import safe_flight_corridor
from heyrobot.mpc.topology import TopologyPlanner, make_planner

__all__ = [
    "CandidateResult",
    "GuidedWarmStart",
    "MPCConfig",
    "MPCContext",
    "MPCSolver",
    "Plan",
    "PlanStatus",
    "Planner",
    "Polyline",
    "SolverName",
    "TopologyChoice",
    "TopologyPlanner",
    "TopologySettings",
    "WarmStart",
    "brake_inputs",
    "make_planner",
    "rollout",
    "safe_flight_corridor",
]
