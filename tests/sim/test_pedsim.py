"""libpedsim's pedestrian model (``PedsimParams``): each force against values computed by hand
from its law, one integration step, the crowd model as a value handed to the simulator, and
the centre-line gathering it produces in the authors' corridor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.robots import Command
from heyrobot.robots.sim import (
    Crowd,
    CrowdModel,
    PedsimParams,
    Scene,
    SimConfig,
    SimRobot,
    SocialForceParams,
    WallSet,
)
from heyrobot.robots.sim._pedsim import PedsimCrowd
from heyrobot.scenarios import make

CORRIDOR = WallSet(np.array([[[0.0, -3.0], [40.0, -3.0]], [[0.0, 3.0], [40.0, 3.0]]]))
NO_WALLS = WallSet(np.zeros((0, 2, 2)))


def crowd(
    positions: list[complex],
    goals: list[complex],
    speeds: list[float],
    velocities: list[complex] | None = None,
    params: PedsimParams | None = None,
) -> PedsimCrowd:
    n = len(positions)
    c = PedsimCrowd(params or PedsimParams())
    c.z = np.array(positions, dtype=np.complex128)
    c.vz = np.array(velocities or [0j] * n, dtype=np.complex128)
    c.gz = np.array(goals, dtype=np.complex128)
    c.speed = np.array(speeds, dtype=float)
    c.radius = np.full(n, 0.3)
    c.stop = np.zeros(n, dtype=bool)
    c.parked = np.zeros(n, dtype=bool)
    c.ids = np.arange(n, dtype=np.int64)
    c.group = np.zeros(n, dtype=np.int64)
    return c


def social_by_hand(p: complex, v: complex, q: complex, w: complex) -> complex:
    """Moussaid-Helbing as written in libpedsim (ped_agent.cpp:283-346), one pair, scalars."""
    dx, dy = q.real - p.real, q.imag - p.imag
    d = math.hypot(dx, dy)
    if d * d > 4.0:
        return 0j
    ux, uy = dx / d, dy / d
    tx, ty = 2.0 * (v.real - w.real) + ux, 2.0 * (v.imag - w.imag) + uy
    tl = math.hypot(tx, ty)
    tx, ty = tx / tl, ty / tl
    theta = math.atan2(uy, ux) - math.atan2(ty, tx)
    if theta > math.pi:
        theta -= 2 * math.pi
    elif theta <= -math.pi:
        theta += 2 * math.pi
    sign = 0.0 if theta == 0 else math.copysign(1.0, theta)
    b = 0.35 * tl
    along = -math.exp(-d / b - (3.0 * b * theta) ** 2)
    side = -sign * math.exp(-d / b - (2.0 * b * theta) ** 2)
    return complex(along * tx + side * -ty, along * ty + side * tx)


def test_the_constants_are_libpedsims_and_the_authors() -> None:
    p = PedsimParams()
    assert (p.desired_factor, p.social_factor, p.obstacle_factor, p.lookahead_factor) == (
        1.0,
        2.1,
        3.0,
        1.0,
    )
    assert (p.obstacle_sigma, p.agent_radius, p.social_range) == (0.8, 0.5, 2.0)
    assert (p.velocity_importance, p.gamma, p.n, p.n_prime) == (2.0, 0.35, 2.0, 3.0)
    assert (p.lookahead_strength, p.lookahead_opposite, p.lookahead_window) == (0.5, 2.5, 0.3)
    assert (p.step, p.arrival_radius, p.sees_robot_velocity) == (0.05, 2.0, False)
    with pytest.raises(ConfigError, match="step"):
        PedsimParams(step=0.0)
    with pytest.raises(ConfigError, match="social_factor"):
        PedsimParams(social_factor=-1.0)


def test_desired_force_is_vmax_times_the_goal_direction() -> None:
    c = crowd([0j, 1 + 1j], [3 + 4j, 1 + 1j], [1.3, 0.9], velocities=[0.5j, 0.4 + 0j])
    e, force = c.desired(c.z, c.vz)
    assert e[0] == pytest.approx(0.6 + 0.8j) and force[0] == pytest.approx(1.3 * (0.6 + 0.8j))
    assert e[1] == 0 and force[1] == 0  # at its goal: no direction, no force
    c.parked[1] = True  # no destination: brake with -v / 0.5 (ped_agent.cpp:240-246)
    _, force = c.desired(c.z, c.vz)
    assert force[1] == pytest.approx(-0.8 + 0j)


def test_social_force_against_the_law_by_hand() -> None:
    # Head-on, straight: t = 2 (v_i - v_j) + u = (3, 0), B = 1.05, theta = 0.
    c = crowd([0j, 1 + 0j], [10 + 0j, -10 + 0j], [1.2, 1.2], velocities=[1 + 0j, 0j])
    force = c.social(c.z, c.vz, c.z, c.vz)
    assert force[0] == pytest.approx(complex(-math.exp(-1.0 / 1.05), 0.0))
    # An offset, crossing pair: the sideways part appears; both match the scalar law.
    p, v, q, w = 0j, 1.2 + 0.1j, 1.5 + 0.3j, -1.0 + 0.2j
    c = crowd([p, q], [20 + 0j, -20 + 0j], [1.2, 1.1], velocities=[v, w])
    force = c.social(c.z, c.vz, c.z, c.vz)
    assert force[0] == pytest.approx(social_by_hand(p, v, q, w), abs=1e-12)
    assert force[1] == pytest.approx(social_by_hand(q, w, p, v), abs=1e-12)
    assert force[0].imag != 0.0
    # Beyond 2 m (centre to centre) nobody pushes.
    far = crowd([0j, 2.01 + 0j], [9 + 0j, -9 + 0j], [1.2, 1.2], velocities=[1 + 0j, -1 + 0j])
    assert np.all(far.social(far.z, far.vz, far.z, far.vz) == 0)


def test_the_robot_is_felt_as_one_more_agent_within_2_m() -> None:
    c = crowd([0j], [-10 + 0j], [1.2], velocities=[-1.2 + 0j])
    robot = -1.5 + 0.2j
    force = c.social(c.z, c.vz, np.append(c.z, robot), np.append(c.vz, 0j))
    assert force[0] == pytest.approx(social_by_hand(0j, -1.2 + 0j, robot, 0j), abs=1e-12)
    assert force[0].real > 0.0  # pushed back, away from the robot ahead


def test_wall_force_comes_from_the_closest_wall_only() -> None:
    c = crowd([5 - 2j, 20 + 0.5j, 42 + 2j], [30 + 0j, 0j, 50 + 0j], [1.2, 1.2, 1.2])
    force = c.obstacle(c.z, CORRIDOR)
    # 1 m from y = -3: 3 exp(-(1 - 0.5) / 0.8) before the factor 3; the far wall is ignored.
    assert force[0] == pytest.approx(complex(0.0, math.exp(-0.5 / 0.8)))
    # 0.5 m off the centre line: pushed back towards it by the nearer wall alone.
    assert force[1] == pytest.approx(complex(0.0, -math.exp(-(2.5 - 0.5) / 0.8)))
    # Past the wall's end: from the end point (40, 3).
    d = abs(42 + 2j - (40 + 3j))
    assert force[2] == pytest.approx(math.exp(-(d - 0.5) / 0.8) * (2 - 1j) / d)
    assert np.all(c.obstacle(c.z, NO_WALLS) == 0)


def test_lookahead_steps_away_from_a_head_on_walker() -> None:
    # j walks the other way just left of i's line ahead: i steps right, 0.5 (e.y, -e.x);
    # i is just left of j's line ahead too: j steps to its right (+y). Both keep right.
    c = crowd([0j, 5 + 0.5j], [10 + 0j, -10 + 0.5j], [1.2, 1.2], velocities=[1 + 0j, -1 + 0j])
    e, _ = c.desired(c.z, c.vz)
    look = c.lookahead(c.z, e, c.z, c.vz)
    assert look[0] == pytest.approx(-0.5j) and look[1] == pytest.approx(0.5j)
    # Walking the same way, or standing (the robot as the authors' planner reports it): none.
    same = crowd([0j, 5 + 0.5j], [10 + 0j, 10 + 0.5j], [1.2, 1.2], velocities=[1 + 0j, 1 + 0j])
    e, _ = same.desired(same.z, same.vz)
    assert np.all(same.lookahead(same.z, e, same.z, same.vz) == 0)
    alone = crowd([0j], [-10 + 0j], [1.2], velocities=[-1.2 + 0j])
    e, _ = alone.desired(alone.z, alone.vz)
    robot = np.array([0j, -4 - 0.2j])
    assert alone.lookahead(alone.z, e, robot, np.zeros(2, dtype=np.complex128))[0] == 0
    # A robot seen moving towards the person counts as a head-on walker.
    moving = np.array([-1.2 + 0j, 2.5 + 0j])
    assert alone.lookahead(alone.z, e, robot, moving)[0] == pytest.approx(-0.5j * e[0])


def test_one_integration_step_clips_the_speed_then_moves() -> None:
    c = crowd([1 + 1j], [9 + 1j], [1.1], velocities=[1.0 + 0.1j])
    z, v = c.integrate(c.z, c.vz, np.array([2.0 - 1.0j]), 0.05)
    raw = complex(1.1, 0.05)  # v + h a
    assert v[0] == pytest.approx(raw / abs(raw) * 1.1) and abs(v[0]) == pytest.approx(1.1)
    assert z[0] == pytest.approx(1 + 1j + 0.05 * v[0])


def test_a_step_from_rest_adds_every_force_once() -> None:
    """One 0.05 s step of one person in the corridor, the robot standing 1.5 m away."""
    params = PedsimParams()
    c = crowd([10 - 1j], [45 - 1j], [1.2], params=params)
    robot = np.array([8.5, -1.2])
    c.step(0.05, CORRIDOR, robot, 0.325, np.random.default_rng(0))
    wall = 3.0 * math.exp(-(2.0 - 0.5) / 0.8) * 1j  # the wall at y = -3, 2 m away
    social = 2.1 * social_by_hand(10 - 1j, 0j, 8.5 - 1.2j, 0j)
    v = 0.05 * (1.2 + wall + social)  # from rest; far below vmax, no clipping
    assert c.vz[0] == pytest.approx(v, abs=1e-12)
    assert c.z[0] == pytest.approx(10 - 1j + 0.05 * v, abs=1e-12)
    assert c.max_move == pytest.approx(abs(0.05 * v))
    assert c.robot_gap == pytest.approx(abs(10 - 1j - (8.5 - 1.2j)) - 0.3 - 0.325)


def test_a_simulator_step_is_two_libpedsim_steps() -> None:
    one = crowd([10 - 1j, 14 + 0.4j], [45 - 1j, -20 + 0.4j], [1.2, 1.3])
    two = crowd([10 - 1j, 14 + 0.4j], [45 - 1j, -20 + 0.4j], [1.2, 1.3])
    robot = np.array([2.0, 0.0])
    rng = np.random.default_rng(0)
    one.step(0.1, CORRIDOR, robot, 0.325, rng, robot_next=2 + 0j)
    two.step(0.05, CORRIDOR, robot, 0.325, rng)
    two.step(0.05, CORRIDOR, robot, 0.325, rng)
    assert one.z == pytest.approx(two.z, abs=1e-12) and one.vz == pytest.approx(two.vz, abs=1e-12)


def test_people_appear_at_rest_and_respawn_within_2_m_of_the_goal() -> None:
    c = crowd([0j], [10 + 0j], [1.2])
    from heyrobot.robots.sim import Leg

    c.set_leg(0, Leg(start=(1.0, 0.0), goal=(10.0, 0.0), speed=1.2))
    assert c.vz[0] == 0 and c.speed[0] == 1.2
    c.z[0] = 8.1 + 0j
    assert c.arrivals().tolist() == [0]


class Frozen:
    """A crowd model of people who never move (a model is any value with ``new_crowd``)."""

    def new_crowd(self) -> Crowd:
        return _FrozenCrowd(arrival_radius=0.5)


class _FrozenCrowd(Crowd):
    starts_at_rest = True

    def step(self, dt, walls, robot_xy, robot_radius, rng, robot_next=None):
        self.robot_gap = float((np.abs(self.z - complex(*robot_xy)) - self.radius).min())
        self.max_move = 0.0
        return self.arrivals()


def test_the_crowd_model_is_a_value_handed_to_the_simulator() -> None:
    assert isinstance(PedsimParams(), CrowdModel) and isinstance(SocialForceParams(), CrowdModel)
    assert isinstance(Frozen(), CrowdModel)
    robot = make("paper_corridor", seed=0, social_force=Frozen())
    start = robot.reset().humans
    for _ in range(5):
        obs = robot.step(Command(a=1.0, omega=0.0))
    assert [(h.x, h.y) for h in obs.humans] == [(h.x, h.y) for h in start]
    with pytest.raises(ConfigError, match="CrowdModel"):
        SimConfig(social_force=object())  # type: ignore[arg-type]
    # The default scenarios keep their social forces; the paper's use libpedsim's laws.
    assert isinstance(make("corridor").config.social_force, SocialForceParams)
    assert isinstance(make("paper_follow").config.social_force, PedsimParams)
    assert isinstance(SimRobot(Scene()).config.social_force, SocialForceParams)


def centre_share(model: CrowdModel | None, seeds: range) -> float:
    """Share of people's samples (inside the walls, x in 0..40) within 0.25 m of y = 0."""
    ys: list[float] = []
    for seed in seeds:
        options = {} if model is None else {"social_force": model}
        robot = make("paper_corridor", seed=seed, **options)
        robot.reset()
        for _ in range(200):  # 20 s, the robot standing at the start
            robot.step(Command(a=0.0, omega=0.0))
            pos = np.array([(h.x, h.y) for h in robot.humans])
            inside = (pos[:, 0] > 0.0) & (pos[:, 0] < 40.0)
            ys.extend(np.abs(pos[inside, 1]).tolist())
    return float(np.mean(np.array(ys) < 0.25))


def test_libpedsim_people_gather_on_the_centre_line() -> None:
    """The closest wall's long-ranged push pulls both lanes onto y = 0, the robot's path
    (10 seeds over 20 s: 41% of the samples within 0.25 m of it, against 12% with the
    library's social forces); here 4 seeds (40% against 12%)."""
    pedsim = centre_share(None, range(4))
    helbing = centre_share(SocialForceParams(arrival_radius=2.0), range(4))
    assert pedsim > 0.35 and helbing < 0.2 and pedsim > 2.5 * helbing
