"""Transcription of the MPC problem with CasADi Opti (direct multiple shooting).

The decision variables are declared stage by stage (``x0, u0, x1, u1, ..., xN``) and the
constraints are one vector in stage order (gap-closing rows, then the stage's own rows), the
layout fatrop's and hpipm's structure detection need; speed and input bounds are bounds on
the variables. The stage cost, the dynamics and the stage constraints are CasADi Functions
mapped over the horizon. Every quantity that changes per tick or per query lives in one
parameter vector whose layout is :class:`ParameterLayout`.

The solvers are ``nlpsol`` instances built directly from the problem (no ``Opti.solve`` or
``Opti.to_function`` wrapper), so a tick calls them through a zero-copy buffer: the RTI
solver from the same problem assembled in SX with structured derivatives
(:mod:`heyrobot.mpc._derivatives`), fatrop or ipopt from Opti's MX problem (as a fallback:
cheap to build) or from the SX problem (as the primary solver: fast to evaluate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from heyrobot.costs import CompiledCost
from heyrobot.dynamics import UnicycleModel
from heyrobot.errors import SolverError
from heyrobot.mpc._config import MPCConfig, NLPSolverName
from heyrobot.mpc._derivatives import ConstraintRows, structured_derivatives
from heyrobot.mpc._path import SEGMENT_WIDTH
from heyrobot.mpc._safety import SPEED_SMOOTHING, human_row

__all__ = [
    "NO_ARRIVAL",
    "NU",
    "NX",
    "YIELD_MARGIN",
    "CompiledProblem",
    "ParameterLayout",
    "build_problem",
]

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
        return 9 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH + 5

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
    def followed(self) -> slice:
        """The followed person: ``x, y, active`` (1.0 while someone is followed)."""
        start = 4 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH
        return slice(start, start + 3)

    @property
    def human_axis(self) -> slice:
        """Direction of each person's predicted motion ``e_x0, e_y0, e_x1, ...`` (a unit
        vector; ``(1, 0)`` for someone standing or a parked slot)."""
        start = 4 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH + 3
        return slice(start, start + 2 * self.n_humans)

    @property
    def human_lateral(self) -> slice:
        """Share of the speed-dependent clearance kept across each person's direction of
        motion (1 for someone standing, see :func:`~heyrobot.mpc._safety.lateral_share`)."""
        start = 6 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH + 3
        return slice(start, start + self.n_humans)

    @property
    def human_ahead(self) -> slice:
        """Share of the speed-dependent clearance kept in front of each person (1 for
        someone standing, see :func:`~heyrobot.mpc._safety.deviation_shares`)."""
        start = 8 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH + 5
        return slice(start, start + self.n_humans)

    @property
    def human_yield(self) -> slice:
        """1.0 where the robot's rest point must keep out of the person's predicted path
        (read at the last stage only, see :func:`_terminal_constraints`)."""
        start = 7 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH + 3
        return slice(start, start + self.n_humans)

    @property
    def arrive(self) -> int:
        """Progress [m] along the path at which the robot is to stand (its end, with a goal;
        :data:`NO_ARRIVAL` otherwise): the reference speed tapers to what it can stop from
        in the distance left (see :func:`arrival_speed`)."""
        return 8 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH + 3

    @property
    def arrive_goal(self) -> int:
        """1.0 for a goal without a path: the reference speed tapers with the distance to
        the goal ahead along the robot's heading (behind it: backwards)."""
        return 8 * self.n_humans + 3 * self.n_halfspaces + SEGMENT_WIDTH + 4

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


