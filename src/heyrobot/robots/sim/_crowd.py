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

How they move is a :class:`CrowdModel`: a value (the parameters of one pedestrian model) that
builds the :class:`Crowd` a simulator steps. :class:`SocialForceParams` is the model above;
:class:`~heyrobot.robots.sim.PedsimParams` (``_pedsim.py``) is libpedsim's, which the authors'
simulator runs.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot._validate import check_signs
from heyrobot.errors import ConfigError
from heyrobot.robots.sim._geometry import ComplexArray, WallSet, as_complex, as_points

__all__ = ["Crowd", "CrowdModel", "Leg", "PedestrianFlow", "SocialForceParams"]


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
        non_negative = {
            "pedestrian_strength": self.pedestrian_strength,
            "robot_strength": self.robot_strength,
            "wall_strength": self.wall_strength,
            "fluctuation_std": self.fluctuation_std,
        }
        check_signs("SocialForceParams", positive=positive, non_negative=non_negative)
        if not 0.0 <= self.anisotropy <= 1.0:
            raise ConfigError(
                f"SocialForceParams.anisotropy must be in [0, 1], got {self.anisotropy}"
            )

    def new_crowd(self) -> Crowd:
        """An empty crowd moved by this model (see :class:`CrowdModel`)."""
        return SocialForceCrowd(self)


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


@dataclass(frozen=True, kw_only=True)
class _PairConstants:
    strength: FloatArray = field(default_factory=lambda: np.zeros(0))
    inv_range: FloatArray = field(default_factory=lambda: np.zeros(0))
    rsum: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    w0: FloatArray = field(default_factory=lambda: np.zeros(0))
    w1: FloatArray = field(default_factory=lambda: np.zeros(0))
    buffer: ComplexArray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.complex128))
    probe: ComplexArray = field(default_factory=lambda: np.zeros(0, dtype=np.complex128))


class Crowd(ABC):
    """The state of all pedestrians; a subclass per pedestrian model moves them (:meth:`step`).

    The simulator owns the crowd's arrays (it spawns people and hands out legs) and reads
    :attr:`robot_gap`, :attr:`max_move` and :attr:`robot_wall_dist` after every step.

    Args:
        arrival_radius: Distance to the goal [m] at which a pedestrian has arrived.
    """

    starts_at_rest: ClassVar[bool] = False
    """Whether a pedestrian entering the world stands still (else it walks at its speed)."""

    def __init__(self, arrival_radius: float) -> None:
        self.arrival_radius = float(arrival_radius)
        self.z: ComplexArray = np.zeros(0, dtype=np.complex128)
        """Positions as complex numbers ``x + iy``."""
        self.vz: ComplexArray = np.zeros(0, dtype=np.complex128)
        """Velocities as complex numbers."""
        self.gz: ComplexArray = np.zeros(0, dtype=np.complex128)
        """Current goals as complex numbers."""
        self.speed: FloatArray = np.zeros(0)
        self.radius: FloatArray = np.zeros(0)
        self.stop: NDArray[np.bool_] = np.zeros(0, dtype=bool)
        self.parked: NDArray[np.bool_] = np.zeros(0, dtype=bool)
        self.ids: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self.group: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self.robot_gap = np.inf
        """Smallest surface distance between a person and the robot at the last step's start."""
        self.max_move = 0.0
        """Upper bound on how far anyone moved in the last step [m]."""
        self.robot_wall_dist: FloatArray | None = None
        """The robot's distance to each wall at the end of the last step, if the step
        measured it (``None``: the simulator measures it itself)."""

    def __len__(self) -> int:
        return int(self.z.shape[0])

    @property
    def pos(self) -> FloatArray:
        """Positions ``(n, 2)`` (a view: writing to it moves people)."""
        return as_points(self.z)

    @pos.setter
    def pos(self, value: FloatArray) -> None:
        self.z = as_complex(value).copy()
        self.invalidate()

    @property
    def vel(self) -> FloatArray:
        """Velocities ``(n, 2)`` (a view)."""
        return as_points(self.vz)

    @vel.setter
    def vel(self, value: FloatArray) -> None:
        self.vz = as_complex(value).copy()

    @property
    def goal(self) -> FloatArray:
        """Current goals ``(n, 2)`` (a view)."""
        return as_points(self.gz)

    @goal.setter
    def goal(self, value: FloatArray) -> None:
        self.gz = as_complex(value).copy()

    def set_leg(self, i: int, leg: Leg) -> None:
        """Give pedestrian ``i`` a new goal (and position, if the leg re-enters it)."""
        goal = complex(leg.goal[0], leg.goal[1])
        if leg.start is not None:
            start = complex(leg.start[0], leg.start[1])
            self.z[i] = start
            norm = abs(goal - start)
            moving = norm > 1e-9 and not self.starts_at_rest
            self.vz[i] = (goal - start) / norm * leg.speed if moving else 0.0
            self.invalidate()
        self.gz[i] = goal
        self.speed[i] = leg.speed
        self.stop[i] = leg.stop
        self.parked[i] = False

    def invalidate(self) -> None:  # noqa: B027 - a hook: most crowds cache nothing
        """Forget cached distances and radii (call after changing pedestrians by hand)."""

    def arrivals(self) -> NDArray[np.intp]:
        """Indices of the people within :attr:`arrival_radius` of their goal (those whose leg
        stops there are parked instead)."""
        arrived = np.abs(self.gz - self.z) < self.arrival_radius
        if bool(self.stop.any()):
            self.parked |= arrived & self.stop
            arrived &= ~self.stop
        result: NDArray[np.intp] = np.flatnonzero(arrived)
        return result

    @abstractmethod
    def step(
        self,
        dt: float,
        walls: WallSet,
        robot_xy: FloatArray,
        robot_radius: float,
        rng: np.random.Generator,
        robot_next: complex | None = None,
    ) -> NDArray[np.intp]:
        """Advance every pedestrian by ``dt``; return the indices that reached their goal.

        Args:
            dt: Step [s].
            walls: The world's walls and furniture.
            robot_xy: The robot's position at the start of the step.
            robot_radius: The robot's radius [m].
            rng: The world's random stream.
            robot_next: The robot's position at the end of the step (``x + iy``), if known.
        """


