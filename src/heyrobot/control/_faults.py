"""Observation checks, and the braking plan sent instead of a plan when one cannot be trusted."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from heyrobot.robots import Command, Observation

if TYPE_CHECKING:
    from heyrobot.mpc import MPCConfig, Plan

__all__ = ["brake_plan", "observation_faults"]


def observation_faults(obs: Observation) -> list[str]:
    """What makes an observation untrustworthy, one line each (empty when it is fine)."""
    faults: list[str] = []
    robot = obs.robot
    try:
        state = np.array([robot.x, robot.y, robot.theta, robot.v, robot.omega], dtype=float)
    except (TypeError, ValueError, AttributeError):
        return ["the robot state is not a RobotState of numbers"]
    if not np.all(np.isfinite(state)):
        faults.append(f"the robot state is not finite ({robot})")
    if obs.humans:
        try:
            people = np.array([(h.x, h.y, h.vx, h.vy, h.radius) for h in obs.humans], dtype=float)
        except (TypeError, ValueError, AttributeError):
            return [*faults, "a tracked person is not a HumanState of numbers"]
        bad = ~np.all(np.isfinite(people), axis=1)
        if np.any(bad):
            ids = [obs.humans[i].id for i in np.flatnonzero(bad)[:5]]
            faults.append(f"tracked people with non-finite state: ids {ids}")
        small = np.isfinite(people[:, 4]) & (people[:, 4] <= 0.0)
        if np.any(small):
            ids = [obs.humans[i].id for i in np.flatnonzero(small)[:5]]
            faults.append(f"tracked people with a non-positive radius: ids {ids}")
    return faults


def brake_plan(
    cfg: MPCConfig, obs: Observation, reasons: tuple[str, ...], *, fault: bool = True
) -> Plan:
    """A straight stop at maximum deceleration, without the solver; ``reasons`` (the
    observation's faults, or with ``fault=False`` why there is nothing to plan) go into the
    plan's message."""
    from heyrobot.dynamics import UnicycleModel
    from heyrobot.mpc import Plan, brake_inputs, rollout

    start = time.perf_counter()
    model = UnicycleModel(limits=cfg.limits)
    state = obs.robot.as_array()
    if not np.all(np.isfinite(state)):
        # No trustworthy state: decelerate as hard as allowed; the base clamps the speed.
        v = float(state[3]) if math.isfinite(state[3]) else cfg.limits.v_max
        inputs = brake_inputs(model, v, cfg.horizon, cfg.dt)
        states = np.full((cfg.horizon + 1, 4), np.nan)
    else:
        inputs = brake_inputs(model, float(state[3]), cfg.horizon, cfg.dt)
        states = rollout(model, state, inputs, cfg.dt)
    command = Command(a=float(inputs[0, 0]), omega=0.0)
    return Plan(
        command=command,
        states=states,
        inputs=inputs,
        status="brake",
        cost=math.nan,
        iterations=0,
        solve_time_s=time.perf_counter() - start,
        message=("braking (observation fault: " if fault else "braking (")
        + "; ".join(reasons)
        + ")",
        solver="brake",
    )