def _stage_constraints(config: MPCConfig, layout: ParameterLayout) -> ca.Function:
    """A stage's own constraints ``(x, stage_column) -> c``.

    Rows: :func:`human_row` per human slot (the clearance grows by ``m(v) =
    config.stop_clearance(|v|)``, ``|v|`` smoothed at 0, along the person's predicted motion
    and by a share of it across) and ``a_j . p - b_j`` per halfspace (both ``<= 0`` when
    clear).
    """
    k_h, n_hs = config.n_humans, config.n_halfspaces
    x = ca.SX.sym("x", NX)
    col = ca.SX.sym("stage", layout.stride)
    hxy = col[layout.human_xy]
    inv_r2 = col[layout.human_inv_r2]
    axis = col[layout.human_axis]
    lateral = col[layout.human_lateral]
    ahead = col[layout.human_ahead]
    hs = col[layout.halfspaces]
    rows: list[Any] = []
    c1, c2 = config.stop_clearance_coefficients
    speed = ca.sqrt(x[3] * x[3] + SPEED_SMOOTHING**2) - SPEED_SMOOTHING
    grow = c1 * speed + c2 * speed * speed
    for i in range(k_h):
        dx = x[0] - hxy[2 * i]
        dy = x[1] - hxy[2 * i + 1]
        if c1 > 0.0 or c2 > 0.0:
            pair = (axis[2 * i], axis[2 * i + 1])
            shares = (lateral[i], ahead[i])
            rows.append(human_row(dx, dy, pair, shares, inv_r2[i], grow))
        else:
            rows.append(1 - (dx * dx + dy * dy) * inv_r2[i])
    for j in range(n_hs):
        rows.append(hs[3 * j] * x[0] + hs[3 * j + 1] * x[1] - hs[3 * j + 2])
    out = ca.vertcat(*rows) if rows else ca.SX(0, 1)
    return ca.Function("stage_constraints", [x, col], [out], ["x", "stage"], ["c"])


STOP_POINTS = 3
"""Points of the stop from the last stage checked by the terminal constraints (at a third,
two thirds and the end of the stopping time)."""


def _terminal_constraints(config: MPCConfig, layout: ParameterLayout) -> ca.Function:
    """The terminal constraints ``(x_N, stage_{N-1}, stage_N) -> c``: a stop is possible.

    From the last state the robot brakes straight at full deceleration (``a_min`` forwards,
    ``a_max`` reversing) to rest; the stop must be clear, under the predictions extrapolated
    at the people's last predicted velocity, at :data:`STOP_POINTS` points of it: one row
    per point and person, ``(1 + m(v_j) / r_j)^2 - |q_j - o_j|^2 / r_j^2`` (``v_j`` the
    speed at the point, ``r_j`` the stage-N radius inflated by the chord from the previous
    point), and one per halfspace of stage N for the stop point (the free space is convex
    and holds the last stage, so it holds the whole stop). With the plan itself, every plan
    is a collision-free way to rest (passive motion safety, see docs/safety.md).
    """
    k_h, n_hs = config.n_humans, config.n_halfspaces
    lim = config.limits
    x = ca.SX.sym("x", NX)
    prev = ca.SX.sym("stage_prev", layout.stride)
    col = ca.SX.sym("stage", layout.stride)
    v, th = x[3], x[2]
    speed = ca.sqrt(v * v + SPEED_SMOOTHING**2) - SPEED_SMOOTHING
    brake = -lim.a_min if lim.v_min >= 0.0 else ca.if_else(v >= 0, -lim.a_min, lim.a_max)
    tau = speed / brake  # stopping time
    travel = v * speed / (2 * brake)  # signed stopping distance
    hxy = col[layout.human_xy]
    hxy_prev = prev[layout.human_xy]
    inv_r2 = col[layout.human_inv_r2]
    axis = col[layout.human_axis]
    lateral = col[layout.human_lateral]
    ahead = col[layout.human_ahead]
    hs = col[layout.halfspaces]
    c1, c2 = config.stop_clearance_coefficients
    rows: list[Any] = []
    last_f = 0.0
    for j in range(1, STOP_POINTS + 1):
        f = j / STOP_POINTS
        along = 2.0 * (f - 0.5 * f * f)  # fraction of the stopping distance at time f * tau
        step_frac = along - 2.0 * (last_f - 0.5 * last_f * last_f)
        qx = x[0] + along * travel * ca.cos(th)
        qy = x[1] + along * travel * ca.sin(th)
        v_j = speed * (1.0 - f)
        for i in range(k_h):
            ox, oy = hxy[2 * i], hxy[2 * i + 1]
            ux = (ox - hxy_prev[2 * i]) / config.dt
            uy = (oy - hxy_prev[2 * i + 1]) / config.dt
            u = ca.sqrt(ux * ux + uy * uy + 1e-8)
            chord = step_frac * speed * speed / (2 * brake) + u * tau * (f - last_f)
            q2 = 1.0 / (1.0 / inv_r2[i] + 0.25 * chord * chord)
            dx = qx - (ox + ux * tau * f)
            dy = qy - (oy + uy * tau * f)
            grow = c1 * v_j + c2 * v_j * v_j
            if c1 > 0.0 or c2 > 0.0:
                pair = (axis[2 * i], axis[2 * i + 1])
                rows.append(human_row(dx, dy, pair, (lateral[i], ahead[i]), q2, grow))
            else:
                rows.append(1 - (dx * dx + dy * dy) * q2)
        if j == STOP_POINTS:
            # Stage N's free space is convex and holds p_N: if it holds the stop point, it
            # holds the whole straight stop (intermediate points would only add rows that
            # are nearly parallel, which the QP solver handles badly).
            for h in range(n_hs):
                rows.append(hs[3 * h] * qx + hs[3 * h + 1] * qy - hs[3 * h + 2])
            if config.yield_time > 0.0:
                rows.extend(_yield_rows(config, layout, qx, qy, tau, prev, col))
        last_f = f
    out = ca.vertcat(*rows) if rows else ca.SX(0, 1)
    return ca.Function(
        "terminal_constraints", [x, prev, col], [out], ["x", "stage_prev", "stage"], ["c"]
    )


