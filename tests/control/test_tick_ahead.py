"""What the tick computes ahead or on plain floats gives the very numbers it replaces: a
corridor polygon per seed is independent of the others (so stages 1..N can be worked out
between ticks), one seed's polygon on floats equals numpy's bit for bit, a prepared tick
plans as an unprepared one, and the observation checks on floats equal numpy's."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import heyrobot.mpc as mpc_package
from heyrobot.control import TickPlanner, _faults, observation_faults
from heyrobot.costs import Behavior, CostLimits
from heyrobot.mpc import MPCConfig, MPCContext, MPCSolver, safe_flight_corridor
from heyrobot.perception import ConstantVelocityPredictor
from heyrobot.robots import HumanState, Observation, RobotState
from heyrobot.task import Task


def _case(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Random walls and points, with ties (grid values), a seed on a wall now and then."""
    m = int(rng.integers(0, 30))
    a = rng.uniform(-6, 6, (m, 2))
    b = a + rng.normal(0, 2, (m, 2))
    points = rng.random(m) < 0.2
    b[points] = a[points]
    segments = np.stack([a, b], axis=1)
    if m and rng.random() < 0.3:
        segments = np.round(segments * 2) / 2
    seed = rng.uniform(-3, 3, 2)
    if m and rng.random() < 0.1:
        seed = segments[0, 0] + 0.5 * (segments[0, 1] - segments[0, 0])
    elif rng.random() < 0.3:
        seed = np.round(seed * 2) / 2
    return segments, seed, int(rng.integers(4, 12)), float(rng.choice([0.0, 0.1, 0.45]))


def test_one_seed_on_floats_is_numpys_polygon_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    for _ in range(600):
        segments, seed, rows, clearance = _case(rng)
        one = safe_flight_corridor(
            seed[None], segments=segments, n_halfspaces=rows, clearance=clearance
        )
        other = seed + rng.normal(0, 1, 2)
        both = safe_flight_corridor(  # two seeds: numpy's arrays
            np.stack([seed, other]), segments=segments, n_halfspaces=rows, clearance=clearance
        )
        np.testing.assert_array_equal(one[0], both[0])
        assert np.array_equal(np.signbit(one[0]), np.signbit(both[0]))


def test_polygons_computed_apart_equal_polygons_computed_together() -> None:
    rng = np.random.default_rng(8)
    for _ in range(100):
        segments, seed, rows, clearance = _case(rng)
        seeds = seed + np.cumsum(rng.normal(0, 0.1, (21, 2)), axis=0)
        together = safe_flight_corridor(
            seeds, segments=segments, n_halfspaces=rows, clearance=clearance
        )
        apart = np.concatenate(
            [
                safe_flight_corridor(
                    part, segments=segments, n_halfspaces=rows, clearance=clearance
                )
                for part in (seeds[:1], seeds[1:8], seeds[8:])
            ]
        )
        np.testing.assert_array_equal(together, apart)


WALLS = np.array(
    [[[-5.0, -1.5], [30.0, -1.5]], [[-5.0, 1.5], [30.0, 1.5]], [[8.0, 1.5], [9.0, 0.8]]]
)


def _observations(n: int, walls: list[np.ndarray]) -> list[Observation]:
    out = []
    for k in range(n):
        t = 0.1 * k
        out.append(
            Observation(
                time=t,
                robot=RobotState(x=0.08 * k, y=0.01 * k, theta=0.0, v=0.6),
                humans=(HumanState(id=1, x=5.0 - 0.4 * t, y=0.5, vx=-0.4, vy=0.0),),
                obstacles=walls[k % len(walls)],
            )
        )
    return out


def test_a_prepared_tick_plans_as_an_unprepared_one(monkeypatch: pytest.MonkeyPatch) -> None:
    seeds_per_call: list[int] = []
    original = mpc_package.safe_flight_corridor

    def counting(seeds: np.ndarray, **kwargs: Any) -> np.ndarray:
        seeds_per_call.append(len(seeds))
        return original(seeds, **kwargs)

    monkeypatch.setattr(mpc_package, "safe_flight_corridor", counting)
    cfg = MPCConfig()
    limits = CostLimits.from_unicycle(cfg.limits, clearance=cfg.robot_radius + cfg.human_radius)
    behavior = Behavior.default("path", limits=limits)
    task = Task(path=np.array([[0.0, 0.0], [25.0, 0.0]]), goal=(25.0, 0.0))
    # The walls change every third tick (a robot re-querying its map): a prepared corridor
    # around other walls must not be used.
    walls = [WALLS, WALLS, WALLS[:2]]
    plans = []
    in_tick: list[int] = []  # polygon computations inside each prepared tick
    for prepare in (True, False):
        ticks = TickPlanner(cfg, ConstantVelocityPredictor(), 0.1)
        solver = MPCSolver(cfg, behavior.spec, cost_limits=limits)
        try:
            contexts: list[MPCContext | None] = []
            states: list[np.ndarray] = []
            for obs in _observations(9, walls):
                before = len(seeds_per_call)
                planned = ticks.plan(obs, behavior, solver, task=task)
                if prepare:
                    in_tick.append(len(seeds_per_call) - before)
                contexts.append(planned.context)
                states.append(planned.plan.states)
                if prepare:
                    ticks.prepare(obs.obstacles)
            plans.append((contexts, states))
        finally:
            solver.close()
    for a, b in zip(plans[0][0], plans[1][0], strict=True):
        assert a is not None and b is not None
        np.testing.assert_array_equal(a.halfspaces, b.halfspaces)
    for sa, sb in zip(plans[0][1], plans[1][1], strict=True):
        np.testing.assert_array_equal(sa, sb)
    # Prepared: the 20 stages ahead between ticks; a tick whose walls stayed computes no
    # polygon (stage 0 repeats stage 1), one whose walls changed computes its own.
    assert 20 in seeds_per_call
    stayed = [k for k in range(1, 9) if walls[k % 3] is walls[(k - 1) % 3]]
    assert stayed and all(in_tick[k] == 0 for k in stayed)
    assert all(in_tick[k] == 1 for k in range(1, 9) if k not in stayed)


def test_observation_checks_on_floats_equal_numpys(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(9)
    odd = [0.0, -0.0, 1.0, 25.0, 1e7, -1e7, math.nan, math.inf, 999.7, 1000.4, 11.0, -0.2]

    def value(scale: float) -> float:
        return float(rng.choice(odd)) if rng.random() < 0.2 else float(rng.normal(0, scale))

    observations = []
    for _ in range(3000):
        state = RobotState(x=value(3), y=value(3), theta=value(1), v=value(1), omega=value(1))
        humans = tuple(
            HumanState(id=i, x=value(1500), y=value(3), vx=value(5), vy=value(5), radius=value(1))
            for i in range(int(rng.integers(0, 8)))
        )
        observations.append(Observation(time=0.0, robot=state, humans=humans))
    fast = [observation_faults(obs) for obs in observations]
    monkeypatch.setattr(_faults, "_float_faults", lambda obs: None)
    assert fast == [observation_faults(obs) for obs in observations]
    assert sum(bool(f) for f in fast) > 500  # many faulty ones among them
