"""Named simulated scenarios.

Example:
    >>> from heyrobot import scenarios
    >>> scenarios.names()[:4]
    ('corridor', 'crossing', 'crossing_groups', 'follow')
    >>> robot = scenarios.make("corridor", seed=3, humans=12)
"""

from heyrobot.scenarios._builtin import (
    CorridorOptions,
    CrossingOptions,
    FollowOptions,
    GoalOptions,
    HeadOnOptions,
    OpenCrowdOptions,
)
from heyrobot.scenarios._paper import (
    PAPER_LIMITS,
    PAPER_ROBOT_RADIUS,
    FinishRobot,
    PaperCorridorOptions,
    PaperFollowOptions,
    SpawnRegion,
    SpawnRegionFlow,
)
from heyrobot.scenarios._registry import (
    ScenarioInfo,
    ScenarioOptions,
    describe,
    make,
    names,
    options_of,
    register,
    resolve_options,
)
from heyrobot.scenarios._yielding import (
    CrossingGroupsOptions,
    OvertakingOptions,
    StandingOptions,
)

__all__ = [
    "PAPER_LIMITS",
    "PAPER_ROBOT_RADIUS",
    "CorridorOptions",
    "CrossingGroupsOptions",
    "CrossingOptions",
    "FinishRobot",
    "FollowOptions",
    "GoalOptions",
    "HeadOnOptions",
    "OpenCrowdOptions",
    "OvertakingOptions",
    "PaperCorridorOptions",
    "PaperFollowOptions",
    "ScenarioInfo",
    "ScenarioOptions",
    "SpawnRegion",
    "SpawnRegionFlow",
    "StandingOptions",
    "describe",
    "make",
    "names",
    "options_of",
    "register",
    "resolve_options",
]
