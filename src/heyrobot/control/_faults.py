"""Observation checks, and the braking plan sent instead of a plan when one cannot be trusted.

An observation is checked against what the MPC can plan with (:mod:`heyrobot.mpc` refuses a
context with positions beyond ``MAX_COORDINATE`` and cannot start from a state beyond
``MAX_STATE``) and against what a person can be. A value that makes no sense *near the
robot* is a fault: the tick brakes. A person far beyond anything the robot can reach within
its horizon is irrelevant, whatever the tracker says about them: :func:`relevant_people`
leaves them out of planning and the tick planner reports them once.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from heyrobot.robots import Command, HumanState, Observation

if TYPE_CHECKING:
    from heyrobot.mpc import MPCConfig, Plan

__all__ = [
    "FAR_PERSON_M",
    "MAX_PERSON_RADIUS_M",
    "MAX_PERSON_SPEED_M_S",
    "brake_plan",
    "observation_faults",
    "relevant_people",
]

FAR_PERSON_M = 1000.0
"""A person whose disc is farther than this from the robot's centre [m] is left out of
planning (and reported): no one reaches the robot from there within any horizon the MPC
plans over, and such a value (a tracker's ghost at 1e6 m) must not stop the robot."""
MAX_PERSON_SPEED_M_S = 20.0
"""Fastest a person near the robot may be tracked at [m/s] (the UDP tracker restarts a
track beyond the same speed): a faster one is a sensor fault (a tracker dividing by a
near-zero time step), and the robot brakes."""
MAX_PERSON_RADIUS_M = 10.0
"""Largest radius of a person near the robot [m] (the UDP tracker's bound too); a larger
one is a sensor fault."""

_MAX_COORDINATE = 1e6  # heyrobot.mpc's MAX_COORDINATE and MAX_STATE, without importing it
_MAX_IDS = 5


def _ids(obs: Observation, mask: np.ndarray) -> list[object]:
    return [obs.humans[i].id for i in np.flatnonzero(mask)[:_MAX_IDS]]


def observation_faults(obs: Observation) -> list[str]:
    """What makes an observation untrustworthy, one line each (empty when it is fine).

    Faults: a robot state that is not numbers, not finite or beyond what the MPC plans from
    (1e6); a tracked person that is not numbers, not finite or with a non-positive radius;
    a person near the robot (within :data:`FAR_PERSON_M`) moving faster than
    :data:`MAX_PERSON_SPEED_M_S` or wider than :data:`MAX_PERSON_RADIUS_M`. People farther
    than :data:`FAR_PERSON_M` are not faults (see :func:`relevant_people`). A task's path and
    goal are checked when the :class:`~heyrobot.task.Task` is made (within 1e6 m, a path of
    two distinct way-points).
    """
    fast = _float_faults(obs)
    if fast is not None:
        return fast
    faults: list[str] = []
    robot = obs.robot
    try:
        state = np.array([robot.x, robot.y, robot.theta, robot.v, robot.omega], dtype=float)
    except (TypeError, ValueError, AttributeError, OverflowError):
        return ["the robot state is not a RobotState of numbers"]
    if not np.all(np.isfinite(state)):
        faults.append(f"the robot state is not finite ({robot})")
    elif np.max(np.abs(state[:4])) > _MAX_COORDINATE:
        faults.append(
            f"the robot state is out of range (x, y, theta or v beyond {_MAX_COORDINATE:g})"
        )
    if obs.humans:
        try:
            people = np.array([(h.x, h.y, h.vx, h.vy, h.radius) for h in obs.humans], dtype=float)
        except (TypeError, ValueError, AttributeError, OverflowError):
            return [*faults, "a tracked person is not a HumanState of numbers"]
        faults.extend(_people_faults(obs, people, state))
    return faults


def _float_faults(obs: Observation) -> list[str] | None:
    """:func:`observation_faults` of an observation whose numbers are all floats (what
    backends send), without numpy's per-call overhead; ``None`` for any other."""
    robot = obs.robot
    try:
        state = (robot.x, robot.y, robot.theta, robot.v, robot.omega)
        people = [(h.x, h.y, h.vx, h.vy, h.radius) for h in obs.humans]
    except AttributeError:
        return None
    if not all(isinstance(v, float) for v in state) or not all(
        isinstance(v, float) for person in people for v in person
    ):
        return None
    faults: list[str] = []
    isfinite = math.isfinite
    if not all(isfinite(v) for v in state):
        faults.append(f"the robot state is not finite ({robot})")
    elif max(abs(v) for v in state[:4]) > _MAX_COORDINATE:
        faults.append(
            f"the robot state is out of range (x, y, theta or v beyond {_MAX_COORDINATE:g})"
        )
    if not people:
        return faults

    def ids(mask: list[bool]) -> list[object]:
        found: list[object] = [obs.humans[i].id for i, bad in enumerate(mask) if bad]
        return found[:_MAX_IDS]

    finite = [all(isfinite(v) for v in person) for person in people]
    if not all(finite):
        faults.append(f"tracked people with non-finite state: ids {ids([not f for f in finite])}")
    small = [isfinite(p[4]) and p[4] <= 0.0 for p in people]
    if any(small):
        faults.append(f"tracked people with a non-positive radius: ids {ids(small)}")
    usable = [f and not s for f, s in zip(finite, small, strict=True)]
    if not any(usable):
        return faults
    sx, sy = state[0], state[1]
    if isfinite(sx) and isfinite(sy):
        near = [
            u and not (math.hypot(p[0] - sx, p[1] - sy) - p[4] > FAR_PERSON_M)
            for u, p in zip(usable, people, strict=True)
        ]
    else:  # with no trustworthy robot position, nobody can be called far
        near = usable
    fast = [
        n and math.hypot(p[2], p[3]) > MAX_PERSON_SPEED_M_S
        for n, p in zip(near, people, strict=True)
    ]
    if any(fast):
        faults.append(
            f"tracked people moving implausibly fast (over {MAX_PERSON_SPEED_M_S:g} m/s): "
            f"ids {ids(fast)}"
        )
    wide = [n and p[4] > MAX_PERSON_RADIUS_M for n, p in zip(near, people, strict=True)]
    if any(wide):
        faults.append(
            f"tracked people with an implausible radius (over {MAX_PERSON_RADIUS_M:g} m): "
            f"ids {ids(wide)}"
        )
    return faults


def _people_faults(obs: Observation, people: np.ndarray, state: np.ndarray) -> list[str]:
    faults: list[str] = []
    finite = np.all(np.isfinite(people), axis=1)
    if not np.all(finite):
        faults.append(f"tracked people with non-finite state: ids {_ids(obs, ~finite)}")
    small = np.isfinite(people[:, 4]) & (people[:, 4] <= 0.0)
    if np.any(small):
        faults.append(f"tracked people with a non-positive radius: ids {_ids(obs, small)}")
    usable = finite & ~small
    if not np.any(usable):
        return faults
    with np.errstate(over="ignore", invalid="ignore"):
        gap = np.hypot(people[:, 0] - state[0], people[:, 1] - state[1]) - people[:, 4]
        speed = np.hypot(people[:, 2], people[:, 3])
    # With no trustworthy robot position, nobody can be called far.
    near = usable & ~(gap > FAR_PERSON_M) if np.all(np.isfinite(state[:2])) else usable
    fast = near & (speed > MAX_PERSON_SPEED_M_S)
    if np.any(fast):
        faults.append(
            f"tracked people moving implausibly fast (over {MAX_PERSON_SPEED_M_S:g} m/s): "
            f"ids {_ids(obs, fast)}"
        )
    wide = near & (people[:, 4] > MAX_PERSON_RADIUS_M)
    if np.any(wide):
        faults.append(
            f"tracked people with an implausible radius (over {MAX_PERSON_RADIUS_M:g} m): "
            f"ids {_ids(obs, wide)}"
        )
    return faults


def relevant_people(obs: Observation) -> tuple[Observation, tuple[HumanState, ...]]:
    """``obs`` without the people farther than :data:`FAR_PERSON_M` from the robot, and those.

    Call it on an observation without faults (:func:`observation_faults`); ``obs`` itself
    comes back when nobody is that far.
    """
    if not obs.humans:
        return obs, ()
    r = obs.robot
    far = [math.hypot(h.x - r.x, h.y - r.y) - h.radius > FAR_PERSON_M for h in obs.humans]
    if not any(far):
        return obs, ()
    kept = tuple(h for h, gone in zip(obs.humans, far, strict=True) if not gone)
    left_out = tuple(h for h, gone in zip(obs.humans, far, strict=True) if gone)
    return dataclasses.replace(obs, humans=kept), left_out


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