YIELD_POINTS = 6
"""Points of a person's predicted path after the robot's rest that the rest point must keep
out of (spread over ``MPCConfig.yield_time``)."""
YIELD_MARGIN = 0.1
"""Free space [m] the rest point keeps from a person's predicted path, besides the contact
distance: room to pass, not a brush."""


def _yield_rows(
    config: MPCConfig,
    layout: ParameterLayout,
    qx: Any,
    qy: Any,
    tau: Any,
    prev: Any,
    col: Any,
) -> list[Any]:
    """Rows keeping the rest point ``(qx, qy)``, reached ``tau`` after the last stage, out
    of the path each flagged person is predicted to walk over the ``yield_time`` after it.

    One row per person and point: ``y (1 - |q - o_j|^2 / r_j^2) - (1 - y) <= 0`` with ``y``
    the person's flag (0: the row always holds), ``o_j`` the last predicted position
    extrapolated at the last predicted velocity to ``tau + j yield_time / YIELD_POINTS`` and
    ``r_j`` the stage-N radius plus :data:`YIELD_MARGIN`, inflated by the person's step
    between two points.
    """
    rows: list[Any] = []
    hxy = col[layout.human_xy]
    hxy_prev = prev[layout.human_xy]
    inv_r2 = col[layout.human_inv_r2]
    flags = col[layout.human_yield]
    spacing = config.yield_time / YIELD_POINTS
    for i in range(config.n_humans):
        ox, oy = hxy[2 * i], hxy[2 * i + 1]
        ux = (ox - hxy_prev[2 * i]) / config.dt
        uy = (oy - hxy_prev[2 * i + 1]) / config.dt
        step2 = (ux * ux + uy * uy) * spacing * spacing
        reach = ca.sqrt(1.0 / inv_r2[i]) + YIELD_MARGIN
        q2 = 1.0 / (reach * reach + 0.25 * step2)
        flag = flags[i]
        for j in range(1, YIELD_POINTS + 1):
            t = tau + j * spacing
            dx = qx - (ox + ux * t)
            dy = qy - (oy + uy * t)
            rows.append(flag * (1 - (dx * dx + dy * dy) * q2) - (1 - flag))
    return rows


