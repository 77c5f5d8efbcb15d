"""Pedestrians driven by the social force model (Helbing & Molnar, 1995).

Each pedestrian ``i`` at position ``p_i`` with velocity ``v_i`` wants to walk at its desired
speed ``v0_i`` towards its current goal along the unit vector ``e_i``. Its acceleration is

    dv_i/dt = (v0_i e_i - v_i) / tau                                  goal attraction
            + sum_j A exp(-s_ij / B) w(phi_ij) n_ij                   other pedestrians
            + A_r exp(-s_ir / B_r) w(phi_ir) n_ir                     the robot
            + sum_walls A_w exp(-s_iw / B_w) n_iw                     walls (closest point)
            + xi                                                      small fluctuation

where ``s`` are surface-to-surface distances (centre distance minus the radii), ``n`` unit
vectors pointing away from the other body, and ``w(phi) = lambda + (1 - lambda)(1 + cos phi)/2``
weighs what is in front of a pedestrian more than what is behind. Speeds are capped at
``max_speed_factor * v0``. After each step a hard safety net separates overlapping people,
pushes people out of walls and undoes any move that would cross a wall.

Where pedestrians go is decided by *flows* (:class:`PedestrianFlow`): a flow gives every
pedestrian its first leg and, on arrival, the next one, possibly re-entering it elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from heyrobot.errors import ConfigError
from heyrobot.robots.sim._geometry import ComplexArray, WallSet, as_complex, as_points

__all__ = ["Leg", "PedestrianFlow", "SocialForceParams"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class SocialForceParams:
    """Parameters of the social force model; the defaults follow Helbing & Molnar (1995)."""

    tau: float = 0.5
    """Relaxation time [s] with which a pedestrian adapts to its desired velocity."""
    pedestrian_strength: float = 7.0
    """Repulsion ``A`` between pedestrians at contact [m/s^2] (``V0 / sigma = 2.1 / 0.3``)."""
    pedestrian_range: float = 0.3
    """Decay length ``B`` of the repulsion between pedestrians [m]."""
    robot_strength: float = 10.0
    """Repulsion ``A_r`` of the robot at contact [m/s^2]."""
    robot_range: float = 0.5
    """Decay length ``B_r`` of the robot's repulsion [m]."""
    wall_strength: float = 50.0
    """Repulsion ``A_w`` of a wall at contact [m/s^2] (``U0 / R = 10 / 0.2``)."""
    wall_range: float = 0.2
    """Decay length ``B_w`` of the wall repulsion [m]."""
    anisotropy: float = 0.5
    """Weight ``lambda`` in [0, 1] of what is behind a pedestrian (1: isotropic)."""
    max_speed_factor: float = 1.3
    """Speed cap as a multiple of the desired speed."""
    max_acceleration: float = 10.0
    """Cap on the magnitude of the total social force [m/s^2]."""
    fluctuation_std: float = 0.1
    """Standard deviation of a random acceleration added each step [m/s^2]."""
    arrival_radius: float = 0.5
    """Distance to the goal [m] at which a pedestrian has arrived."""

    def __post_init__(self) -> None:
        positive = {
            "tau": self.tau,
            "pedestrian_range": self.pedestrian_range,
            "robot_range": self.robot_range,
            "wall_range": self.wall_range,
            "max_speed_factor": self.max_speed_factor,
            "max_acceleration": self.max_acceleration,
            "arrival_radius": self.arrival_radius,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"SocialForceParams.{name} must be positive, got {value!r}")
        non_negative = {
            "pedestrian_strength": self.pedestrian_strength,
            "robot_strength": self.robot_strength,
            "wall_strength": self.wall_strength,
            "fluctuation_std": self.fluctuation_std,
        }
        for name, value in non_negative.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"SocialForceParams.{name} must be >= 0, got {value!r}")
        if not 0.0 <= self.anisotropy <= 1.0:
            raise ConfigError(
                f"SocialForceParams.anisotropy must be in [0, 1], got {self.anisotropy}"
            )


