"""The per-tick control code the :class:`~heyrobot.navigator.Navigator` and the gym
``MPCPolicy`` both sit on.

- :class:`TickPlanner`: one tick's planning (the followed person, a distance request the
  scene cannot meet, predictions, the safe flight corridor, the planner call, or a brake on a
  faulty observation);
- :func:`observation_faults` and :func:`brake_plan`: what makes an observation untrustworthy
  and the stop sent instead of a plan; :func:`relevant_people`: the people planned with
  (those within :data:`FAR_PERSON_M` of the robot);
- :class:`ActiveBehavior`: the behaviour in effect and its planner, and the one way a new
  behaviour is swapped in (a new planner at once, new weights blended, :class:`Blend`);
- :func:`initial_behavior` and :func:`scene_limits`: the starting behaviour of a task and the
  workspace costs are checked over.
"""

from heyrobot.control._active import ActiveBehavior, close_quietly
from heyrobot.control._blend import Blend
from heyrobot.control._faults import (
    FAR_PERSON_M,
    MAX_PERSON_RADIUS_M,
    MAX_PERSON_SPEED_M_S,
    brake_plan,
    observation_faults,
    relevant_people,
)
from heyrobot.control._setup import WORKSPACE_MARGIN_M, carry_over, initial_behavior, scene_limits
from heyrobot.control._tick import DistanceKeeper, TickPlan, TickPlanner

__all__ = [
    "FAR_PERSON_M",
    "MAX_PERSON_RADIUS_M",
    "MAX_PERSON_SPEED_M_S",
    "WORKSPACE_MARGIN_M",
    "ActiveBehavior",
    "Blend",
    "DistanceKeeper",
    "TickPlan",
    "TickPlanner",
    "brake_plan",
    "carry_over",
    "close_quietly",
    "initial_behavior",
    "observation_faults",
    "relevant_people",
    "scene_limits",
]
