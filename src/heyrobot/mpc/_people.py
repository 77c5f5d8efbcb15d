"""The people in the MPC's parameter vector: slots, clearances, motion and the yield rows.

Every tick :meth:`HumanSlots.fill` writes the people of an
:class:`~heyrobot.mpc.MPCContext` into the per-stage blocks of the parameter vector: which
people get the ``K`` slots (those who come closest to the warm start), their predicted
positions, the contact distance inflated by the chord between two nodes, the direction of
each person's predicted motion with the shares of the speed-dependent clearance kept across
it and in front of them (:func:`~heyrobot.mpc._safety.human_row`), the followed person, and
the rows that keep the rest point (where every plan ends) out of their predicted paths
(``MPCConfig.yield_time``).
"""

from __future__ import annotations

import math

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import SolverError
from heyrobot.mpc._config import MPCConfig
from heyrobot.mpc._context import MPCContext
from heyrobot.mpc._escape import sidestep_headings, turn_and_go
from heyrobot.mpc._problem import NU, NX, YIELD_MARGIN, ParameterLayout
from heyrobot.mpc._safety import deviation_shares

__all__ = ["YIELD_SPEED", "HumanSlots"]

YIELD_SPEED = 0.5
"""Below this speed [m/s] the robot is standing, for stepping aside: the solvers also start
from guesses that turn square to the path of someone walking at it."""


