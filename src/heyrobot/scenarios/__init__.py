"""Named simulated scenarios.

Example:
    >>> from heyrobot import scenarios
    >>> scenarios.names()
    ('corridor', 'crossing', 'follow', 'goal', 'open_crowd')
    >>> robot = scenarios.make("corridor", seed=3, humans=12)
"""

from heyrobot.scenarios._builtin import (
    CorridorOptions,
    CrossingOptions,
    FollowOptions,
    GoalOptions,
    OpenCrowdOptions,
)
from heyrobot.scenarios._registry import (
    ScenarioInfo,
    ScenarioOptions,
    describe,
    make,
    names,
    options_of,
    register,
)

__all__ = [
    "CorridorOptions",
    "CrossingOptions",
    "FollowOptions",
    "GoalOptions",
    "OpenCrowdOptions",
    "ScenarioInfo",
    "ScenarioOptions",
    "describe",
    "make",
    "names",
    "options_of",
    "register",
]
