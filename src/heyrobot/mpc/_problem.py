"""Transcription of the MPC problem with CasADi Opti (direct multiple shooting).

The decision variables are declared stage by stage (``x0, u0, x1, u1, ..., xN``) and the
constraints are added in stage order (gap-closing constraint, then the stage's own
constraints), the layout fatrop's and hpipm's structure detection need. Every quantity that
changes per tick or per query lives in one parameter vector whose layout is
:class:`ParameterLayout`; the problem is turned into plain CasADi Functions with
``nlpsol`` directly from Opti's variables, parameters, objective and constraints, so a tick
calls the solver through a zero-copy buffer with no Opti (or wrapper) overhead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from heyrobot.costs import CompiledCost
from heyrobot.dynamics import UnicycleModel
from heyrobot.errors import SolverError
from heyrobot.mpc._config import MPCConfig, SolverName
from heyrobot.mpc._path import SEGMENT_WIDTH

__all__ = ["NU", "NX", "CompiledProblem", "ParameterLayout", "build_problem"]

NX = 5
"""States of the transcription: the unicycle ``(x, y, theta, v)`` plus the progress ``s``."""
NU = 2
"""Inputs ``(a, omega)``."""


@dataclass(frozen=True)
class ParameterLayout:
    """Where each quantity sits in the parameter vector of the compiled problem."""

    horizon: int
    n_humans: int
    n_halfspaces: int
    n_weights: int
    n_params: int

    @property
    def x0(self) -> slice:
        """Initial state ``(x, y, theta, v, s)``."""
        return slice(0, NX)

    @property
    def goal(self) -> slice:
        """Goal position."""
        return slice(NX, NX + 2)

    @property
    def weights(self) -> slice:
        """Cost weights, ordered like ``CompiledCost.term_names``."""
        return slice(NX + 2, NX + 2 + self.n_weights)

    @property
    def params(self) -> slice:
        """Tunable cost parameters, ordered like ``CompiledCost.param_names``."""
        start = NX + 2 + self.n_weights
        return slice(start, start + self.n_params)

    @property
    def stages_start(self) -> int:
        """Offset of the first per-stage block."""
        return NX + 2 + self.n_weights + self.n_params

    @property
    def stride(self) -> int:
        """Length of one per-stage block."""
        return 4 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH

    # Columns inside one per-stage block.
    @property
    def human_xy(self) -> slice:
        """Human positions ``x_0, y_0, x_1, y_1, ...``."""
        return slice(0, 2 * self.n_humans)

    @property
    def human_inv_r2(self) -> slice:
        """``1 / r^2`` per human slot (``r`` = robot + human radius + margin)."""
        return slice(2 * self.n_humans, 3 * self.n_humans)

    @property
    def human_active(self) -> slice:
        """1.0 for a real person, 0.0 for a parked slot."""
        return slice(3 * self.n_humans, 4 * self.n_humans)

    @property
    def halfspaces(self) -> slice:
        """Rows ``a_x, a_y, b'`` meaning ``a . p <= b'`` (robot radius already subtracted)."""
        return slice(4 * self.n_humans, 4 * self.n_humans + 3 * self.n_halfspaces)

    @property
    def segment(self) -> slice:
        """Path segment ``q_x, q_y, t_x, t_y, heading``."""
        start = 4 * self.n_humans + 3 * self.n_halfspaces
        return slice(start, start + SEGMENT_WIDTH)

    @property
    def size(self) -> int:
        """Length of the whole parameter vector."""
        return self.stages_start + (self.horizon + 1) * self.stride

    @property
    def n_z(self) -> int:
        """Length of the stage-ordered decision vector ``x0, u0, ..., xN``."""
        return (self.horizon + 1) * NX + self.horizon * NU


def _extended_dynamics(model: UnicycleModel, dt: float) -> ca.Function:
    """RK4 step of the unicycle with the progress ``s' = v`` appended (exact for RK4)."""
    f = model.discrete(dt)
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    s_next = x[4] + dt * x[3] + 0.5 * dt * dt * u[0]
    return ca.Function("F", [x, u], [ca.vertcat(f(x[:4], u), s_next)], ["x", "u"], ["x_next"])


