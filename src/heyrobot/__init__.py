"""heyrobot: talk to a mobile robot.

Language-model assistants turn requests such as "drive carefully" or "follow the closest
human" into cost functions for a model predictive controller that drives the robot among
people with hard collision constraints; the change happens while the robot keeps driving.

Quick start (offline, simulated)::

    from heyrobot import Navigator, scenarios

    with Navigator(scenarios.make("corridor", seed=1)) as nav:
        nav.schedule("Drive carefully.", at=2.0)
        episode = nav.run()
        metrics = episode.metrics()

Importing :mod:`heyrobot` is cheap: the controller, the assistants and the simulator load on
first use of their names.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from heyrobot.errors import CostSpecError, HeyRobotError

if TYPE_CHECKING:
    from heyrobot import scenarios
    from heyrobot.assistants import StubClient
    from heyrobot.costs import Behavior, CostSpec, ParamSpec, TermSpec
    from heyrobot.llm import OpenAIClient
    from heyrobot.mpc import MPCConfig, MPCSolver
    from heyrobot.navigator import Episode, Navigator, NavigatorConfig
    from heyrobot.robots.sim import SimRobot

__version__ = "0.1.0"
"""The package version."""

__all__ = [
    "Behavior",
    "CostSpec",
    "CostSpecError",
    "Episode",
    "HeyRobotError",
    "MPCConfig",
    "MPCSolver",
    "Navigator",
    "NavigatorConfig",
    "OpenAIClient",
    "ParamSpec",
    "SimRobot",
    "StubClient",
    "TermSpec",
    "__version__",
    "scenarios",
]

_LAZY = {
    "Behavior": "heyrobot.costs",
    "CostSpec": "heyrobot.costs",
    "ParamSpec": "heyrobot.costs",
    "TermSpec": "heyrobot.costs",
    "OpenAIClient": "heyrobot.llm",
    "StubClient": "heyrobot.assistants",
    "MPCConfig": "heyrobot.mpc",
    "MPCSolver": "heyrobot.mpc",
    "Episode": "heyrobot.navigator",
    "Navigator": "heyrobot.navigator",
    "NavigatorConfig": "heyrobot.navigator",
    "SimRobot": "heyrobot.robots.sim",
}


_SUBPACKAGES = frozenset(
    {
        "assistants",
        "control",
        "costs",
        "dynamics",
        "episodes",
        "errors",
        "experiments",
        "gym",
        "images",
        "llm",
        "llm_spec",
        "metrics",
        "mpc",
        "navigator",
        "perception",
        "robots",
        "scenarios",
        "testing",
        "viz",
    }
)
"""Subpackages reachable as attributes (``heyrobot.llm_spec.from_spec``) without importing them."""


def __getattr__(name: str) -> Any:
    """Load the heavier parts of the public surface, and subpackages, on first use."""
    if name in _SUBPACKAGES:
        return importlib.import_module(f"heyrobot.{name}")  # safe: a fixed set of our names
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module 'heyrobot' has no attribute {name!r}")
    module = importlib.import_module(where)  # safe: fixed table of our own submodules
    return getattr(module, name)
