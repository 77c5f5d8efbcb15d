"""Pedestrians moved by libpedsim's laws, as in the authors' simulator.

The authors' people (``oscardegroot/pedestrian_simulator``, ``SocialForcesPedestrian``) are
agents of their copy of libpedsim (``oscardegroot/pedsim_original``, ``src/ped_agent.cpp``).
Each agent ``i`` at ``p_i`` with velocity ``v_i``, maximal speed ``vmax_i`` and unit
direction ``e_i`` to its goal is moved, every step ``h``, by

    a_i = 1.0 vmax_i e_i                          desired force (not a relaxation)
        + 2.1 sum_j f_soc(i, j)                   others within 2 m, the robot included
        + 3.0 exp(-(d_i - r) / 0.8) n_i           the closest wall only
        + 1.0 f_look(i)                           side step for head-on neighbours
    v_i <- v_i + h a_i, clipped to |v_i| <= vmax_i
    p_i <- p_i + h v_i

with forces computed for everybody before anybody moves. ``f_soc`` is Moussaid & Helbing's
(2009) interaction: with ``u_ij`` the unit vector from ``i`` to ``j`` at distance ``d_ij``,
``t_ij = 2 (v_i - v_j) + u_ij`` (direction ``t``, length ``|t|``), ``B = 0.35 |t|`` and
``theta`` the angle from ``t`` to ``u_ij``::

    f_soc = -exp(-d_ij / B - (3 B theta)^2) t - sign(theta) exp(-d_ij / B - (2 B theta)^2) t_left

``d_i`` is the distance to the closest point of the closest wall segment, ``n_i`` the unit
vector from that point to the agent and ``r`` the agent's radius. ``f_look`` is ``0.5`` times
a normal of ``e_i``: to the right if more opposite walkers are just right of the line ahead
than just left of it, to the left in the other case (see :meth:`PedsimCrowd.lookahead`).
Agents start at rest; there is no noise and no collision handling between agents.

Every constant is a field of :class:`PedsimParams`, whose docstrings name the file and line
of the authors' source it comes from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot._validate import check_signs
from heyrobot.errors import ConfigError
from heyrobot.robots.sim._crowd import Crowd
from heyrobot.robots.sim._geometry import ComplexArray, WallSet, as_points

__all__ = ["PedsimCrowd", "PedsimParams"]


@dataclass(frozen=True, kw_only=True)
class PedsimParams:
    """libpedsim's pedestrian model with the authors' settings (a
    :class:`~heyrobot.robots.sim.CrowdModel`).

    File references are to ``oscardegroot/pedsim_original`` (``src/ped_agent.cpp``) and
    ``oscardegroot/pedestrian_simulator`` (the other files).
    """

    desired_factor: float = 1.0
    """Weight of the desired force ``vmax e`` (``factordesiredforce``, ped_agent.cpp:47; the
    force is ``desiredDirection.normalized() * vmax``, :271)."""
    social_factor: float = 2.1
    """Weight of the social force (``factorsocialforce``, ped_agent.cpp:45)."""
    obstacle_factor: float = 3.0
    """Weight of the wall force (``factorobstacleforce``, ped_agent.cpp:46)."""
    lookahead_factor: float = 1.0
    """Weight of the look-ahead force (``factorlookaheadforce``, ped_agent.cpp:48)."""
    obstacle_sigma: float = 0.8
    """Decay length of the wall force [m] (``obstacleForceSigma``, ped_agent.cpp:50, used at
    :400)."""
    agent_radius: float = 0.5
    """Radius subtracted from the wall distance [m]: ``setRadius(CONFIG.ped_radius_)``
    (social_forces_pedestrian.cpp:144) with ``obstacles/radius`` unset in the authors'
    launch files, i.e. its default 0.5 (configuration.cpp:31); libpedsim's own 0.4
    (ped_agent.cpp:52) is overwritten."""
    social_range: float = 2.0
    """Centre distance beyond which others exert no social force [m]
    (``diff.lengthSquared() > 4.0``, ped_agent.cpp:313)."""
    velocity_importance: float = 2.0
    """``lambdaImportance`` in ``t = lambda (v_i - v_j) + u_ij`` (ped_agent.cpp:287)."""
    gamma: float = 0.35
    """``B = gamma |t|`` (ped_agent.cpp:291, :332)."""
    n: float = 2.0
    """Angular decay of the sideways part (``n``, ped_agent.cpp:295, :340)."""
    n_prime: float = 3.0
    """Angular decay of the along-``t`` part (``n_prime``, ped_agent.cpp:299, :339)."""
    lookahead_strength: float = 0.5
    """Size of the look-ahead side step [m/s^2] (``0.5f * e``, ped_agent.cpp:453-459)."""
    lookahead_opposite: float = 2.5
    """Heading difference [rad] above which a neighbour walks the opposite way
    (ped_agent.cpp:440)."""
    lookahead_window: float = 0.3
    """Bearing window [rad] either side of straight ahead in which an opposite walker counts
    (ped_agent.cpp:442-445)."""
    relaxation_time: float = 0.5
    """Braking time of an agent without a destination [s] (``-v / relaxationTime``,
    ped_agent.cpp:54, :244); here: a person parked at the end of its route."""
    step: float = 0.05
    """Integration step [s]: the simulator's timer runs at the planner's control frequency,
    20 Hz (``/pedestrian_simulator/clock_frequency``, ros1_pedestrian_simulator.cpp:188-196,
    published by ``mpc_planner`` from ``control_frequency: 20``); the configuration file's 50
    Hz is overwritten before the simulator starts (:107-120). A simulator step ``dt`` is
    split into ``round(dt / step)`` equal steps."""
    arrival_radius: float = 2.0
    """A person within this distance of its goal is done and respawns [m]
    (social_forces_pedestrian.cpp:84-88)."""
    sees_robot_velocity: bool = False
    """Whether people see the robot's velocity. The robot is a libpedsim agent placed at its
    pose (pedsim_manager.cpp:88-112), whose velocity is read from the pose message's
    ``position.z`` (ros1_pedestrian_simulator.cpp:130-137); the authors' planner leaves it
    unset (``mpc_planner``, ros1_jackalsimulator.cpp:388-398), so people see a standing
    robot: felt within ``social_range``, never as a head-on walker."""

    def __post_init__(self) -> None:
        positive = {
            "obstacle_sigma": self.obstacle_sigma,
            "social_range": self.social_range,
            "gamma": self.gamma,
            "relaxation_time": self.relaxation_time,
            "step": self.step,
            "arrival_radius": self.arrival_radius,
        }
        non_negative = {
            "desired_factor": self.desired_factor,
            "social_factor": self.social_factor,
            "obstacle_factor": self.obstacle_factor,
            "lookahead_factor": self.lookahead_factor,
            "agent_radius": self.agent_radius,
            "velocity_importance": self.velocity_importance,
            "n": self.n,
            "n_prime": self.n_prime,
            "lookahead_strength": self.lookahead_strength,
            "lookahead_opposite": self.lookahead_opposite,
            "lookahead_window": self.lookahead_window,
        }
        check_signs("PedsimParams", positive=positive, non_negative=non_negative)
        if self.step > 1.0:
            raise ConfigError(f"PedsimParams.step must be at most 1 s, got {self.step!r}")

    def new_crowd(self) -> Crowd:
        """An empty crowd moved by these laws (see :class:`~heyrobot.robots.sim.CrowdModel`)."""
        return PedsimCrowd(self)


def _wrap_once(angle: FloatArray) -> FloatArray:
    """libpedsim's wrap: subtract 2 pi once above pi, add it once below -pi."""
    out: FloatArray = np.where(angle > math.pi, angle - 2.0 * math.pi, angle)
    out = np.where(out < -math.pi, out + 2.0 * math.pi, out)
    return out