def _solver_options(config: MPCConfig, name: SolverName) -> tuple[str, dict[str, Any]]:
    common: dict[str, Any] = {"expand": True, "print_time": False, "error_on_fail": False}
    if name == "fatrop":
        return "fatrop", {
            **common,
            "structure_detection": "auto",
            "debug": False,
            "fatrop": {
                "print_level": 0,
                "tol": config.tol,
                "max_iter": config.max_iter,
                "mu_init": 1e-2,
            },
        }
    if name == "ipopt":
        return "ipopt", {
            **common,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "tol": config.tol,
                "max_iter": config.max_iter,
                "warm_start_init_point": "yes",
                "mu_init": 1e-2,
            },
        }
    return "sqpmethod", {
        **common,
        "qpsol": "hpipm",
        "max_iter": config.rti_iterations,
        "max_iter_ls": 0,
        "hessian_approximation": "exact",
        "convexify_strategy": "regularize",
        "convexify_margin": 1e-6,
        "tol_pr": 1e-6,
        "tol_du": 1e-6,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "qpsol_options": {
            "inf": 1e6,
            "print_time": False,
            "error_on_fail": False,
            "hpipm": {"mode": "speed", "iter_max": config.qp_max_iter},
        },
    }


@dataclass(frozen=True, eq=False)
class CompiledProblem:
    """The transcribed problem: one NLP solver Function per solver name, plus its bounds.

    Each solver has CasADi's nlpsol signature ``(x0, p, lbx, ubx, lbg, ubg, lam_x0,
    lam_g0) -> (x, f, g, lam_x, lam_g, lam_p)`` with ``x`` the stage-ordered decision vector
    ``x0, u0, ..., xN``.
    """

    layout: ParameterLayout
    """Layout of the parameter vector ``p``."""
    solvers: dict[str, ca.Function]
    """NLP solver per solver name."""
    lbg: NDArray[np.float64]
    """Lower bounds of the constraints (constant)."""
    ubg: NDArray[np.float64]
    """Upper bounds of the constraints (constant)."""
    collision_rows: NDArray[np.intp]
    """Rows of ``g`` holding collision constraints (``g <= 0`` when clear)."""
    gap_rows: NDArray[np.intp]
    """Rows of ``g`` holding dynamics defects (``g == 0`` when consistent)."""