ARRIVAL_SMOOTHING = 0.25
"""Distance [m] to the goal below which :func:`arrival_speed` turns from ``sqrt(2 b d)``
into a speed proportional to the distance (no hunting round the goal)."""
NO_ARRIVAL = 1e4
"""The arrival progress [m] packed without a goal: the taper never binds."""


def arrival_speed(remaining: Any, config: MPCConfig) -> Any:
    """The speed [m/s] from which the robot stops in the distance ``remaining`` to the goal
    at half its braking deceleration, ``sqrt(2 b d)`` with ``b = |a_min| / 2``, proportional
    to the distance within :data:`ARRIVAL_SMOOTHING` of it, and beyond the goal the same
    backwards (the robot backs up to it if it can reverse, else stops) (CasADi)."""
    magnitude = ca.sqrt(remaining * remaining + 1e-4)
    brake = -0.5 * config.limits.a_min
    signed = math.sqrt(2.0 * brake) * remaining / ca.sqrt(magnitude + ARRIVAL_SMOOTHING)
    return ca.fmax(signed, min(config.limits.v_min, 0.0))


def _stage_objective(
    cost: CompiledCost, layout: ParameterLayout, config: MPCConfig, *, guard: bool = False
) -> ca.Function:
    """The stage cost ``(x, u, stage_column, globals) -> l`` with its context wired up.

    ``globals`` is ``(goal_x, goal_y, weights..., params...)``. The reference path point
    comes from the progress state: ``path = q + t s`` with the stage's segment ``(q, t)``.
    With ``guard``, the custom terms are guarded for the converging solvers (see
    :func:`_guard`).

    Raises:
        SolverError: If the cost needs a context entry the MPC does not provide.
    """
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    col = ca.SX.sym("stage", layout.stride)
    glob = ca.SX.sym("globals", 2 + layout.n_weights + layout.n_params)
    seg = col[layout.segment]
    hxy = col[layout.human_xy]
    active = col[layout.human_active]
    fields: dict[str, Any] = {
        "path_x": seg[0] + seg[2] * x[4],
        "path_y": seg[1] + seg[3] * x[4],
        "path_heading": seg[4],
        "goal_x": glob[0],
        "goal_y": glob[1],
    }
    for i in range(layout.n_humans):
        fields[f"human_x_{i}"] = hxy[2 * i]
        fields[f"human_y_{i}"] = hxy[2 * i + 1]
        fields[f"human_active_{i}"] = active[i]
    followed = col[layout.followed]
    fields["followed_x"] = followed[0]
    fields["followed_y"] = followed[1]
    fields["followed_active"] = followed[2]
    missing = [name for name in cost.layout.names if name not in fields]
    if missing:
        raise SolverError(
            f"the cost needs context fields the MPC does not provide: {missing}; "
            f"available: {sorted(fields)}"
        )
    ctx = ca.vertcat(*[fields[name] for name in cost.layout.names])
    w = glob[2 : 2 + layout.n_weights]
    theta = glob[2 + layout.n_weights :]
    if "v_ref" in cost.param_names:
        # Arriving: the speed the cost tracks is at most the one the robot can still stop
        # from, comfortably, in the distance left to the goal: along the path (the progress
        # state), or, for a goal without a path, ahead along the heading (so passing or
        # circling the goal does not pay; beyond it the tracked speed backs up).
        i = cost.param_names.index("v_ref")
        flag = col[layout.arrive_goal]
        ahead = (glob[0] - x[0]) * ca.cos(x[2]) + (glob[1] - x[1]) * ca.sin(x[2])
        to_goal = flag * ahead + (1 - flag) * NO_ARRIVAL
        taper = ca.fmin(
            arrival_speed(col[layout.arrive] - x[4], config), arrival_speed(to_goal, config)
        )
        tracked = ca.fmin(theta[i], taper)
        theta = ca.vertcat(*[tracked if j == i else theta[j] for j in range(layout.n_params)])
    if guard:
        value = _guard(cost, x, u, ctx, w, theta)
    else:
        value = cost.stage_cost(x[:4], u, ctx, w, theta)
    return ca.Function(
        "stage_objective", [x, u, col, glob], [value], ["x", "u", "stage", "g"], ["l"]
    )


