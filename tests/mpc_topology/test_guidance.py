"""Homotopy classes and guidance trajectories (numpy only)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heyrobot.mpc._guidance import (
    class_label,
    guidance_candidates,
    guidance_states,
    passing_sides,
    winding_angles,
)
from heyrobot.mpc._path import Polyline

N = 40
DT = 0.1
PATH = Polyline.from_points(np.array([[0.0, 0.0], [40.0, 0.0]]))


def _moving(start: list[tuple[float, float]], velocity: tuple[float, float]) -> np.ndarray:
    t = DT * np.arange(N + 1)
    out: np.ndarray = (
        np.asarray(start, dtype=float)[None] + np.asarray(velocity)[None, None] * (t[:, None, None])
    )
    return out


def test_winding_angle_of_a_straight_pass_is_known() -> None:
    x = np.linspace(-10.0, 10.0, 201)
    human = np.zeros((201, 1, 2))
    above = np.column_stack([x, np.full_like(x, 1.0)])
    below = np.column_stack([x, np.full_like(x, -1.0)])
    expected = 2.0 * math.atan(10.0)  # from angle pi - atan(1/10) to atan(1/10)
    assert winding_angles(above, human)[0] == pytest.approx(-expected, abs=1e-9)
    assert winding_angles(below, human)[0] == pytest.approx(expected, abs=1e-9)
    # Passing above (to the left of the person, seen along +x) is "left", +1.
    assert passing_sides(above, human).tolist() == [1]
    assert passing_sides(below, human).tolist() == [-1]
    # Stopping short of the person decides nothing.
    short = above[:60]
    assert passing_sides(short, human[:60]).tolist() == [0]


def test_winding_counts_relative_motion_in_space_time() -> None:
    # The robot stands still at y = 1 while the person walks past below it (towards -x):
    # relative to the person the robot moves along +x above it, i.e. passes on the left.
    t = np.linspace(0.0, 10.0, 201)
    robot = np.tile([0.0, 1.0], (201, 1))
    human = np.column_stack([5.0 - t, np.zeros_like(t)])[:, None, :]
    assert passing_sides(robot, human).tolist() == [1]


def test_each_class_guidance_is_in_its_class() -> None:
    # Two people walking head-on, 2 m apart laterally, passed at about the same time: around
    # both on either side, or between them; below the first and above the second is not.
    humans = _moving([(5.0, -1.0), (5.5, 1.0)], (-1.0, 0.0))
    x0 = np.array([0.0, 0.0, 0.0, 1.5])
    clear = np.full(2, 0.85)
    cands = guidance_candidates(
        x0, PATH, 0.0, humans, clear, dt=DT, v_nominal=1.5, a_max=1.0, lateral_rate=0.8
    )
    assert {c.label for c in cands} == {"0L.1R", "0L.1L", "0R.1R"}
    for c in cands:
        idx = list(c.humans)
        sides = passing_sides(c.positions, humans[:, idx])
        assert tuple(sides.tolist()) == c.sides, c.label
        # The guidance keeps its clearance from every person it was built for.
        gap = np.hypot(*(c.positions[:, None, :] - humans[:, idx]).transpose(2, 0, 1))
        assert gap[1:].min() >= 0.85 - 1e-6
        assert np.allclose(c.positions[0], x0[:2])
    # Smallest detour first: going between the two (left of 0, right of 1) is cheapest.
    assert cands[0].side_of(0) == 1 and cands[0].side_of(1) == -1


def test_a_squeeze_between_people_abreast_is_no_class() -> None:
    ys = [-0.9, -0.3, 0.3, 0.9]
    humans = _moving([(6.0, y) for y in ys], (-1.0, 0.0))
    x0 = np.array([0.0, 0.0, 0.0, 1.5])
    cands = guidance_candidates(
        x0, PATH, 0.0, humans, np.full(4, 0.85), dt=DT, v_nominal=1.5, a_max=1.0
    )
    # Only around the whole group: everybody on the same side.
    assert sorted(tuple(set(c.sides)) for c in cands) == [(-1,), (1,)]
    for c in cands:
        sides = passing_sides(c.positions, humans[:, list(c.humans)])
        assert tuple(sides.tolist()) == c.sides


def test_walls_remove_the_class_through_them() -> None:
    humans = _moving([(5.0, 1.0)], (-1.0, 0.0))
    x0 = np.array([0.0, 0.0, 0.0, 1.5])
    # Corridor rows a . p <= b: y <= 1.6 and -y <= 3 (wall above is close).
    hs = np.zeros((N + 1, 2, 3))
    hs[:, 0] = (0.0, 1.0, 1.6)
    hs[:, 1] = (0.0, -1.0, 3.0)
    cands = guidance_candidates(
        x0,
        PATH,
        0.0,
        humans,
        np.full(1, 0.85),
        dt=DT,
        v_nominal=1.5,
        a_max=1.0,
        halfspaces=hs,
        wall_clearance=0.35,
    )
    assert [c.sides for c in cands] == [(-1,)]
    assert cands[0].positions[:, 1].max() <= 1.6 - 0.35 + 1e-9


def test_nobody_in_the_way_gives_the_empty_class() -> None:
    humans = _moving([(5.0, 6.0)], (-1.0, 0.0))
    x0 = np.array([0.0, 0.0, 0.0, 1.0])
    cands = guidance_candidates(
        x0, PATH, 0.0, humans, np.full(1, 0.85), dt=DT, v_nominal=1.5, a_max=1.0
    )
    assert len(cands) == 1 and cands[0].humans == () and cands[0].label == "-"
    assert np.allclose(cands[0].positions[:, 1], 0.0)
    assert class_label((0, 3), (1, -1)) == "0L.3R"


def test_guidance_states_are_a_consistent_warm_start() -> None:
    humans = _moving([(5.0, 0.0)], (-1.0, 0.0))
    x0 = np.array([0.0, 0.0, 0.0, 1.0])
    c = guidance_candidates(
        x0, PATH, 0.0, humans, np.full(1, 0.85), dt=DT, v_nominal=1.5, a_max=1.0
    )[0]
    z = guidance_states(c, x0, dt=DT, a_bounds=(-3.0, 2.0), omega_max=1.5, v_bounds=(0.0, 3.0))
    assert z.shape == (N + 1, 7)
    assert np.allclose(z[0, :4], x0)
    assert np.allclose(z[:, :2], c.positions)
    assert np.all(np.abs(z[:, 6]) <= 1.5) and np.all(z[:, 5] <= 2.0)
    # Progress integrates the speed (s' = v).
    assert np.allclose(np.diff(z[:, 4]), z[:-1, 3] * DT)


@settings(max_examples=60, deadline=None)
@given(
    people=st.lists(
        st.tuples(
            st.floats(3.0, 9.0),  # x at t = 0
            st.floats(-2.0, 2.0),  # lateral offset
            st.floats(-1.6, 0.5),  # velocity along x (mostly head-on)
        ),
        min_size=1,
        max_size=4,
    ),
    y0=st.floats(-0.5, 0.5),
    v0=st.floats(0.0, 2.5),
)
def test_every_guidance_keeps_clear_and_in_its_class(
    people: list[tuple[float, float, float]], y0: float, v0: float
) -> None:
    t = DT * np.arange(N + 1)
    start = np.array([(x, y) for x, y, _ in people])
    vel = np.array([(vx, 0.0) for _, _, vx in people])
    humans = start[None] + vel[None] * t[:, None, None]
    x0 = np.array([0.0, y0, 0.0, v0])
    clear = np.full(len(people), 0.75)
    cands = guidance_candidates(x0, PATH, 0.0, humans, clear, dt=DT, v_nominal=2.0, a_max=1.0)
    labels = [c.label for c in cands]
    assert len(labels) == len(set(labels))
    for c in cands:
        assert np.allclose(c.positions[0], x0[:2])
        if not c.humans:
            continue
        idx = list(c.humans)
        d = c.positions[1:, None, :] - humans[1:, idx]
        assert np.hypot(d[..., 0], d[..., 1]).min() >= 0.75 - 1e-6, c.label
        decided = passing_sides(c.positions, humans[:, idx])
        for got, want in zip(decided.tolist(), c.sides, strict=True):
            assert got in (0, want), c.label