def build_problem(
    config: MPCConfig, cost: CompiledCost, solvers: tuple[SolverName, ...]
) -> CompiledProblem:
    """Transcribe the MPC problem with Opti and build one NLP solver per requested name.

    Raises:
        SolverError: If the cost asks for a context field the MPC does not provide, or a
            solver cannot be constructed.
    """
    n = config.horizon
    k_h = config.n_humans
    n_hs = config.n_halfspaces
    layout = ParameterLayout(
        horizon=n,
        n_humans=k_h,
        n_halfspaces=n_hs,
        n_weights=len(cost.term_names),
        n_params=len(cost.param_names),
    )
    if cost.layout.n_humans != k_h:
        raise SolverError(
            f"the cost was compiled for {cost.layout.n_humans} human slots but the MPC has "
            f"{k_h}; compile it with n_humans={k_h}"
        )
    model = UnicycleModel(limits=config.limits)
    dyn = _extended_dynamics(model, config.dt)
    lim = config.limits
    u_low = ca.DM([lim.a_min, -lim.omega_max])
    u_high = ca.DM([lim.a_max, lim.omega_max])

    opti = ca.Opti()
    xs: list[Any] = []
    us: list[Any] = []
    for k in range(n + 1):
        xs.append(opti.variable(NX))
        if k < n:
            us.append(opti.variable(NU))
    p = opti.parameter(layout.size)
    x_init = p[layout.x0]
    goal = p[layout.goal]
    w = p[layout.weights]
    theta = p[layout.params]

    def stage(k: int, cols: slice) -> Any:
        start = layout.stages_start + k * layout.stride
        return p[start + cols.start : start + cols.stop]

    # ---- cost -------------------------------------------------------------------------
    total = 0
    for k in range(n + 1):
        x = xs[k]
        u = us[k] if k < n else ca.DM.zeros(NU)
        seg = stage(k, layout.segment)
        fields: dict[str, Any] = {
            "path_x": seg[0] + seg[2] * x[4],
            "path_y": seg[1] + seg[3] * x[4],
            "path_heading": seg[4],
            "goal_x": goal[0],
            "goal_y": goal[1],
        }
        hxy = stage(k, layout.human_xy)
        act = stage(k, layout.human_active)
        for i in range(k_h):
            fields[f"human_x_{i}"] = hxy[2 * i]
            fields[f"human_y_{i}"] = hxy[2 * i + 1]
            fields[f"human_active_{i}"] = act[i]
        missing = [name for name in cost.layout.names if name not in fields]
        if missing:
            raise SolverError(
                f"the cost needs context fields the MPC does not provide: {missing}; "
                f"available: {sorted(fields)}"
            )
        ctx = ca.vertcat(*[fields[name] for name in cost.layout.names])
        total = total + cost.stage_cost(x[:4], u, ctx, w, theta)
    opti.minimize(total)

    # ---- constraints, in stage order --------------------------------------------------
    rows = 0
    collision_rows: list[int] = []
    gap_rows: list[int] = []

    def add(constraint: Any, size: int, group: list[int] | None = None) -> None:
        nonlocal rows
        opti.subject_to(constraint)
        if group is not None:
            group.extend(range(rows, rows + size))
        rows += size

    def path_constraints(k: int) -> None:
        x = xs[k]
        add(opti.bounded(lim.v_min, x[3], lim.v_max), 1)
        if k_h > 0:
            hxy = ca.reshape(stage(k, layout.human_xy), 2, k_h)
            inv_r2 = stage(k, layout.human_inv_r2)
            d = ca.repmat(x[:2], 1, k_h) - hxy
            add(1 - ca.sum1(d * d).T * inv_r2 <= 0, k_h, collision_rows)
        if n_hs > 0:
            hs = ca.reshape(stage(k, layout.halfspaces), 3, n_hs)
            add((hs[0, :] * x[0] + hs[1, :] * x[1] - hs[2, :]).T <= 0, n_hs, collision_rows)

    for k in range(n):
        add(xs[k + 1] - dyn(xs[k], us[k]) == 0, NX, gap_rows)
        if k == 0:
            add(xs[0] - x_init == 0, NX)
        else:
            path_constraints(k)
        add(opti.bounded(u_low, us[k], u_high), NU)
    path_constraints(n)

    if opti.ng != rows:  # pragma: no cover - internal invariant
        raise SolverError(f"internal error: expected {rows} constraint rows, Opti has {opti.ng}")
    lbg = np.asarray(ca.evalf(opti.lbg), dtype=float).reshape(-1)
    ubg = np.asarray(ca.evalf(opti.ubg), dtype=float).reshape(-1)
    nlp = {"x": opti.x, "p": opti.p, "f": opti.f, "g": opti.g}
    built: dict[str, ca.Function] = {}
    for name in dict.fromkeys(solvers):
        plugin, options = _solver_options(config, name)
        options["equality"] = [bool(lo == hi) for lo, hi in zip(lbg, ubg, strict=True)]
        try:
            built[name] = ca.nlpsol(f"mpc_{name}", plugin, nlp, options)
        except RuntimeError as exc:
            raise SolverError(f"could not build the {name} solver: {exc}") from exc
    return CompiledProblem(
        layout=layout,
        solvers=built,
        lbg=lbg,
        ubg=ubg,
        collision_rows=np.array(collision_rows, dtype=np.intp),
        gap_rows=np.array(gap_rows, dtype=np.intp),
    )