@dataclass(frozen=True, kw_only=True)
class Leg:
    """Where a pedestrian walks next."""

    goal: tuple[float, float]
    """Point to walk to [m]."""
    speed: float
    """Desired walking speed [m/s]."""
    start: tuple[float, float] | None = None
    """Where the pedestrian (re-)enters the world; ``None`` continues from where it is."""
    stop: bool = False
    """Stay at the goal once reached instead of asking the flow for a next leg."""


@runtime_checkable
class PedestrianFlow(Protocol):
    """Decides where the pedestrians of a group start and where they walk.

    Flows are stateless; all randomness comes from the generator passed in, so a seeded
    simulation is deterministic.
    """

    def initial(self, rng: np.random.Generator) -> Leg:
        """The first leg of a new pedestrian; ``start`` must be set."""
        ...

    def arrival(
        self, rng: np.random.Generator, position: tuple[float, float], goal: tuple[float, float]
    ) -> Leg:
        """The next leg of a pedestrian that reached ``goal`` standing at ``position``."""
        ...


class Crowd:
    """The state of all pedestrians and one social-force step over them, vectorised."""

    def __init__(self, params: SocialForceParams) -> None:
        self.params = params
        self.pos: FloatArray = np.zeros((0, 2))
        self.vel: FloatArray = np.zeros((0, 2))
        self.goal: FloatArray = np.zeros((0, 2))
        self.speed: FloatArray = np.zeros(0)
        self.radius: FloatArray = np.zeros(0)
        self.stop: NDArray[np.bool_] = np.zeros(0, dtype=bool)
        self.parked: NDArray[np.bool_] = np.zeros(0, dtype=bool)
        self.ids: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self.group: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self._wall_cache: tuple[ComplexArray, FloatArray] | None = None

    def __len__(self) -> int:
        return int(self.pos.shape[0])

    def set_leg(self, i: int, leg: Leg) -> None:
        """Give pedestrian ``i`` a new goal (and position, if the leg re-enters it)."""
        if leg.start is not None:
            self.pos[i] = leg.start
            direction = np.subtract(leg.goal, leg.start)
            norm = float(np.hypot(direction[0], direction[1]))
            self.vel[i] = direction / norm * leg.speed if norm > 1e-9 else 0.0
            self._wall_cache = None
        self.goal[i] = leg.goal
        self.speed[i] = leg.speed
        self.stop[i] = leg.stop
        self.parked[i] = False

    def invalidate(self) -> None:
        """Forget cached wall distances (call after moving pedestrians by hand)."""
        self._wall_cache = None

    def step(
        self,
        dt: float,
        walls: WallSet,
        robot_xy: FloatArray,
        robot_radius: float,
        rng: np.random.Generator,
    ) -> NDArray[np.intp]:
        """Advance every pedestrian by ``dt``; return the indices that reached their goal.

        Positions and vectors are handled as complex numbers ``x + iy``, which halves the
        number of array operations (the step is dominated by per-call overhead).
        """
        n = len(self)
        if n == 0:
            return np.zeros(0, dtype=np.intp)
        prm = self.params
        r = self.radius
        z = as_complex(self.pos)
        vz = as_complex(self.vel).copy()
        c1 = 0.5 * (1.0 - prm.anisotropy)  # w(phi) = c0 + c1 cos(phi)
        c0 = prm.anisotropy + c1

        to_goal = as_complex(self.goal) - z
        dist_goal = np.abs(to_goal)
        ez = to_goal / np.maximum(dist_goal, 1e-9)
        ez_conj = ez.conj()
        speed = self.speed
        if self.stop.any():
            speed = np.where(self.stop, np.minimum(speed, dist_goal), speed)
        fz = (speed * ez - vz) * (1.0 / prm.tau)

        if n > 1:
            dz = z[:, None] - z  # dz[i, j] = p_i - p_j
            d = np.abs(dz)
            np.fill_diagonal(d, np.inf)
            inv_d = 1.0 / d
            rsum = r[:, None] + r
            mag = np.exp((rsum - d) * (1.0 / prm.pedestrian_range))
            # cos(phi_ij) = e_i . (p_j - p_i) / d_ij = -Re(dz_ij conj(e_i)) / d_ij
            proj = (dz * ez_conj[:, None]).real
            mag *= (c0 - c1 * proj * inv_d) * (prm.pedestrian_strength * inv_d)
            fz += (mag * dz).sum(axis=1)

        if prm.robot_strength > 0.0:
            rz = z - complex(float(robot_xy[0]), float(robot_xy[1]))
            rd = np.maximum(np.abs(rz), 1e-9)
            cos_r = -(rz * ez_conj).real / rd
            rmag = prm.robot_strength * np.exp((r + robot_radius - rd) * (1.0 / prm.robot_range))
            fz += rmag * (c0 + c1 * cos_r) / rd * rz

        nwalls = len(walls)
        if nwalls:
            cz, wd = self._wall_cache if self._wall_cache is not None else walls.closest(z)
            wd = np.maximum(wd, 1e-9)
            wmag = np.exp((r[:, None] - wd) * (1.0 / prm.wall_range)) / wd
            fz += (wmag * cz).sum(axis=1) * prm.wall_strength
            wall_min = wd.min(axis=1)

        if prm.fluctuation_std > 0.0:
            fz += as_complex(rng.normal(0.0, prm.fluctuation_std, size=(n, 2)))

        fabs = np.abs(fz)
        amax = prm.max_acceleration
        if fabs.max() > amax:
            fz *= np.minimum(1.0, amax / np.maximum(fabs, 1e-18))

        vz += fz * dt
        vmax = prm.max_speed_factor * np.maximum(self.speed, 0.8)
        vabs = np.abs(vz)
        if (vabs > vmax).any():
            vz *= np.minimum(1.0, vmax / np.maximum(vabs, 1e-18))
        new = z + vz * dt

        # Hard safety net: separate people who would overlap (each moves half the overlap).
        if n > 1:
            dz = new[:, None] - new
            d = np.abs(dz)
            np.fill_diagonal(d, np.inf)
            overlap = rsum - d
            if overlap.max() > 0.0:
                np.maximum(overlap, 0.0, out=overlap)
                new += (overlap / d * dz).sum(axis=1) * 0.5

        # Walls win: undo moves that would cross one, push people out of them.
        if nwalls:
            candidates = np.abs(new - z) >= wall_min
            if candidates.any():
                idx = np.flatnonzero(candidates)
                crossed = walls.crossed(as_points(z[idx]), as_points(new[idx]))
                if crossed.any():
                    back = idx[crossed]
                    new[back] = z[back]
                    vz[back] = 0.0
            cz, wd = walls.closest(new)
            penetration = r[:, None] - wd
            if penetration.max() > 0.0:
                np.maximum(penetration, 0.0, out=penetration)
                normal = cz / np.maximum(wd, 1e-9)
                new += (penetration * normal).sum(axis=1)
                # Remove the velocity component pointing into the walls being touched.
                into = np.minimum((vz[:, None] * normal.conj()).real, 0.0)
                into = np.where(penetration > 0.0, into, 0.0)
                vz -= (into * normal).sum(axis=1)
                self._wall_cache = walls.closest(new)
            else:
                self._wall_cache = (cz, wd)

        self.pos = as_points(new)
        self.vel = as_points(vz)
        arrived = np.abs(as_complex(self.goal) - new) < prm.arrival_radius
        if self.stop.any():
            self.parked |= arrived & self.stop
            arrived &= ~self.stop
        result: NDArray[np.intp] = np.flatnonzero(arrived)
        return result