class PedsimCrowd(Crowd):
    """A crowd moved by :class:`PedsimParams`; the robot is one more (unmoved) agent."""

    starts_at_rest = True

    def __init__(self, params: PedsimParams) -> None:
        super().__init__(params.arrival_radius)
        self.params = params

    # --- the forces, one function each (the tests check them one by one) ------------------
    def desired(self, z: ComplexArray, vz: ComplexArray) -> tuple[ComplexArray, ComplexArray]:
        """Desired directions ``e`` (unit, 0 without a destination) and forces ``vmax e``
        (``-v / relaxation_time`` for a parked person)."""
        to_goal = self.gz - z
        dist = np.abs(to_goal)
        e: ComplexArray = np.where(dist > 0.0, to_goal / np.where(dist > 0.0, dist, 1.0), 0.0)
        force: ComplexArray = self.params.desired_factor * self.speed * e
        if bool(self.parked.any()):
            e = np.where(self.parked, 0.0, e)
            force = np.where(self.parked, -vz / self.params.relaxation_time, force)
        return e, force

    def social(
        self, z: ComplexArray, vz: ComplexArray, others: ComplexArray, others_v: ComplexArray
    ) -> ComplexArray:
        """Moussaid-Helbing social force on each person from ``others`` (the people
        themselves first, then e.g. the robot), unweighted (``social_factor`` not applied)."""
        prm = self.params
        n = len(z)
        diff = others[None, :] - z[:, None]
        d = np.abs(diff)
        near = d * d <= prm.social_range * prm.social_range
        near[np.arange(n), np.arange(n)] = False  # nobody pushes itself
        u = np.where(d > 0.0, diff / np.where(d > 0.0, d, 1.0), diff)
        t = prm.velocity_importance * (vz[:, None] - others_v[None, :]) + u
        t_len = np.abs(t)
        near &= t_len > 0.0
        t_dir = t / np.where(t_len > 0.0, t_len, 1.0)
        theta = np.angle(u) - np.angle(t_dir)
        theta = np.where(theta > math.pi, theta - 2.0 * math.pi, theta)
        theta = np.where(theta <= -math.pi, theta + 2.0 * math.pi, theta)
        b = prm.gamma * t_len
        b_safe = np.where(near, b, 1.0)
        along = -np.exp(-d / b_safe - (prm.n_prime * b * theta) ** 2)
        side = -np.sign(theta) * np.exp(-d / b_safe - (prm.n * b * theta) ** 2)
        pair = along * t_dir + side * (1j * t_dir)  # left normal of (x, y) is (-y, x)
        force: ComplexArray = np.where(near, pair, 0.0).sum(axis=1)
        return force

    def obstacle(self, z: ComplexArray, walls: WallSet) -> ComplexArray:
        """Force of the closest wall on each person, unweighted (``obstacle_factor`` not
        applied); zero without walls."""
        if len(walls) == 0:
            return np.zeros(len(z), dtype=np.complex128)
        away, dist = walls.closest(z)
        k = np.argmin(dist, axis=1)
        rows = np.arange(len(z))
        vec = away[rows, k]
        d = dist[rows, k]
        unit = np.where(d > 0.0, vec / np.where(d > 0.0, d, 1.0), 0.0)
        force: ComplexArray = (
            np.exp(-(d - self.params.agent_radius) / self.params.obstacle_sigma) * unit
        )
        return force

    def lookahead(
        self, z: ComplexArray, e: ComplexArray, others: ComplexArray, others_v: ComplexArray
    ) -> ComplexArray:
        """The look-ahead side step of each person, unweighted (``lookahead_factor`` not
        applied).

        Angles are libpedsim's: ``atan2(-x, -y)`` of the desired direction, of the direction
        to the other and of the other's velocity. A neighbour counts when its heading differs
        from the person's by more than ``lookahead_opposite`` and its bearing lies within
        ``lookahead_window`` to one side of straight ahead; the side with more of them is
        stepped away from.
        """
        prm = self.params
        n = len(z)
        at2v = np.arctan2(-e.real, -e.imag)
        rel = others[None, :] - z[:, None]
        at2d = np.arctan2(-rel.real, -rel.imag)
        at2v2 = np.arctan2(-others_v.real, -others_v.imag)
        s = _wrap_once(at2d - at2v[:, None])
        vv = _wrap_once(at2v[:, None] - at2v2[None, :])
        opposite = np.abs(vv) > prm.lookahead_opposite
        opposite[np.arange(n), np.arange(n)] = False
        window = prm.lookahead_window
        count = (opposite & (s > 0.0) & (s < window)).sum(axis=1) - (
            opposite & (s < 0.0) & (s > -window)
        ).sum(axis=1)
        step = prm.lookahead_strength * e
        force: ComplexArray = np.where(count < 0, -1j * step, np.where(count > 0, 1j * step, 0.0))
        return force

    def accelerations(
        self,
        z: ComplexArray,
        vz: ComplexArray,
        walls: WallSet,
        robot: complex,
        robot_v: complex,
    ) -> ComplexArray:
        """Each person's total acceleration at positions ``z`` and velocities ``vz``, the
        robot standing at ``robot`` with velocity ``robot_v``."""
        prm = self.params
        others = np.append(z, robot)
        others_v = np.append(vz, robot_v)
        e, total = self.desired(z, vz)
        if prm.social_factor:
            total = total + prm.social_factor * self.social(z, vz, others, others_v)
        if prm.obstacle_factor:
            total = total + prm.obstacle_factor * self.obstacle(z, walls)
        if prm.lookahead_factor:
            total = total + prm.lookahead_factor * self.lookahead(z, e, others, others_v)
        return total

    def integrate(
        self, z: ComplexArray, vz: ComplexArray, acc: ComplexArray, h: float
    ) -> tuple[ComplexArray, ComplexArray]:
        """One explicit step of ``h``: velocity, clipped to each person's speed, then
        position (ped_agent.cpp:501-509)."""
        v = vz + h * acc
        speed = np.abs(v)
        vmax = self.speed
        v = np.where(speed > vmax, v / np.where(speed > 0.0, speed, 1.0) * vmax, v)
        return z + h * v, v

    # --- the simulator's step ------------------------------------------------------------
    def step(
        self,
        dt: float,
        walls: WallSet,
        robot_xy: FloatArray,
        robot_radius: float,
        rng: np.random.Generator,
        robot_next: complex | None = None,
    ) -> NDArray[np.intp]:
        """Advance every pedestrian by ``dt`` in ``round(dt / step)`` libpedsim steps; return
        the indices that reached their goal.

        The robot's position is interpolated between ``robot_xy`` (start of the step) and
        ``robot_next`` (end). A move that would cross a wall is undone (libpedsim has no such
        check; its wall force keeps people well away from walls).
        """
        del rng  # no noise (the authors' process_noise is [0, 0])
        self.robot_wall_dist = None
        n = len(self)
        if n == 0:
            return np.zeros(0, dtype=np.intp)
        prm = self.params
        start = complex(float(robot_xy[0]), float(robot_xy[1]))
        end = start if robot_next is None else complex(robot_next)
        robot_v = (end - start) / dt if prm.sees_robot_velocity else 0j
        self.robot_gap = float((np.abs(self.z - start) - self.radius).min() - robot_radius)
        substeps = max(1, round(dt / prm.step))
        h = dt / substeps
        z0 = self.z
        z, vz = self.z, self.vz
        for k in range(substeps):
            robot = start + (end - start) * (k / substeps)
            acc = self.accelerations(z, vz, walls, robot, robot_v)
            z, vz = self.integrate(z, vz, acc, h)
        if len(walls):
            crossed = walls.crossed(as_points(z0), as_points(z))
            if crossed.any():
                z = np.where(crossed, z0, z)
                vz = np.where(crossed, 0.0, vz)
        self.max_move = float(np.abs(z - z0).max())
        self.z = z
        self.vz = vz
        return self.arrivals()