def _guard(cost: CompiledCost, x: Any, u: Any, ctx: Any, w: Any, theta: Any) -> Any:
    """The weighted cost with its custom terms replaced by NaN wherever they are not twice
    differentiable, with derivatives that stay finite.

    fatrop has no time limit, and its inertia correction loops for ever on a Hessian with a
    NaN or infinite entry (the factorisation never reports a positive definite matrix).
    Its line search rejects non-finite objective values, but a cost like ``sqrt(16 - x)``
    is finite at ``x = 16`` where its gradient is not, and minimising it drives the iterates
    exactly there; the restoration phase scales the objective by 0 (and 0 * NaN is NaN).

    The custom part ``c`` becomes ``if_else(|c| + |grad c| + |hess c| < inf, c, NaN)``.
    CasADi differentiates the branches separately (the NaN constant has derivative 0), so
    the gradient and Hessian are those of ``c`` where all three are finite and 0 elsewhere:
    always finite. The line searches reject the NaN values, so the solvers step back into
    the defined region or fail, quickly. Library terms are smooth and finite for finite
    arguments and are not guarded (a cost without custom terms costs nothing extra).
    """
    terms = cost.term_values(x[:4], u, ctx, w, theta)
    custom = [i for i, term in enumerate(cost.spec.terms) if term.template is None]
    library = [i for i in range(len(cost.spec.terms)) if i not in custom]
    value_library = ca.dot(w[library], terms[library]) if library else 0
    value_custom = ca.dot(w[custom], terms[custom])
    hess, grad = ca.hessian(value_custom, ca.vertcat(x, u))
    size = ca.fabs(value_custom) + ca.sum1(ca.fabs(grad)) + ca.sum1(ca.sum2(ca.fabs(hess)))
    return value_library + ca.if_else(size < math.inf, value_custom, math.nan)


_EXPAND_FALLBACK = False
"""Expand the NLP for a fallback fatrop or ipopt (faster evaluation, but a build that takes
several times longer)."""


