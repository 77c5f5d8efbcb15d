"""The guided candidates of the topology-guided planner.

A guided candidate is an :class:`~heyrobot.mpc.MPCSolver` (:class:`GuidedSolver`) that starts
from the guidance trajectory of its homotopy class, or continues from its own previous
solution while it stays in the class, and is kept in the class by one separating halfspace
per person and stage (:func:`guided_context`). :func:`assign_slots` gives the best classes a
solver each.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.mpc._config import ClassConstraints, MPCConfig
from heyrobot.mpc._context import MPCContext
from heyrobot.mpc._guidance import GuidanceCandidate, guidance_states
from heyrobot.mpc._problem import NX
from heyrobot.mpc._ranking import consistent, same_class, warm_sides
from heyrobot.mpc._solver import MPCSolver

__all__ = ["LINEARIZED_RADIUS", "GuidedSolver", "Slot", "assign_slots", "guided_context"]


class GuidedSolver(MPCSolver):
    """An :class:`MPCSolver` that starts a tick from a guidance trajectory on request.

    A warm tick takes at most two RTI steps (the single solver up to five): a guided
    candidate that needs more is rarely the one executed, and five of them per tick would
    add up."""

    _warm_rti_iterations = 2
    _plans_fallback = False

    def set_step_cap(self, steps: int | None) -> None:
        """At most ``steps`` RTI steps per tick, cold or warm (``None``: the solver's own
        caps); a candidate not usable yet goes on from its iterate at the next tick."""
        self._step_cap = steps

    def set_give_up(self, give_up: Callable[[int], bool] | None) -> None:
        """Ask ``give_up(steps)`` after each RTI step of the next solves that leaves the
        iterate not usable yet; ``True`` ends the attempt there (``None``: never)."""
        self._runner.give_up = give_up

    def set_guidance(self, z: FloatArray) -> None:
        """Start the next tick from ``z`` ``(N + 1, NX + NU)`` instead of the warm start.

        The solver is treated as cold (iterated RTI from the guess): the guess lies in
        another class than the previous solution.
        """
        self.reset_warm_start()
        self.set_initial_guess(z[:, :4], z[:-1, NX:])


@dataclass
class Slot:
    """A guided solver and the class its warm start is in."""

    solver: GuidedSolver
    sides: dict[int, int] | None = None
    """The class the slot's warm start is in, over the people the class it last served
    names (``None``: no usable warm start)."""
    failures: int = 0
    """Ticks in a row the slot's candidate was not usable (it goes on from its iterate)."""


def assign_slots(
    slots: list[Slot],
    candidates: list[GuidanceCandidate],
    x0: FloatArray,
    humans: FloatArray,
    *,
    last_sides: dict[int, int] | None,
    last_states: FloatArray | None,
    config: MPCConfig,
    cold_starts: int | None = None,
) -> list[tuple[Slot, GuidanceCandidate]]:
    """Give the best classes a solver each: the class executed last tick first, slots
    that stayed in their class keep their warm start, the others start from guidance.

    A slot stayed in a candidate's class when it passes every person both name on the same
    side (:func:`~heyrobot.mpc._ranking.same_class`, the test the ranking's consistency bonus
    uses): a class is named over the nearest people, and that set changes as people move
    while the sides of the others stay. The authors' planners likewise keep their solution
    while the guidance keeps its topology class (``mpc_planner_modules/src/
    guidance_constraints.cpp``, ``mapGuidanceTrajectoriesToPlanners``). Each warm start
    serves one class, the better one; of two warm starts in a class, the one that agrees
    on more people serves it.

    Args:
        slots: The guided solvers.
        candidates: The feasible guidance candidates, best first.
        x0: The current state ``(x, y, theta, v)``.
        humans: This tick's predictions ``(N + 1, n, 2)``.
        last_sides: The class executed at the previous tick, if any.
        last_states: The executed plan's states, if any (the unguided MPC continues from
            it, so its class needs no guided solver).
        config: The guided solvers' configuration.
        cold_starts: At most this many classes start from their guidance (``None``: as
            many as there are free solvers); the others wait for a later tick.
    """
    if not candidates:
        return []
    order = list(candidates)
    warm = warm_sides(last_states, candidates[0].humans, humans)
    if warm is not None:
        # The unguided MPC continues from the executed plan: a class that plan is
        # already in needs no guided solver of its own.
        order = [
            c
            for c in order
            if not all(warm.get(j) == s for j, s in zip(c.humans, c.sides, strict=True))
        ]
    if last_sides is not None:
        last = last_sides
        order.sort(key=lambda c: not consistent(c, last))
    chosen = order[: len(slots)]
    free = list(slots)
    pairs: list[tuple[Slot, GuidanceCandidate]] = []
    fresh: list[GuidanceCandidate] = []
    for candidate in chosen:
        sides = dict(zip(candidate.humans, candidate.sides, strict=True))
        keep = _warmest(free, sides)
        if keep is None:
            fresh.append(candidate)
        else:
            free.remove(keep)
            keep.sides = sides
            pairs.append((keep, candidate))
    lim = config.limits
    if cold_starts is not None:
        fresh = fresh[:cold_starts]
    for candidate, slot in zip(fresh, free, strict=False):
        z = guidance_states(
            candidate,
            x0,
            dt=config.dt,
            a_bounds=(lim.a_min, lim.a_max),
            omega_max=lim.omega_max,
            v_bounds=(lim.v_min, lim.v_max),
        )
        slot.solver.set_guidance(z)
        slot.sides = dict(zip(candidate.humans, candidate.sides, strict=True))
        slot.failures = 0
        pairs.append((slot, candidate))
    return pairs