class HumanSlots:
    """Views into the per-stage parameter blocks that describe the people, filled per tick.

    Args:
        config: The MPC configuration.
        layout: Where the blocks are in the parameter vector.
        stages: The per-stage blocks ``(N + 1, stride)`` (a view written in place).
        parked_position: Where the cost's followed-person slot is parked when unused.
    """

    def __init__(
        self,
        config: MPCConfig,
        layout: ParameterLayout,
        stages: FloatArray,
        parked_position: float,
    ) -> None:
        n, k_h = config.horizon, config.n_humans
        self._config = config
        self._parked_position = parked_position
        self.xy = stages[:, layout.human_xy].reshape(n + 1, k_h, 2)
        """Predicted positions per stage and slot ``(N + 1, K, 2)``."""
        self.inv_r2 = stages[:, layout.human_inv_r2]
        """``1 / r^2`` per stage and slot."""
        self.active = stages[:, layout.human_active]
        self.axis = stages[:, layout.human_axis].reshape(n + 1, k_h, 2)
        """Direction of each person's predicted motion per stage and slot."""
        self.lateral = stages[:, layout.human_lateral]
        """Share of the speed-dependent clearance kept across that direction."""
        self.ahead = stages[:, layout.human_ahead]
        """Share of it kept in front of the person."""
        self.flags = stages[:, layout.human_yield]
        self.followed = stages[:, layout.followed]
        self.followed[:, 0:2] = parked_position
        self.axis[:, :, 0] = 1.0
        self.lateral[:] = 1.0
        self.ahead[:] = 1.0
        self._following = False
        self._half = np.zeros((n + 1, k_h))
        self._parked_inv_r2 = 1.0 / config.min_distance**2
        self._count = -1
        self.yielding = False
        """Whether the rows keeping the rest point out of people's way are on."""

    @property
    def count(self) -> int:
        """People in the slots at the last tick."""
        return max(self._count, 0)

    def fill(self, x0: FloatArray, context: MPCContext, guess: FloatArray, cold: bool) -> None:
        """Write this tick's people.

        Args:
            x0: The current state.
            context: This tick's context.
            guess: The tick's flat initial guess (the shifted previous plan).
            cold: Whether there is no previous plan (the chords are estimated from
                ``v_max`` at least).

        Raises:
            SolverError: If the predictions do not cover the horizon.
        """
        cfg = self._config
        n = cfg.horizon
        k_slots = cfg.n_humans
        humans = context.humans
        if humans.shape[0] != n + 1:
            raise SolverError(
                f"context.humans has {humans.shape[0]} stages but the solver plans N + 1 = "
                f"{n + 1}; predict the people over the solver's horizon"
            )
        count = humans.shape[1]
        radii = context.human_radii
        self._fill_followed(context)
        plan = guess.reshape(n + 1, NX + NU)
        if count > k_slots:
            # Keep the people who come closest to the warm start over the horizon (not
            # just the closest now): someone catching up fast must not be left out.
            d = humans - plan[:, None, :2]
            closest = np.min(d[..., 0] ** 2 + d[..., 1] ** 2, axis=0)
            keep = np.argsort(closest, kind="stable")[:k_slots]
            humans = humans[:, keep]
            radii = None if radii is None else radii[keep]
            count = k_slots
        self.xy[:, :count] = humans
        if count < k_slots:
            self.xy[:, count:] = (
                x0[0] - cfg.park_distance * math.cos(x0[2]),
                x0[1] - cfg.park_distance * math.sin(x0[2]),
            )
        if count != self._count:
            self.active[:, :count] = 1.0
            self.active[:, count:] = 0.0
            self.inv_r2[:, count:] = self._parked_inv_r2
            self.axis[:, count:] = (1.0, 0.0)
            self.lateral[:, count:] = 1.0
            self.ahead[:, count:] = 1.0
            self._count = count
        self.flags[:, count:] = 0.0
        if count == 0:
            self.yielding = False
            return
        self._fill_motion(humans, count)
        # The rows live among the terminal stop's (no terminal stop: no rows to switch on).
        self.set_yield(cfg.yield_time > 0.0 and cfg.terminal_stop)
        half = self._half[:, :count]  # stays 0 without inflate_between_nodes (nodes only)
        if cfg.inflate_between_nodes:
            # Constraints hold at the nodes only. Between two nodes the robot and a person
            # move (relative to each other) along a chord of length at most L = |robot step|
            # + |person step|; if both ends are at least sqrt(r^2 + (L/2)^2) apart, the whole
            # chord stays at least r apart. So the radius of each node is inflated by the
            # longer of its two adjacent chords, estimated from the warm start.
            step = np.diff(plan[:, :2], axis=0)
            robot_step = np.hypot(step[:, 0], step[:, 1])
            if cold:
                np.maximum(robot_step, cfg.limits.v_max * cfg.dt, out=robot_step)
            moves = np.diff(humans, axis=0)
            chord = np.hypot(moves[:, :, 0], moves[:, :, 1])
            chord += robot_step[:, None]  # (N, count)
            half[1:] = chord
            np.maximum(half[1:-1], chord[1:], out=half[1:-1])
        base = cfg.robot_radius + cfg.safety_margin
        r: float | FloatArray = base + (cfg.human_radius if radii is None else radii)
        self.inv_r2[:, :count] = 1.0 / (r * r + 0.25 * half * half)

    def sidesteps(self, x0: FloatArray, guess: FloatArray) -> list[FloatArray]:
        """Guesses that turn square to the path of someone walking at the robot's rest point,
        then drive off (see :func:`~heyrobot.mpc._escape.sidestep_headings`): a standing
        robot turns in place first, a moving one turns on an arc (``guess``: the tick's
        initial guess ``(N + 1, NX + NU)``)."""
        cfg = self._config
        headings = sidestep_headings(
            x0,
            self.xy,
            self.axis,
            self.count,
            dt=cfg.dt,
            window=cfg.yield_time,
            reach=cfg.min_distance + YIELD_MARGIN,
        )
        if headings is None:
            return []
        moving = abs(float(x0[3])) >= YIELD_SPEED
        return [turn_and_go(cfg, x0, h, guess, keep_speed=moving) for h in headings]

    def set_yield(self, on: bool) -> None:
        """Switch the rows keeping the rest point out of people's paths on or off."""
        self.flags[:, : self.count] = 1.0 if on else 0.0
        self.yielding = on

    def _fill_followed(self, context: MPCContext) -> None:
        followed = self.followed
        if context.followed is not None:
            followed[:, 0:2] = context.humans[:, context.followed]
            followed[:, 2] = 1.0
            self._following = True
        elif self._following:
            followed[:, 0:2] = self._parked_position
            followed[:, 2] = 0.0
            self._following = False

    def _fill_motion(self, humans: FloatArray, count: int) -> None:
        """Each person's predicted direction of motion and the shares of the speed-dependent
        clearance kept across it and in front of them, per stage."""
        cfg = self._config
        velocity = np.empty_like(humans)
        velocity[:-1] = np.diff(humans, axis=0) / cfg.dt
        velocity[-1] = velocity[-2]
        speed = np.hypot(velocity[..., 0], velocity[..., 1])
        moving = speed > 1e-6
        axis = self.axis[:, :count]
        np.divide(velocity, np.where(moving, speed, 1.0)[..., None], out=axis)
        axis[~moving] = (1.0, 0.0)
        across, front = deviation_shares(
            speed, cfg.human_deviation_lateral, cfg.human_deviation_ahead
        )
        self.lateral[:, :count] = across
        self.ahead[:, :count] = front
