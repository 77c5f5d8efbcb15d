"""The scenario registry: named factories of ready-made simulated worlds."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from heyrobot.errors import ConfigError, ScenarioError
from heyrobot.robots.sim import (
    Scene,
    SimConfig,
    SimRobot,
)

__all__ = [
    "ScenarioInfo",
    "ScenarioOptions",
    "describe",
    "make",
    "names",
    "options_of",
    "register",
    "resolve_options",
]


RobotFactory = Callable[[Scene, SimConfig, "int | None", Any], SimRobot]
"""``(scene, config, seed, options) -> SimRobot``: how a scenario builds its robot (a
subclass with its own end-of-task rule, for instance)."""


@dataclass(frozen=True, kw_only=True)
class ScenarioOptions(SimConfig):
    """Options every scenario accepts; scenarios subclass this to add their own.

    Every :class:`~heyrobot.robots.sim.SimConfig` setting (``dt``, ``limits``,
    ``max_time``, ``follow_distance``, ``noise``, ...) is an option, with the same default
    and validation, plus the number of pedestrians.
    """

    humans: int = 10
    """Number of pedestrians (besides a person to follow)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if (
            isinstance(self.humans, bool)
            or not isinstance(self.humans, int)
            or not 0 <= self.humans <= 500
        ):
            raise ScenarioError(f"humans must be an integer in 0..500, got {self.humans!r}")

    def sim_config(self) -> SimConfig:
        """The :class:`SimConfig` these options describe (their simulator settings)."""
        return SimConfig(
            **{f.name: getattr(self, f.name) for f in dataclasses.fields(SimConfig) if f.init}
        )


@dataclass(frozen=True, kw_only=True)
class ScenarioInfo:
    """A registered scenario."""

    name: str
    """Registry name."""
    description: str
    """One line on what the scenario is."""
    options: type[ScenarioOptions]
    """Options dataclass the factory takes."""
    build: Callable[[Any], Scene]
    """Builds the scene from validated options."""
    robot: RobotFactory | None = None
    """Builds the robot from the scene, the simulator settings, the seed and the options
    (``None``: a plain :class:`~heyrobot.robots.sim.SimRobot`)."""


_REGISTRY: dict[str, ScenarioInfo] = {}


def register(
    name: str,
    build: Callable[[Any], Scene],
    *,
    options: type[ScenarioOptions] = ScenarioOptions,
    description: str = "",
    replace: bool = False,
    robot: RobotFactory | None = None,
) -> None:
    """Add a scenario to the registry.

    Args:
        name: Registry name (an identifier such as ``"my_hall"``).
        build: Function from an ``options`` instance to the :class:`~heyrobot.robots.sim.Scene`.
        options: The options dataclass (a subclass of :class:`ScenarioOptions`).
        description: One line shown by :func:`describe`.
        replace: Allow replacing an existing scenario of that name.
        robot: Builds the robot, ``(scene, config, seed, options) -> SimRobot``; by default
            a plain :class:`~heyrobot.robots.sim.SimRobot`.

    Raises:
        ScenarioError: If the name is taken (and ``replace`` is false), not an identifier, or
            ``options`` is not a :class:`ScenarioOptions` dataclass.
    """
    if not name.isidentifier():
        raise ScenarioError(f"scenario names must be identifiers, got {name!r}")
    if name in _REGISTRY and not replace:
        raise ScenarioError(
            f"scenario {name!r} is already registered; pass replace=True to replace it"
        )
    if not (isinstance(options, type) and issubclass(options, ScenarioOptions)):
        raise ScenarioError("options must be a subclass of ScenarioOptions")
    if robot is not None and not callable(robot):
        raise ScenarioError("robot must be a callable (scene, config, seed, options) -> SimRobot")
    _REGISTRY[name] = ScenarioInfo(
        name=name, description=description, options=options, build=build, robot=robot
    )


def names() -> tuple[str, ...]:
    """Names of the registered scenarios, sorted."""
    return tuple(sorted(_REGISTRY))


def describe() -> dict[str, str]:
    """Scenario names mapped to their one-line descriptions."""
    return {name: _REGISTRY[name].description for name in names()}


def _info(name: str) -> ScenarioInfo:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ScenarioError(
            f"unknown scenario {name!r}; choose one of: {', '.join(names())}"
        ) from None


def options_of(name: str) -> tuple[str, ...]:
    """The option names scenario ``name`` accepts, sorted.

    Raises:
        ScenarioError: If the scenario is unknown.
    """
    return tuple(sorted(f.name for f in dataclasses.fields(_info(name).options)))


def resolve_options(name: str, **options: Any) -> ScenarioOptions:
    """The validated options of scenario ``name``: its defaults with ``options`` applied.

    Raises:
        ScenarioError: For an unknown scenario, an unknown option or an invalid value.
    """
    info = _info(name)
    valid = options_of(name)
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ScenarioError(
            f"unknown option(s) {', '.join(unknown)} for scenario {name!r}; "
            f"valid options: {', '.join(valid)}"
        )
    try:
        return info.options(**options)
    except ScenarioError:
        raise
    except (ConfigError, TypeError) as exc:
        raise ScenarioError(f"invalid option for scenario {name!r}: {exc}") from exc


def make(name: str, *, seed: int | None = None, **options: Any) -> SimRobot:
    """Build a :class:`~heyrobot.robots.sim.SimRobot` for a named scenario.

    Args:
        name: A registered scenario (see :func:`names`).
        seed: Seed of the first episode (``reset()`` without a seed uses it).
        **options: Scenario options (see :func:`options_of`), e.g. ``humans=12``.

    Returns:
        A robot ready to be reset.

    Raises:
        ScenarioError: For an unknown scenario, an unknown option or an invalid value.
    """
    info = _info(name)
    valid = options_of(name)
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ScenarioError(
            f"unknown option(s) {', '.join(unknown)} for scenario {name!r}; "
            f"valid options: {', '.join(valid)}"
        )
    try:
        opts = info.options(**options)
        scene = info.build(opts)
        config = opts.sim_config()
    except ScenarioError:
        raise
    except (ConfigError, TypeError) as exc:
        raise ScenarioError(f"invalid option for scenario {name!r}: {exc}") from exc
    if info.robot is not None:
        return info.robot(scene, config, seed, opts)
    return SimRobot(scene, config=config, seed=seed)