@runtime_checkable
class CrowdModel(Protocol):
    """A pedestrian model: the value :attr:`SimConfig.social_force
    <heyrobot.robots.sim.SimConfig.social_force>` holds. It builds the crowd a simulator
    steps; the model's parameters are the value's fields."""

    def new_crowd(self) -> Crowd:
        """An empty crowd moved by this model."""
        ...


class SocialForceCrowd(Crowd):
    """A crowd moved by :class:`SocialForceParams` (Helbing & Molnar), vectorised."""

    def __init__(self, params: SocialForceParams) -> None:
        super().__init__(params.arrival_radius)
        self.params = params
        self._wall_cache: tuple[ComplexArray, FloatArray] | None = None
        self._pair_key: tuple[int, float, int] | None = None
        self._pair = _PairConstants()
        self._vmax: FloatArray = np.zeros(0)
        self._vmax_max = 0.0

    def set_leg(self, i: int, leg: Leg) -> None:
        """Give pedestrian ``i`` a new goal (see :meth:`Crowd.set_leg`)."""
        super().set_leg(i, leg)
        self._vmax = self.params.max_speed_factor * np.maximum(self.speed, 0.8)
        self._vmax_max = float(self._vmax.max())

    def _pair_constants(self, robot_radius: float, walls: int) -> _PairConstants:
        """Per-column constants of the interaction matrix: people, the robot, then walls."""
        n = len(self)
        key = (n, robot_radius, walls)
        if self._pair_key != key:
            prm = self.params
            c1 = 0.5 * (1.0 - prm.anisotropy)  # w(phi) = c0 + c1 cos(phi)
            strength = np.concatenate(
                [
                    np.full(n, prm.pedestrian_strength),
                    [prm.robot_strength],
                    np.full(walls, prm.wall_strength),
                ]
            )
            inv_range = 1.0 / np.concatenate(
                [
                    np.full(n, prm.pedestrian_range),
                    [prm.robot_range],
                    np.full(walls, prm.wall_range),
                ]
            )
            # Radius sums: person-person, person-robot; for walls only the person's radius.
            others = np.concatenate([self.radius, [robot_radius]])
            rsum = np.concatenate(
                [self.radius[:, None] + others, np.repeat(self.radius[:, None], walls, axis=1)],
                axis=1,
            )
            # Walls repel whatever the person's heading (no anisotropy).
            w0 = np.concatenate([np.full(n + 1, prm.anisotropy + c1), np.ones(walls)])
            w1 = np.concatenate([np.full(n + 1, c1), np.zeros(walls)])
            self._pair = _PairConstants(
                strength=strength,
                inv_range=inv_range,
                rsum=rsum,
                w0=w0,
                w1=w1,
                buffer=np.zeros((n, n + 1 + walls), dtype=np.complex128),
                probe=np.zeros(n + 1, dtype=np.complex128),
            )
            self._pair_key = key
        return self._pair

    def invalidate(self) -> None:
        """Forget cached distances and radii (call after changing pedestrians by hand)."""
        self._wall_cache = None
        self._pair_key = None

    def step(
        self,
        dt: float,
        walls: WallSet,
        robot_xy: FloatArray,
        robot_radius: float,
        rng: np.random.Generator,
        robot_next: complex | None = None,
    ) -> NDArray[np.intp]:
        """Advance every pedestrian by ``dt``; return the indices that reached their goal.

        People react to the robot at ``robot_xy`` (its position at the start of the step).
        If ``robot_next`` (its position at the end of the step, ``x + iy``) is given, the
        robot's distances to the walls are computed along with the people's and left in
        :attr:`robot_wall_dist`.

        Positions and vectors are handled as complex numbers ``x + iy``, which halves the
        number of array operations (the step is dominated by per-call overhead).
        """
        n = len(self)
        self.robot_wall_dist = None
        if n == 0:
            return np.zeros(0, dtype=np.intp)
        prm = self.params
        r = self.radius
        z = self.z
        vz = self.vz.copy()

        to_goal = self.gz - z
        dist_goal = np.abs(to_goal)
        ez = to_goal / np.maximum(dist_goal, 1e-9)
        ez_conj = ez.conj()
        speed = self.speed
        any_stop = bool(self.stop.any())
        if any_stop:
            speed = np.where(self.stop, np.minimum(speed, dist_goal), speed)
        fz = (speed * ez - vz) * (1.0 / prm.tau)

        # One interaction matrix: column j < n is person j, column n the robot, then one
        # column per wall (its closest point to each person).
        nwalls = len(walls)
        pc = self._pair_constants(robot_radius, nwalls)
        dz = pc.buffer  # dz[i, j] = p_i - p_j
        robot = complex(float(robot_xy[0]), float(robot_xy[1]))
        np.subtract(z[:, None], z, out=dz[:, :n])
        np.subtract(z, robot, out=dz[:, n])
        if nwalls:
            cz, wd = self._wall_cache if self._wall_cache is not None else walls.closest(z)
            dz[:, n + 1 :] = cz
            wall_min = wd.min(axis=1)
        d = np.abs(dz)
        d.ravel()[:: n + 2 + nwalls] = np.inf  # nobody repels itself
        np.maximum(d, 1e-9, out=d)
        inv_d = 1.0 / d
        gap = d - pc.rsum  # surface-to-surface distances
        gap_min = float(gap[:, :n].min()) if n > 1 else np.inf
        self.robot_gap = float(gap[:, n].min())
        gap *= -pc.inv_range
        mag = np.exp(gap, out=gap)
        # cos(phi_ij) = e_i . (p_j - p_i) / d_ij = -Re(dz_ij conj(e_i)) / d_ij
        proj = (dz * ez_conj[:, None]).real
        proj *= inv_d
        mag *= (pc.w0 - pc.w1 * proj) * (pc.strength * inv_d)
        fz += (mag * dz).sum(axis=1)

        if prm.fluctuation_std > 0.0:
            fz += rng.normal(0.0, prm.fluctuation_std, size=2 * n).view(np.complex128)

        fabs = np.abs(fz)
        amax = prm.max_acceleration
        if fabs.max() > amax:
            fz *= np.minimum(1.0, amax / np.maximum(fabs, 1e-18))

        vz += fz * dt
        vmax = self._vmax
        vabs = np.abs(vz)
        if (vabs > vmax).any():
            vz *= np.minimum(1.0, vmax / np.maximum(vabs, 1e-18))
        new = z + vz * dt
        # The fastest person moves at most this far (speeds were just capped at vmax).
        max_move = min(float(vabs.max()), self._vmax_max) * dt
        pushed = False

        # Hard safety net: separate people who would overlap (each moves half the overlap).
        # Nobody can overlap if the closest pair was farther apart than two moves.
        if n > 1 and gap_min <= 2.0 * max_move:
            dz = new[:, None] - new
            d = np.abs(dz)
            d.ravel()[:: n + 1] = np.inf
            overlap = pc.rsum[:, :n] - d
            if overlap.max() > 0.0:
                np.maximum(overlap, 0.0, out=overlap)
                new += (overlap / d * dz).sum(axis=1) * 0.5
                pushed = True

        # Walls win: undo moves that would cross one, push people out of them.
        if nwalls:
            # A move shorter than the distance to the nearest wall cannot cross it.
            if pushed or float(wall_min.min()) <= max_move:
                candidates = np.abs(new - z) >= wall_min
            else:
                candidates = np.zeros(n, dtype=bool)
            if candidates.any():
                idx = np.flatnonzero(candidates)
                crossed = walls.crossed(as_points(z[idx]), as_points(new[idx]))
                if crossed.any():
                    back = idx[crossed]
                    new[back] = z[back]
                    vz[back] = 0.0
            if robot_next is not None:
                probe = pc.probe
                probe[:n] = new
                probe[n] = robot_next
                cz, wd = walls.closest(probe)
                self.robot_wall_dist = wd[n]
                cz, wd = cz[:n], wd[:n]
            else:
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

        self.max_move = float(np.abs(new - z).max()) if pushed else max_move
        self.z = new
        self.vz = vz
        return self.arrivals()
