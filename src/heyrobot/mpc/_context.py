"""What the MPC is told about the world at one tick."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heyrobot.errors import SolverError

__all__ = ["MPCContext"]

FloatArray = NDArray[np.float64]


def _as_array(value: object, what: str) -> FloatArray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SolverError(f"{what} must be a numeric array: {exc}") from exc
    if not np.all(np.isfinite(array)):
        raise SolverError(f"{what} must be finite (no NaN or inf)")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, kw_only=True)
class MPCContext:
    """Per-tick environment of the MPC: predicted people, corridor, path and goal.

    Shapes are checked here; that they match the solver's horizon and slot counts is checked
    by :meth:`~heyrobot.mpc.MPCSolver.solve`. More people than the solver has slots is
    allowed: the solver keeps the ``n_humans`` people closest to the robot at stage 0.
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

    def __post_init__(self) -> None:
        humans = _as_array(self.humans, "MPCContext.humans")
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
            path = _as_array(self.path, "MPCContext.path")
            if path.ndim != 2 or path.shape[1] != 2 or path.shape[0] < 2:
                raise SolverError(
                    f"MPCContext.path must be a polyline of shape (P, 2), P >= 2; got {path.shape}"
                )
            object.__setattr__(self, "path", path)
        if self.goal is not None:
            goal = _as_array(self.goal, "MPCContext.goal").reshape(-1)
            if goal.shape != (2,):
                raise SolverError(f"MPCContext.goal must be (x, y), got {self.goal!r}")
            object.__setattr__(self, "goal", (float(goal[0]), float(goal[1])))

    @classmethod
    def empty(cls, horizon: int, *, goal: tuple[float, float] | None = None) -> MPCContext:
        """A context with nobody around, no obstacles and no path (optionally a goal)."""
        return cls(humans=np.zeros((horizon + 1, 0, 2)), goal=goal)
