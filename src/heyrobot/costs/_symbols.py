"""What cost terms may refer to: state, inputs, the per-stage context and derived helpers."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np

from heyrobot._typing import FloatArray
from heyrobot._validate import is_int
from heyrobot.costs._expr import PER_HUMAN_NAMES
from heyrobot.costs._limits import CostLimits
from heyrobot.errors import CostSpecError

__all__ = [
    "DIST_SMOOTHING",
    "FOLLOWED_NAMES",
    "HELPER_NAMES",
    "INPUT_NAMES",
    "STATE_NAMES",
    "ContextLayout",
    "SymbolInfo",
    "build_symbols",
    "symbol_reference",
]


STATE_NAMES: tuple[str, ...] = ("x", "y", "theta", "v")
"""State symbols, in state-vector order."""
INPUT_NAMES: tuple[str, ...] = ("a", "omega")
"""Input symbols, in input-vector order."""

FOLLOWED_NAMES: tuple[str, ...] = ("followed_x", "followed_y", "followed_active")
"""Context entries of the followed person (the last three of the context vector)."""

DIST_SMOOTHING = 1e-6
"""``eps`` [m^2] of the smoothed distances ``sqrt(d^2 + eps)`` (finite gradient at 0)."""


@dataclass(frozen=True, kw_only=True)
class ContextLayout:
    """The per-stage context vector, the same layout at every stage.

    The order is ``path_x, path_y, path_heading, goal_x, goal_y`` followed by, for every human
    slot ``i``, ``human_x_i, human_y_i, human_active_i``, and last ``followed_x, followed_y,
    followed_active``: the person being followed (chosen once by the navigator and kept;
    inactive when nobody is followed).
    """

    n_humans: int = 6
    """Number of human slots K."""
    parked_position: float = 1000.0
    """Coordinate [m] written for both x and y of an inactive human slot."""
    names: tuple[str, ...] = field(init=False)
    """Entry names, in vector order."""
    size: int = field(init=False)
    """Length of the context vector."""

    def __post_init__(self) -> None:
        if not is_int(self.n_humans):
            raise CostSpecError(f"n_humans must be an integer, got {self.n_humans!r}")
        if not 0 <= self.n_humans <= 64:
            raise CostSpecError(f"n_humans must be between 0 and 64, got {self.n_humans}")
        names = ["path_x", "path_y", "path_heading", "goal_x", "goal_y"]
        for i in range(self.n_humans):
            names += [f"human_x_{i}", f"human_y_{i}", f"human_active_{i}"]
        names += list(FOLLOWED_NAMES)
        object.__setattr__(self, "names", tuple(names))
        object.__setattr__(self, "size", len(names))
        object.__setattr__(self, "_index", {name: i for i, name in enumerate(names)})

    def index(self, name: str) -> int:
        """Position of the entry ``name`` in the context vector.

        Args:
            name: A context entry, e.g. ``"goal_x"`` or ``"human_active_2"``.

        Raises:
            CostSpecError: If there is no such entry.
        """
        index: dict[str, int] = getattr(self, "_index")  # noqa: B009 - set in __post_init__
        try:
            return index[name]
        except (KeyError, TypeError):
            raise CostSpecError(
                f"no context entry {name!r}; entries are {', '.join(self.names[:8])}, ..."
            ) from None

    def pack(
        self,
        *,
        path_point: tuple[float, float, float] | None = None,
        goal: tuple[float, float] | None = None,
        humans: Any = None,
        followed: tuple[float, float] | None = None,
    ) -> FloatArray:
        """Build one stage's context vector.

        Args:
            path_point: Reference path point ``(x, y, heading)`` for the stage; zeros if absent.
            goal: Goal position ``(x, y)``; zeros if absent.
            humans: Positions of the humans at the stage, shape ``(n, 2)`` with
                ``n <= n_humans``; the remaining slots are inactive (and parked far away).
            followed: Position of the followed person at the stage; inactive (parked) if
                absent.

        Returns:
            The context vector, shape ``(size,)``.

        Raises:
            CostSpecError: For wrong shapes, too many humans or non-finite values.
        """
        ctx = np.zeros(self.size)
        if path_point is not None:
            ctx[0:3] = _finite(path_point, 3, "path_point")
        if goal is not None:
            ctx[3:5] = _finite(goal, 2, "goal")
        positions = np.zeros((0, 2)) if humans is None else np.asarray(humans, dtype=float)
        if positions.size == 0:
            positions = positions.reshape(0, 2)
        if positions.ndim != 2 or positions.shape[1] != 2:
            raise CostSpecError(f"humans must have shape (n, 2), got {positions.shape}")
        if positions.shape[0] > self.n_humans:
            raise CostSpecError(
                f"{positions.shape[0]} humans given but the layout has {self.n_humans} slots: "
                "pass the closest ones only"
            )
        if not np.all(np.isfinite(positions)):
            raise CostSpecError("human positions must be finite")
        for i in range(self.n_humans):
            base = 5 + 3 * i
            if i < positions.shape[0]:
                ctx[base : base + 2] = positions[i]
                ctx[base + 2] = 1.0
            else:
                ctx[base : base + 2] = self.parked_position
                ctx[base + 2] = 0.0
        end = self.size - len(FOLLOWED_NAMES)
        if followed is not None:
            ctx[end : end + 2] = _finite(followed, 2, "followed")
            ctx[end + 2] = 1.0
        else:
            ctx[end : end + 2] = self.parked_position
        return ctx


def _finite(values: object, n: int, what: str) -> FloatArray:
    try:
        array = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise CostSpecError(f"{what} must be {n} numbers, got {values!r}") from None
    if array.shape != (n,) or not np.all(np.isfinite(array)):
        raise CostSpecError(f"{what} must be {n} finite numbers, got {values!r}")
    return array


SymbolGroup = Literal["state", "input", "context", "helper", "parameter"]


@dataclass(frozen=True, kw_only=True)
class SymbolInfo:
    """Documentation of one symbol a cost term may use."""

    name: str
    """The name used in expressions."""
    group: SymbolGroup
    """Where the value comes from."""
    unit: str
    """Physical unit."""
    description: str
    """What the symbol is."""


def symbol_reference(n_humans: int = 6) -> tuple[SymbolInfo, ...]:
    """Documentation of every symbol of the cost language, for people and prompts.

    Human slots are listed once with ``<i>`` standing for ``0 .. n_humans - 1``.

    Args:
        n_humans: Number of human slots K.
    """
    last = max(n_humans - 1, 0)
    rows: list[tuple[str, SymbolGroup, str, str]] = [
        ("x", "state", "m", "robot position x"),
        ("y", "state", "m", "robot position y"),
        ("theta", "state", "rad", "robot heading, counter-clockwise from the x axis"),
        ("v", "state", "m/s", "robot forward speed"),
        ("a", "input", "m/s^2", "linear acceleration command"),
        ("omega", "input", "rad/s", "angular speed command"),
        ("path_x", "context", "m", "x of the reference path point for this stage"),
        ("path_y", "context", "m", "y of the reference path point for this stage"),
        ("path_heading", "context", "rad", "direction of the reference path at that point"),
        ("goal_x", "context", "m", "goal position x"),
        ("goal_y", "context", "m", "goal position y"),
        ("human_x_<i>", "context", "m", f"predicted x of human slot i = 0..{last}"),
        ("human_y_<i>", "context", "m", f"predicted y of human slot i = 0..{last}"),
        ("human_active_<i>", "context", "-", "1 if slot i holds a tracked human, else 0"),
        (
            "followed_x",
            "context",
            "m",
            "predicted x of the person being followed (chosen once when a following "
            "behaviour starts, kept while tracked)",
        ),
        ("followed_y", "context", "m", "predicted y of the person being followed"),
        ("followed_active", "context", "-", "1 while a person is being followed, else 0"),
        ("contour_error", "helper", "m", "signed lateral distance to the reference path"),
        ("lag_error", "helper", "m", "signed distance along the path to the reference point"),
        ("goal_dx", "helper", "m", "goal_x - x"),
        ("goal_dy", "helper", "m", "goal_y - y"),
        ("goal_dist_sq", "helper", "m^2", "squared distance to the goal"),
        ("goal_dist", "helper", "m", "distance to the goal (smooth at 0)"),
        ("any_human_active", "helper", "-", "1 if at least one human slot is active, else 0"),
        ("closest_human_dx", "helper", "m", "x of the closest active human minus x"),
        ("closest_human_dy", "helper", "m", "y of the closest active human minus y"),
        ("closest_human_dist_sq", "helper", "m^2", "squared distance to the closest human"),
        ("closest_human_dist", "helper", "m", "distance to the closest human (smooth at 0)"),
        (
            "closest_human_gap",
            "helper",
            "m",
            "free space between the robot and the closest human: closest_human_dist minus "
            "both radii (negative when the discs overlap)",
        ),
        (
            "human_dx",
            "helper",
            "m",
            "inside sum_humans(...) only: x of each tracked person in turn minus x",
        ),
        ("human_dy", "helper", "m", "inside sum_humans(...) only: that person's y minus y"),
        (
            "human_dist",
            "helper",
            "m",
            "inside sum_humans(...) only: distance to that person (smooth at 0)",
        ),
        (
            "human_gap",
            "helper",
            "m",
            "inside sum_humans(...) only: free space between the robot and that person "
            "(like closest_human_gap)",
        ),
        ("followed_dx", "helper", "m", "x of the followed person minus x"),
        ("followed_dy", "helper", "m", "y of the followed person minus y"),
        ("followed_dist_sq", "helper", "m^2", "squared distance to the followed person"),
        ("followed_dist", "helper", "m", "distance to the followed person (smooth at 0)"),
        (
            "followed_gap",
            "helper",
            "m",
            "free space between the robot and the followed person (like closest_human_gap)",
        ),
    ]
    return tuple(SymbolInfo(name=n, group=g, unit=u, description=d) for n, g, u, d in rows)


HELPER_NAMES: tuple[str, ...] = (
    "contour_error",
    "lag_error",
    "goal_dx",
    "goal_dy",
    "goal_dist_sq",
    "goal_dist",
    "any_human_active",
    "closest_human_dx",
    "closest_human_dy",
    "closest_human_dist_sq",
    "closest_human_dist",
    "closest_human_gap",
    "followed_dx",
    "followed_dy",
    "followed_dist_sq",
    "followed_dist",
    "followed_gap",
)
"""Derived helper symbols, computed inside the cost from the state and the context."""


@functools.lru_cache(maxsize=64)
def _helpers(n_humans: int, absent: float, clearance: float) -> Any:
    """A CasADi function ``(x[4], ctx) -> helpers`` (built once per configuration): the
    :data:`HELPER_NAMES`, then each slot's :data:`PER_HUMAN_NAMES` values, slot by slot."""
    layout = ContextLayout(n_humans=n_humans)
    x = ca.SX.sym("x", 4)
    ctx = ca.SX.sym("ctx", layout.size)
    px, py, heading = ctx[0], ctx[1], ctx[2]
    ex, ey = x[0] - px, x[1] - py
    goal_dx, goal_dy = ctx[3] - x[0], ctx[4] - x[1]
    goal_d2 = goal_dx**2 + goal_dy**2

    def dist_gap(d2: Any) -> list[Any]:
        """Smoothed distance and free space (distance less the clearance) from ``d2``."""
        dist = ca.sqrt(d2 + DIST_SMOOTHING)
        return [dist, dist - clearance]

    found: Any = ca.SX(0.0)
    best_dx: Any = ca.SX(absent)
    best_dy: Any = ca.SX(0.0)
    best_d2: Any = ca.SX(absent * absent)
    per_human: list[Any] = []  # each slot's dx, dy, dist, gap (PER_HUMAN_NAMES)
    for i in range(n_humans):
        base = 5 + 3 * i
        dx = ctx[base] - x[0]
        dy = ctx[base + 1] - x[1]
        d2 = dx * dx + dy * dy
        active = ctx[base + 2] > 0.5
        take = ca.logic_and(active, ca.logic_or(found < 0.5, d2 < best_d2))
        best_dx = ca.if_else(take, dx, best_dx)
        best_dy = ca.if_else(take, dy, best_dy)
        best_d2 = ca.if_else(take, d2, best_d2)
        found = ca.if_else(active, 1.0, found)
        per_human += [dx, dy, *dist_gap(d2)]
    end = layout.size - len(FOLLOWED_NAMES)
    followed = ctx[end + 2] > 0.5
    f_dx = ca.if_else(followed, ctx[end] - x[0], absent)
    f_dy = ca.if_else(followed, ctx[end + 1] - x[1], 0.0)
    f_d2 = f_dx * f_dx + f_dy * f_dy
    outputs = [
        ca.sin(heading) * ex - ca.cos(heading) * ey,
        -ca.cos(heading) * ex - ca.sin(heading) * ey,
        goal_dx,
        goal_dy,
        goal_d2,
        ca.sqrt(goal_d2 + DIST_SMOOTHING),
        found,
        best_dx,
        best_dy,
        best_d2,
        *dist_gap(best_d2),
        f_dx,
        f_dy,
        f_d2,
        *dist_gap(f_d2),
    ]
    return ca.Function("cost_helpers", [x, ctx], [ca.vertcat(*outputs, *per_human)])


def build_symbols(
    x: Any, u: Any, ctx: Any, layout: ContextLayout, limits: CostLimits
) -> dict[str, Any]:
    """The symbol table for state ``x`` (4), input ``u`` (2) and context ``ctx``.

    The closest human is selected among the active slots with a chain of ``if_else``. With
    no active human, the closest-human helpers are constants: ``dx`` is
    ``limits.absent_human_distance``, ``dy`` is 0, so they exert no pull; so are the
    followed-person helpers while nobody is followed.
    """
    table: dict[str, Any] = {}
    table.update(zip(STATE_NAMES, ca.vertsplit(x), strict=True))
    table.update(zip(INPUT_NAMES, ca.vertsplit(u), strict=True))
    table.update(zip(layout.names, ca.vertsplit(ctx), strict=True))
    helpers = _helpers(
        layout.n_humans, float(limits.absent_human_distance), float(limits.clearance)
    )(x, ctx)
    per_human = [f"{name}_{i}" for i in range(layout.n_humans) for name in PER_HUMAN_NAMES]
    table.update(zip((*HELPER_NAMES, *per_human), ca.vertsplit(helpers), strict=True))
    return table