def _solver_options(config: MPCConfig, name: NLPSolverName) -> tuple[str, dict[str, Any]]:
    # Failures are detected from the results (non-finite values, violated constraints) and
    # handled by the fallbacks, so CasADi's evaluation warnings would only be noise.
    common: dict[str, Any] = {
        "print_time": False,
        "error_on_fail": False,
        "show_eval_warnings": False,
        # The parameter multipliers are never used; computing them costs an adjoint
        # evaluation per solve (about a tenth of an RTI tick).
        "calc_lam_p": False,
    }
    if name == "fatrop":
        return "fatrop", {
            **common,
            "structure_detection": "auto",
            "debug": False,
            "fatrop": {
                "print_level": 0,
                "tol": config.tol,
                "max_iter": config.max_iter,
                "mu_init": 1e-1,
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
                "max_wall_time": config.max_wall_time,
                "warm_start_init_point": "yes",
                "mu_init": 1e-1,
            },
        }
    return "sqpmethod", {
        **common,
        # Nor is the gradient of the Lagrangian the base class would build for them: RTI
        # has its derivatives (differentiating the whole problem took most of its build
        # time). fatrop needs it.
        "no_nlp_grad": True,
        "qpsol": "hpipm",
        # One SQP step per call: the solver iterates them itself (MPCConfig.rti_iterations)
        # and checks the deadline in between.
        "max_iter": 1,
        "max_iter_ls": 0,
        "hessian_approximation": "exact",
        "convexify_strategy": "eigen-clip",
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
            "hpipm": {
                "mode": "speed_abs",
                "iter_max": config.qp_max_iter,
                "alpha_min": config.qp_min_step,
            },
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
    nlp: dict[str, Any]
    """The problem as Opti built it: MX ``x``, ``p``, ``f``, ``g`` (for diagnostics)."""
    derivatives: tuple[ca.Function, ca.Function] | None
    """The structured ``jac_fg`` and ``hess_lag`` given to the RTI solver, if built."""
    lbx: NDArray[np.float64]
    """Lower bounds of the decision variables (speed and inputs; others unbounded)."""
    ubx: NDArray[np.float64]
    """Upper bounds of the decision variables."""
    objective_check: ca.Function | None
    """``None`` if only the RTI solver is built or the cost has no custom terms (library
    terms are finite for finite arguments), else ``(z_padded, p) -> s`` at the decision
    vector padded to ``(N + 1) x (NX + NU)``: finite exactly when the cost, its gradient and
    its Hessian are finite at every stage, i.e. a converging solver may start there (see
    :func:`_guard`)."""
    terminal_check: ca.Function | None = None
    """The terminal constraints ``(x_N, stage_{N-1}, stage_N) -> c`` (``<= 0``: a stop from
    the last state is clear), ``None`` without people or halfspaces."""


def _stage_check(stage_objective: ca.Function, layout: ParameterLayout) -> ca.Function:
    """``|l| + |grad l| + |hess l|`` of one stage: finite exactly when all of them are."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    col = ca.SX.sym("stage", layout.stride)
    glob = ca.SX.sym("globals", 2 + layout.n_weights + layout.n_params)
    value = stage_objective(x, u, col, glob)
    hess, grad = ca.hessian(value, ca.vertcat(x, u))
    magnitude = ca.fabs(value) + ca.sum1(ca.fabs(grad)) + ca.sum1(ca.sum2(ca.fabs(hess)))
    return ca.Function("stage_check", [x, u, col, glob], [magnitude])


def _stage_sum(objective: ca.Function, layout: ParameterLayout, z: Any, p: Any) -> Any:
    """``sum_k objective(x_k, u_k, stage_k, globals)`` over the N + 1 stages (u_N = 0) of
    the stage-ordered decision vector ``z`` (``n_z`` long, SX or MX) and parameters ``p``."""
    n = layout.horizon
    zm = ca.reshape(ca.vertcat(z, type(z).zeros(NU)), NX + NU, n + 1)
    glob = ca.repmat(p[layout.x0.stop : layout.stages_start], 1, n + 1)
    stages = ca.reshape(p[layout.stages_start :], layout.stride, n + 1)
    return ca.sum2(objective.map(n + 1)(zm[:NX, :], zm[NX:, :], stages, glob))


def _objective_check(stage_objective: ca.Function, layout: ParameterLayout) -> ca.Function:
    """``(z_padded, p) -> s``: the sum over the stages of :func:`_stage_check` at the
    decision vector padded to ``(N + 1) x (NX + NU)`` (the padding is ignored); finite
    exactly when the cost, its gradient and its Hessian are finite at every stage."""
    n = layout.horizon
    z = ca.SX.sym("z", (n + 1) * (NX + NU))
    p = ca.SX.sym("p", layout.size)
    total = _stage_sum(_stage_check(stage_objective, layout), layout, z[: layout.n_z], p)
    return ca.Function("objective_check", [z, p], [total], ["z", "p"], ["s"])


def variable_bounds(config: MPCConfig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounds of the stage-ordered decision vector: inputs at every interval, the speed
    from stage 1 on (the initial state is fixed by its equality constraint), within
    ``[plan_v_min, plan_v_max]`` (speeds from which a stop fits in the horizon)."""
    n = config.horizon
    lim = config.limits
    stage = NX + NU
    lbx = np.full((n + 1) * stage, -math.inf)
    ubx = np.full((n + 1) * stage, math.inf)
    speed = np.arange(1, n + 1) * stage + 3
    lbx[speed] = config.plan_v_min
    ubx[speed] = config.plan_v_max
    first_input = np.arange(n) * stage + NX
    lbx[first_input] = lim.a_min
    ubx[first_input] = lim.a_max
    lbx[first_input + 1] = -lim.omega_max
    ubx[first_input + 1] = lim.omega_max
    n_z = (n + 1) * NX + n * NU
    return lbx[:n_z], ubx[:n_z]


def build_problem(
    config: MPCConfig, cost: CompiledCost, solvers: tuple[NLPSolverName, ...]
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
    stage_constraints = _stage_constraints(config, layout)
    # Without the terminal stop (MPCConfig.terminal_stop) the problem has no terminal rows.
    terminal_constraints = _terminal_constraints(config, layout) if config.terminal_stop else None
    stage_objective = _stage_objective(cost, layout, config)
    n_own = k_h + n_hs  # own constraints of a stage: humans, halfspaces
    n_term = 0 if terminal_constraints is None else terminal_constraints.size1_out(0)

    opti = ca.Opti()
    xs: list[Any] = []
    us: list[Any] = []
    for k in range(n + 1):  # stage by stage: (x_k, u_k) for k < N, then x_N
        if k < n:
            stage_vars = opti.variable(NX + NU)
            xs.append(stage_vars[:NX])
            us.append(stage_vars[NX:])
        else:
            xs.append(opti.variable(NX))
    x_mat = ca.horzcat(*xs)  # (NX, N + 1)
    u_mat = ca.horzcat(*us)  # (NU, N)
    p = opti.parameter(layout.size)
    x_init, glob, stages_flat = ca.vertsplit(
        p, [0, layout.x0.stop, layout.stages_start, layout.size]
    )
    stages = ca.reshape(stages_flat, layout.stride, n + 1)  # one column per stage

    # ---- cost: the stage cost mapped over the N + 1 stages (u = 0 at the last) ----------
    u_all = ca.horzcat(u_mat, ca.DM.zeros(NU, 1))
    stage_costs = stage_objective.map(n + 1)(x_mat, u_all, stages, ca.repmat(glob, 1, n + 1))
    opti.minimize(ca.sum2(stage_costs))

    # ---- constraints in stage order, as one vector with bounds --------------------------
    # Interval k (0 <= k < N): gap-closing x[k+1] - F(x[k], u[k]) = 0, then stage k's own
    # constraints (k = 0: x[0] = x_init; k >= 1: humans and halfspaces). The terminal
    # stage's own constraints come last. Speed and input bounds are simple bounds on the
    # variables (lbx/ubx, see :func:`variable_bounds`), which the QP solvers treat natively.
    rows_of = ConstraintRows(n, NX, NU, n_own, n_term)
    gaps = x_mat[:, 1:] - dyn.map(n)(x_mat[:, :n], u_mat)  # (NX, N)
    if n_own:
        own = stage_constraints.map(n)(x_mat[:, 1:], stages[:, 1:])
        middle = ca.vertcat(gaps[:, 1:], own[:, : n - 1])
        g = ca.vertcat(gaps[:, 0], xs[0] - x_init, ca.vec(middle), own[:, n - 1])
    else:
        g = ca.vertcat(gaps[:, 0], xs[0] - x_init, ca.vec(gaps[:, 1:]))
    if terminal_constraints is not None and n_term:
        g = ca.vertcat(g, terminal_constraints(xs[n], stages[:, n - 1], stages[:, n]))
    lbg = np.full(rows_of.size, -math.inf)
    ubg = np.zeros(rows_of.size)
    gap_rows = np.concatenate([rows_of.gap(k) + np.arange(NX) for k in range(n)])
    collision_rows = np.concatenate(
        [rows_of.own(k) + np.arange(n_own) for k in range(1, n + 1)]
        + [rows_of.terminal() + np.arange(n_term)]
    ).astype(np.intp)
    lbg[gap_rows] = 0.0
    lbg[NX : 2 * NX] = 0.0
    opti.subject_to(opti.bounded(ca.DM(lbg), g, ca.DM(ubg)))
    if opti.ng != rows_of.size:  # pragma: no cover - internal invariant
        raise SolverError(
            f"internal error: expected {rows_of.size} constraint rows, Opti has {opti.ng}"
        )
    # The NLP as Opti built it: MX, made of mapped stage functions. Solvers that derive
    # their own derivatives (fatrop, ipopt) differentiate this graph, which differentiates
    # each stage function once, instead of an expanded graph N times its size.
    nlp_mx = {"x": opti.x, "p": opti.p, "f": opti.f, "g": opti.g}
    structured: list[tuple[dict[str, Any], ca.Function, ca.Function]] = []

    def structured_problem() -> tuple[dict[str, Any], ca.Function, ca.Function]:
        """The same problem assembled in SX from the stage functions, with derivatives."""
        if not structured:
            structured.append(
                structured_derivatives(
                    horizon=n,
                    nx=NX,
                    nu=NU,
                    n_p=layout.size,
                    x0_slice=layout.x0,
                    glob_slice=slice(layout.x0.stop, layout.stages_start),
                    stages_start=layout.stages_start,
                    stride=layout.stride,
                    stage_objective=stage_objective,
                    stage_constraints=stage_constraints,
                    dynamics=dyn,
                    terminal_constraints=terminal_constraints if n_term else None,
                )
            )
        return structured[0]

    equality = [bool(lo == hi) for lo, hi in zip(lbg, ubg, strict=True)]
    built: dict[str, ca.Function] = {}
    converging = [name for name in dict.fromkeys(solvers) if name != "rti"]
    has_custom = any(term.template is None for term in cost.spec.terms)
    guarded = None
    if converging and has_custom:
        guarded = _stage_objective(cost, layout, config, guard=True)
    for name in dict.fromkeys(solvers):
        plugin, options = _solver_options(config, name)
        options["equality"] = equality
        if name == "rti":
            # One SQP step: its Hessian is clipped positive definite per stage and the step
            # is checked afterwards, so it needs no guard (a NaN fails the tick at once).
            nlp, options["jac_fg"], options["hess_lag"] = structured_problem()
        elif name == config.nlp_solver:
            # The primary solver runs every tick: give it the problem in SX (fast to
            # evaluate); it builds its own derivatives.
            nlp = structured_problem()[0]
            if guarded is not None:
                nlp = {**nlp, "f": _stage_sum(guarded, layout, nlp["x"], nlp["p"])}
        else:
            nlp = nlp_mx
            if guarded is not None:
                nlp = {**nlp, "f": _stage_sum(guarded, layout, opti.x, opti.p)}
            options["expand"] = _EXPAND_FALLBACK
        try:
            built[name] = ca.nlpsol(f"mpc_{name}", plugin, nlp, options)
        except RuntimeError as exc:
            raise SolverError(f"could not build the {name} solver: {exc}") from exc
    lbx, ubx = variable_bounds(config)
    return CompiledProblem(
        layout=layout,
        solvers=built,
        lbg=lbg,
        ubg=ubg,
        collision_rows=collision_rows,
        gap_rows=gap_rows.astype(np.intp),
        nlp=nlp_mx,
        derivatives=structured[0][1:] if structured else None,
        lbx=lbx,
        ubx=ubx,
        objective_check=None if guarded is None else _objective_check(stage_objective, layout),
        terminal_check=terminal_constraints if n_term else None,
    )