def _warmest(free: list[Slot], sides: dict[int, int]) -> Slot | None:
    """The free slot whose warm start is in class ``sides`` by the most people, if any (the
    first of equals)."""
    warm = [slot for slot in free if slot.sides is not None and same_class(slot.sides, sides)]
    return max(warm, key=lambda slot: len(sides.keys() & (slot.sides or {}).keys()), default=None)


LINEARIZED_RADIUS = 1e-3
"""Radius [m] of a person in the ``"linearized"`` class rows: the authors' guided MPCs keep
``robot_radius + 1 mm`` from a person's centre on the guidance's side
(``mpc_planner_modules/src/linearized_constraints.cpp``, ``_use_guidance``)."""


def guided_context(
    config: MPCConfig,
    context: MPCContext,
    candidate: GuidanceCandidate,
    x0: FloatArray,
    *,
    class_rows: int,
    clearances: FloatArray,
    margin: float,
    mode: ClassConstraints = "tangent",
    corridor: bool = True,
) -> MPCContext:
    """The context with the class's halfspaces appended to the corridor rows.

    Args:
        config: The planner's configuration (the unguided MPC's).
        context: This tick's context.
        candidate: The class to keep the plan in.
        x0: The current state.
        class_rows: Rows appended per stage.
        clearances: The guidance's clearance per person (``robot_radius + safety_margin +
            margin + human radius``).
        margin: The guidance's extra clearance from people.
        mode: ``"tangent"``: the class's nearest people, the tangent of their disc facing
            the guidance, near it; ``"linearized"``: every person (nearest the guidance
            first), a plane :data:`LINEARIZED_RADIUS` plus the robot's radius from their
            centre facing the guidance, at every stage (see
            :attr:`TopologySettings.class_constraints`).
        corridor: Whether the corridor rows are kept (else only the class rows).
    """
    cfg = config
    n1 = cfg.horizon + 1
    k_rows = class_rows
    walls = context.halfspaces if corridor else None
    h_rows = 0 if walls is None else walls.shape[1]
    merged = np.empty((n1, h_rows + k_rows, 3))
    if walls is not None:
        merged[:, :h_rows] = walls
    merged[:, h_rows:] = (0.0, 0.0, 1e3)  # trivially satisfied padding
    humans = context.humans
    full = cfg.wall_clearance  # the solver subtracts it from every row's b
    if mode == "linearized":
        d_all = humans - candidate.positions[:, None, :]
        near = np.einsum("snj,snj->sn", d_all, d_all).min(axis=0)
        idx = [int(j) for j in np.argsort(near, kind="stable")[:k_rows]]
    else:
        idx = list(candidate.humans[:k_rows])
    if idx:
        h = humans[:, idx]  # (S, r, 2)
        d = h - candidate.positions[:, None, :]
        dist = np.sqrt(np.einsum("srj,srj->sr", d, d))
        a = d / np.maximum(dist, 1e-6)[..., None]
        if mode == "linearized":
            # a . p <= a . o - (robot_radius + 1 mm) once the solver subtracts `full`.
            use = dist > 1e-6
            b = np.einsum("srj,srj->sr", a, h) + (full - cfg.robot_radius - LINEARIZED_RADIUS)
        else:
            radii = clearances[idx] - (cfg.robot_radius + cfg.safety_margin + margin)
            # Only where the guidance is near the person: far away the tangent is irrelevant.
            use = (dist > 1e-6) & (dist < radii + full + 2.0)
            b = np.einsum("srj,srj->sr", a, h) - radii
        use[0] = False
        # A plane the robot is already within its clearance of (or beyond) would make
        # the problem infeasible at the first stages, or the solver relax the corridor
        # and try an escape manoeuvre: such a row is moved out to just the clearance
        # from the robot (the disc constraint still keeps the person clear).
        a_x0 = a @ x0[:2]
        b = np.where(b - a_x0 < full + 1e-3, a_x0 + full + 2e-3, b)
        rows = merged[:, h_rows : h_rows + len(idx)]
        rows[..., 0:2] = np.where(use[..., None], a, 0.0)
        rows[..., 2] = np.where(use, b, 1e3)
    return MPCContext(
        humans=humans,
        human_radii=context.human_radii,
        halfspaces=merged,
        path=context.path,
        goal=context.goal,
        followed=context.followed,
    )
