"""What the MPC is told about the world at one tick."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import SolverError

__all__ = ["MPCContext", "check_context"]


MAX_COORDINATE = 1e6
"""Largest accepted magnitude of a position in a context [m]: beyond it squared distances
lose all precision (and overflow near 1e154), so such a value is a fault, not a place."""


def _as_array(value: object, what: str, *, position: bool = False) -> FloatArray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise SolverError(f"{what} must be a numeric array: {exc}") from exc
    _check_values(array, what, position=position)
    array.setflags(write=False)
    return array


def _check_values(array: FloatArray, what: str, *, position: bool) -> None:
    if not position and np.isfinite(array).all():
        return
    if position:
        # Fast path, no temporary array: NaN propagates into min/max and fails the test.
        if array.size == 0 or (-MAX_COORDINATE <= array.min() and array.max() <= MAX_COORDINATE):
            return
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise SolverError(
            f"{what} must be finite (no NaN or inf), got {array[tuple(bad)]} at index "
            f"{tuple(int(i) for i in bad)}; drop or repair that entry (a person whose "
            "position is unknown must not be planned around as if absent)"
        )
    raise SolverError(
        f"{what} must be positions within {MAX_COORDINATE:g} m of the origin, got "
        f"{float(np.max(np.abs(array))):.3g}"
    )


def _sealed(array: object) -> bool:
    """Whether ``array`` is still a read-only float array as the context stored it (its
    values were checked then and cannot have changed without making it writable)."""
    return (
        isinstance(array, np.ndarray)
        and not array.flags.writeable
        and (array.base is None or not getattr(array.base, "flags", array.flags).writeable)
        and array.dtype == np.float64
    )


def check_context(context: MPCContext) -> None:
    """Re-check a context's values at solve time.

    A context checks its values when it is built and stores them as read-only copies; an
    array that was made writable since (a careless integrator writing into it) is checked
    again, so a solver never plans from a NaN it was handed. About a microsecond when
    nothing was touched.

    Raises:
        SolverError: If ``context`` is not an :class:`MPCContext` or holds a non-finite
            value or an out-of-range position.
    """
    if not isinstance(context, MPCContext):
        raise SolverError(f"context must be an MPCContext, got {type(context).__name__}")
    fields: tuple[tuple[object, str, bool], ...] = (
        (context.humans, "MPCContext.humans", True),
        (context.human_radii, "MPCContext.human_radii", False),
        (context.halfspaces, "MPCContext.halfspaces", False),
        (context.path, "MPCContext.path", True),
    )
    for array, what, position in fields:
        if array is None or _sealed(array):
            continue
        _check_values(np.asarray(array, dtype=float), what, position=position)
    if context.goal is not None:
        goal = context.goal
        if not (
            math.isfinite(goal[0])
            and math.isfinite(goal[1])
            and max(abs(goal[0]), abs(goal[1])) <= MAX_COORDINATE
        ):
            raise SolverError(
                f"MPCContext.goal must be finite and within {MAX_COORDINATE:g} m, got {goal!r}"
            )


@dataclass(frozen=True, kw_only=True)
class MPCContext:
    """Per-tick environment of the MPC: predicted people, corridor, path and goal.

    Shapes are checked here; that they match the solver's horizon and slot counts is checked
    by :meth:`~heyrobot.mpc.MPCSolver.solve`. More people than the solver has slots is
    allowed: the solver keeps the ``n_humans`` people who come closest to its warm start
    (the previous plan) over the horizon.

    Every value must be finite, and positions (people, path, goal) within
    ``MAX_COORDINATE`` (1e6 m) of the origin: a person with an unknown position is refused
    with :class:`~heyrobot.errors.SolverError` here (and again by the solvers), never
    silently dropped. The arrays are stored as read-only copies.
    """

    humans: FloatArray
    """Predicted positions of ``n`` people per stage, shape ``(N + 1, n, 2)`` [m]."""
    human_radii: FloatArray | None = None
    """Radius of each person, shape ``(n,)`` [m]; ``None`` uses the configured radius."""
    halfspaces: FloatArray | None = None
    """Free space per stage as rows ``[a_x, a_y, b]`` meaning ``a . p <= b``, shape
    ``(N + 1, H, 3)`` with ``H <= n_halfspaces``; ``None`` means no static obstacles. The
    solver keeps the robot's disc inside with a margin (it subtracts
    ``MPCConfig.wall_clearance`` = robot radius + safety margin from ``b``)."""
    path: FloatArray | None = None
    """Reference path as a polyline of way-points, shape ``(P, 2)`` with ``P >= 2``."""
    goal: tuple[float, float] | None = None
    """Goal position [m]."""
    followed: int | None = None
    """Index in :attr:`humans` of the person being followed (the cost's ``followed_*``
    symbols), or ``None`` when nobody is followed."""

    def __post_init__(self) -> None:
        humans = _as_array(self.humans, "MPCContext.humans", position=True)
        if humans.ndim == 2 and humans.shape[1] == 0:
            humans = humans.reshape(humans.shape[0], 0, 2)
        if humans.ndim != 3 or humans.shape[2] != 2 or humans.shape[0] < 1:
            raise SolverError(
                "MPCContext.humans must have shape (N + 1, n, 2) (stages, people, xy); "
                f"got {humans.shape}. Use np.zeros((N + 1, 0, 2)) when nobody is around."
            )
        object.__setattr__(self, "humans", humans)
        if self.human_radii is not None:
            radii = _as_array(self.human_radii, "MPCContext.human_radii").reshape(-1)
            if radii.shape != (humans.shape[1],) or np.any(radii <= 0.0):
                raise SolverError(
                    f"MPCContext.human_radii must hold {humans.shape[1]} positive radii "
                    f"(one per person), got shape {radii.shape}"
                )
            object.__setattr__(self, "human_radii", radii)
        if self.halfspaces is not None:
            hs = _as_array(self.halfspaces, "MPCContext.halfspaces")
            if hs.ndim != 3 or hs.shape[2] != 3:
                raise SolverError(
                    "MPCContext.halfspaces must have shape (N + 1, H, 3) with rows "
                    f"[a_x, a_y, b]; got {hs.shape}"
                )
            object.__setattr__(self, "halfspaces", hs)
        if self.path is not None:
            path = _as_array(self.path, "MPCContext.path", position=True)
            if path.ndim != 2 or path.shape[1] != 2 or path.shape[0] < 2:
                raise SolverError(
                    f"MPCContext.path must be a polyline of shape (P, 2), P >= 2; got {path.shape}"
                )
            object.__setattr__(self, "path", path)
        if self.followed is not None:
            index = self.followed
            if (
                isinstance(index, bool)
                or not isinstance(index, (int, np.integer))
                or not 0 <= int(index) < humans.shape[1]
            ):
                raise SolverError(
                    f"MPCContext.followed must be the index of one of the {humans.shape[1]} "
                    f"people, or None; got {index!r}"
                )
            object.__setattr__(self, "followed", int(index))
        if self.goal is not None:
            goal = _as_array(self.goal, "MPCContext.goal", position=True).reshape(-1)
            if goal.shape != (2,):
                raise SolverError(f"MPCContext.goal must be (x, y), got {self.goal!r}")
            object.__setattr__(self, "goal", (float(goal[0]), float(goal[1])))

    @classmethod
    def empty(cls, horizon: int, *, goal: tuple[float, float] | None = None) -> MPCContext:
        """A context with nobody around, no obstacles and no path (optionally a goal)."""
        return cls(humans=np.zeros((horizon + 1, 0, 2)), goal=goal)
