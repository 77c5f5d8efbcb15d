"""The navigator's calls into a robot backend and what it reads off an observation."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot._validate import is_int, is_number
from heyrobot.control import TickPlan
from heyrobot.episodes import TickRecord
from heyrobot.errors import HeyRobotError, RobotError
from heyrobot.robots import Command, Observation

__all__ = ["SplitStep", "human_arrays", "initial_time", "robot_call", "tick_record"]

_R = TypeVar("_R")


@runtime_checkable
class SplitStep(Protocol):
    """A self-paced robot whose ``step`` is two calls the navigator may make itself:
    ``send`` publishes the command at once, ``next_observation`` waits for the next tick
    and observes (``step(c)`` is ``send(c)`` then ``next_observation()``). The navigator
    then records the tick, calls the recorder and works ahead for the next tick between the
    two, while the robot waits, so the observation-to-command path holds only the planning.
    (A collision the next observation reports is set in the tick's record afterwards.)"""

    def send(self, command: Command) -> None:
        """Publish ``command`` now."""
        ...

    def next_observation(self) -> Observation:
        """Wait for the next tick and return its observation."""
        ...


def robot_call(what: str, call: Callable[..., _R], *args: Any, **kwargs: Any) -> _R:
    """Call a robot backend; anything but a HeyRobotError is wrapped in RobotError."""
    try:
        return call(*args, **kwargs)
    except HeyRobotError:
        raise
    except Exception as exc:
        raise RobotError(f"the robot's {what}() failed: {type(exc).__name__}: {exc}") from exc


def initial_time(obs: Observation) -> float:
    t = getattr(obs, "time", math.nan)
    if is_number(t) and math.isfinite(t):
        return float(t)
    return 0.0


def human_arrays(obs: Observation) -> tuple[FloatArray, FloatArray]:
    if not obs.humans:
        return np.zeros((0, 2)), np.zeros(0)
    humans = np.array([(h.x, h.y) for h in obs.humans], dtype=float)
    radii = np.array([h.radius for h in obs.humans], dtype=float)
    return humans, radii


def tick_record(
    index: int,
    now: float,
    tick_start: float,
    obs: Observation,
    planned: TickPlan,
    version: int,
    blending: bool,
    collision: bool,
) -> TickRecord:
    """The record of a tick planned from ``obs``."""
    plan = planned.plan
    humans, radii = human_arrays(obs)
    return TickRecord(
        index=index,
        time=now,
        state=obs.robot,
        command=plan.command,
        status=plan.status,
        solve_time_s=plan.solve_time_s,
        tick_time_s=time.perf_counter() - tick_start,
        cost=plan.cost,
        behavior_version=version,
        blending=blending,
        humans=humans,
        human_radii=radii,
        collision=collision,
        plan_states=plan.states,
        human_ids=tuple(h.id if is_int(h.id) else -1 for h in obs.humans),
        faults=planned.faults,
    )
