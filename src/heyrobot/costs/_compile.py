"""Compile a :class:`CostSpec` to CasADi functions and validate it semantically."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.costs._expr import (
    FUNCTIONS,
    PER_HUMAN_NAMES,
    _compile,
    canonical_expression,
    describe_non_finite,
    expression_names,
)
from heyrobot.costs._library import (
    BUILTIN_PARAMS,
    TemplateName,
    TemplateScaling,
    library_term,
    library_terms,
    template_formula,
)
from heyrobot.costs._limits import DEFAULT_LIMITS, CostLimits, is_number
from heyrobot.costs._spec import CostSpec, ParamSpec, TermSpec
from heyrobot.costs._symbols import (
    INPUT_NAMES,
    STATE_NAMES,
    ContextLayout,
    build_symbols,
    symbol_reference,
)
from heyrobot.costs._templates import MANDATORY_TEMPLATES, builtin_param, template_term
from heyrobot.errors import CostSpecError

__all__ = ["CompiledCost", "ValidationSample", "compile_cost", "normalize_spec"]


_HUMAN_SLOT = re.compile(
    "human_(x|y|active|"
    + "|".join(name.removeprefix("human_") for name in PER_HUMAN_NAMES)
    + r")_\d+\Z"
)
_SEED = 20240613


def _reserved(name: str, layout: ContextLayout) -> str | None:
    if name in FUNCTIONS:
        return "a function name"
    if name in STATE_NAMES or name in INPUT_NAMES:
        return "a state or input symbol"
    if name in layout.names or _HUMAN_SLOT.match(name):
        return "a context symbol"
    for info in symbol_reference(layout.n_humans):
        if info.name == name:
            return f"a {info.group} symbol"
    return None


def _term_source(term: TermSpec, scaling: TemplateScaling = "library") -> str:
    if term.template is not None:
        return template_formula(term.template, scaling)
    return term.expr or ""


def _as_template(term: TermSpec) -> TermSpec:
    """A custom term whose expression is exactly a library formula becomes that template."""
    if term.expr is None:
        return term
    try:
        body = canonical_expression(term.expr)
    except CostSpecError:
        return term
    template = _FORMULAS.get(body)
    if template is None:
        return term
    return TermSpec(name=term.name, template=template, expr=None, description=term.description)


_FORMULAS: Mapping[str, TemplateName] = {
    canonical_expression(item.formula): item.template for item in library_terms()
}


def normalize_spec(
    spec: CostSpec, *, limits: CostLimits = DEFAULT_LIMITS, n_humans: int = 6
) -> CostSpec:
    """The spec as it is compiled: mandatory terms added, parameters completed and clamped.

    - The templates ``velocity``, ``acceleration`` and ``angular_velocity`` are appended when
      no term uses them (under their template name; if that name is taken by another term,
      the spec is rejected). A custom term whose expression is exactly a library formula
      (as ``to_source`` renders it) is turned into that template.
    - Built-in parameters (``v_ref``, ``d_safe``) get their bounds from ``limits``; those
      used by a term but not declared are added with the default value.
    - Custom parameter bounds are clipped to ``+-limits.custom_param_bound`` and every value
      is clamped to its bounds.

    Args:
        spec: The specification.
        limits: Bounds of built-in parameters and size limits.
        n_humans: Number of human slots K (decides which context names exist).

    Raises:
        CostSpecError: For duplicate or reserved names, bad expressions or too many terms.
    """
    if not isinstance(spec, CostSpec):
        raise CostSpecError(f"expected a CostSpec, got {type(spec).__name__}")
    if not isinstance(limits, CostLimits):
        raise CostSpecError(f"limits must be a CostLimits, got {type(limits).__name__}")
    try:  # re-validate: a spec may have been built with model_construct or altered
        spec = CostSpec.model_validate(spec.model_dump(warnings=False))
    except Exception as exc:  # pydantic errors and anything a broken object raises
        raise CostSpecError(f"invalid cost specification: {exc}") from None
    layout = ContextLayout(n_humans=n_humans, parked_position=limits.parked_human_position)
    terms = [_as_template(term) for term in spec.terms]
    names = [term.name for term in terms]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise CostSpecError(
            f"term names must be unique; repeated: {', '.join(duplicates)}. Rename or merge them"
        )
    used_templates = {term.template for term in terms}
    for template in MANDATORY_TEMPLATES:
        if template in used_templates:
            continue
        if template in names:
            raise CostSpecError(
                f"term {template!r} must use the template {template!r} (the velocity, "
                "acceleration and angular_velocity templates are always part of the cost); "
                "rename your term"
            )
        terms.append(template_term(template))
    if len(terms) > limits.max_terms:
        raise CostSpecError(
            f"the cost has {len(terms)} terms, more than the limit of {limits.max_terms}: "
            "merge or drop some"
        )

    params: list[ParamSpec] = []
    seen: set[str] = set()
    for param in spec.params:
        if param.name in seen:
            raise CostSpecError(f"parameter {param.name!r} is declared twice: declare it once")
        seen.add(param.name)
        reason = _reserved(param.name, layout)
        if reason is not None:
            raise CostSpecError(f"parameter name {param.name!r} is {reason}: choose another name")
        if param.name in BUILTIN_PARAMS:
            params.append(builtin_param(param.name, limits=limits, value=param.value))
            continue
        bound = limits.custom_param_bound
        low = min(max(param.min, -bound), bound)
        high = min(max(param.max, -bound), bound)
        params.append(
            param.model_copy(
                update={"min": low, "max": high, "value": min(max(param.value, low), high)}
            )
        )
    referenced: list[str] = []
    for term in terms:
        if term.template is not None:
            referenced.extend(library_term(term.template).params)
        else:
            try:
                referenced.extend(expression_names(term.expr or ""))
            except CostSpecError as exc:
                raise CostSpecError(f"term {term.name!r}: {exc}") from None
    for name in dict.fromkeys(referenced):
        if name in BUILTIN_PARAMS and name not in seen:
            params.append(builtin_param(name, limits=limits))
            seen.add(name)
    if len(params) > limits.max_params:
        raise CostSpecError(
            f"the cost has {len(params)} parameters, more than the limit of {limits.max_params}"
        )
    return CostSpec(terms=tuple(terms), params=tuple(params), scaling=spec.scaling)


@dataclass(frozen=True, kw_only=True)
class CompiledCost:
    """A validated stage cost as CasADi functions, with the orders of its vectors.

    ``stage_cost(x[4], u[2], ctx[layout.size], w[n_terms], p[n_params])`` is the weighted sum
    ``w . term_values(...)``; the MPC evaluates it at every stage (``u = 0`` at the last one).
    """

    spec: CostSpec
    """The normalised spec (mandatory terms present, parameters completed and clamped)."""
    term_names: tuple[str, ...]
    """Order of the weight vector ``w``."""
    param_names: tuple[str, ...]
    """Order of the parameter vector ``p``."""
    param_bounds: tuple[tuple[float, float], ...]
    """``(min, max)`` of each parameter, in ``param_names`` order."""
    layout: ContextLayout
    """The per-stage context vector layout."""
    stage_cost: Any
    """``casadi.Function``: ``(x, u, ctx, w, p) -> cost`` (scalar)."""
    term_values: Any
    """``casadi.Function``: ``(x, u, ctx, w, p) -> (n_terms x 1)`` unweighted term values."""
    limits: CostLimits
    """The limits the cost was compiled and validated with."""

    def param_vector(self, values: Mapping[str, float] | None = None) -> FloatArray:
        """The parameter vector ``p``: given values (clamped), the spec's values otherwise.

        Args:
            values: Values keyed by parameter name (e.g. ``Behavior.params``); may be partial.

        Returns:
            ``p``, ordered by :attr:`param_names`.

        Raises:
            CostSpecError: For an unknown name or a non-finite value.
        """
        given = dict(values or {})
        unknown = sorted(set(given) - set(self.param_names))
        if unknown:
            raise CostSpecError(
                f"unknown parameter(s) {', '.join(unknown)}; the cost has "
                f"{', '.join(self.param_names) or 'no parameters'}"
            )
        out = np.zeros(len(self.param_names))
        for i, param in enumerate(self.spec.params):
            raw = given.get(param.name, param.value)
            if not is_number(raw):
                raise CostSpecError(f"parameter {param.name!r} must be a number, got {raw!r}")
            value = float(raw)
            if not math.isfinite(value):
                raise CostSpecError(f"parameter {param.name!r} must be finite, got {value}")
            out[i] = min(max(value, param.min), param.max)
        return out

    def weight_vector(self, weights: Mapping[str, float]) -> FloatArray:
        """The weight vector ``w`` ordered by :attr:`term_names`.

        Args:
            weights: One weight per term name (e.g. ``Behavior.weights``).

        Raises:
            CostSpecError: For missing, unknown, negative or non-finite weights.
        """
        missing = [name for name in self.term_names if name not in weights]
        unknown = sorted(set(weights) - set(self.term_names))
        if missing or unknown:
            raise CostSpecError(
                f"weights must name exactly the terms {', '.join(self.term_names)}"
                + (f"; missing: {', '.join(missing)}" if missing else "")
                + (f"; unknown: {', '.join(unknown)}" if unknown else "")
            )
        values = [weights[name] for name in self.term_names]
        if not all(is_number(v) for v in values):
            raise CostSpecError(f"weights must be numbers (not booleans), got {dict(weights)}")
        out = np.array([float(v) for v in values])
        if not np.all(np.isfinite(out)) or np.any(out < 0.0):
            raise CostSpecError(f"weights must be finite and non-negative, got {dict(weights)}")
        return out

    def validation_sample(self) -> ValidationSample:
        """The deterministic points at which the cost was validated."""
        samples = _samples(self.layout, self.spec, self.limits)
        return ValidationSample(
            x=samples.x, u=samples.u, ctx=samples.ctx, p=samples.p, n_active=samples.n_active
        )

    def evaluate(
        self,
        x: Any,
        u: Any,
        ctx: Any,
        weights: Mapping[str, float],
        params: Mapping[str, float] | None = None,
    ) -> float:
        """The numeric stage cost at one point (a convenience for tests and tools).

        Args:
            x: State ``(x, y, theta, v)``.
            u: Input ``(a, omega)``.
            ctx: Context vector (see :meth:`ContextLayout.pack`).
            weights: One weight per term name.
            params: Parameter values (default: the spec's), clamped.

        Raises:
            CostSpecError: For unknown names or invalid weights.
        """
        value = self.stage_cost(
            np.asarray(x, dtype=float),
            np.asarray(u, dtype=float),
            np.asarray(ctx, dtype=float),
            self.weight_vector(weights),
            self.param_vector(params),
        )
        return float(value)

    def term_breakdown(
        self, x: Any, u: Any, ctx: Any, params: Mapping[str, float] | None = None
    ) -> dict[str, float]:
        """The unweighted value of every term at one point, keyed by term name.

        Args:
            x: State ``(x, y, theta, v)``.
            u: Input ``(a, omega)``.
            ctx: Context vector (see :meth:`ContextLayout.pack`).
            params: Parameter values (default: the spec's), clamped.
        """
        values = self.term_values(
            np.asarray(x, dtype=float),
            np.asarray(u, dtype=float),
            np.asarray(ctx, dtype=float),
            np.ones(len(self.term_names)),
            self.param_vector(params),
        )
        flat = np.asarray(values, dtype=float).reshape(-1)
        return {name: float(v) for name, v in zip(self.term_names, flat, strict=True)}


@dataclass(frozen=True, kw_only=True)
class ValidationSample:
    """Sample points, one per column: where :func:`compile_cost` checks a cost."""

    x: FloatArray
    """States, shape ``(4, n)``."""
    u: FloatArray
    """Inputs, shape ``(2, n)``."""
    ctx: FloatArray
    """Contexts, shape ``(layout.size, n)``."""
    p: FloatArray
    """Parameter values, shape ``(n_params, n)``."""
    n_active: NDArray[np.int64]
    """Number of active human slots at each point, shape ``(n,)``."""


_GRID_SPACING = 4.0
"""Largest spacing [m] of the validation grid over the workspace (at least 9, at most 25
points per axis)."""


def _grid_axis(low: float, high: float) -> FloatArray:
    count = min(25, max(9, math.ceil((high - low) / _GRID_SPACING) + 1))
    axis: FloatArray = np.linspace(low, high, count)
    return axis


def workspace_grid(limits: CostLimits) -> FloatArray:
    """The regular grid over ``limits.workspace`` (corners and edges included), ``(2, G)``."""
    x_min, x_max, y_min, y_max = limits.workspace
    gx, gy = np.meshgrid(_grid_axis(x_min, x_max), _grid_axis(y_min, y_max), indexing="ij")
    grid: FloatArray = np.vstack([gx.reshape(-1), gy.reshape(-1)])
    return grid


def _samples(layout: ContextLayout, spec: CostSpec, limits: CostLimits) -> ValidationSample:
    """A deterministic sample of states, inputs, contexts and parameters within bounds.

    Columns ``0 .. n_samples - 1`` are random (the first six are special points, see
    :func:`_describe_sample`); then the robot on every point of the workspace grid; then
    the goal, the path point and the people on every grid point (in different orders).
    """
    grid = workspace_grid(limits)
    n_grid = grid.shape[1]
    n_random = limits.n_samples
    n = n_random + 2 * n_grid
    rng = np.random.default_rng(_SEED)
    x_min, x_max, y_min, y_max = limits.workspace
    centre_x = min(max(0.0, x_min), x_max)  # the origin, or the closest point of the box
    centre_y = min(max(0.0, y_min), y_max)

    def inside_x(values: FloatArray) -> FloatArray:
        clipped: FloatArray = np.clip(values, x_min, x_max)
        return clipped

    def inside_y(values: FloatArray) -> FloatArray:
        clipped: FloatArray = np.clip(values, y_min, y_max)
        return clipped

    x = np.empty((4, n))
    x[0] = rng.uniform(x_min, x_max, n)
    x[1] = rng.uniform(y_min, y_max, n)
    x[2] = rng.uniform(-math.pi, math.pi, n)
    x[3] = rng.uniform(*limits.speed, n)
    robot_on_grid = slice(n_random, n_random + n_grid)
    context_on_grid = slice(n_random + n_grid, n)
    x[0:2, robot_on_grid] = grid
    u = np.empty((2, n))
    u[0] = rng.uniform(*limits.acceleration, n)
    u[1] = rng.uniform(*limits.angular_velocity, n)
    # Corners of the input and speed ranges, and a resting robot.
    x[3, 0], u[0, 0], u[1, 0] = limits.speed[0], limits.acceleration[0], limits.angular_velocity[0]
    x[3, 1], u[0, 1], u[1, 1] = limits.speed[1], limits.acceleration[1], limits.angular_velocity[1]
    x[3, 2] = min(max(0.0, limits.speed[0]), limits.speed[1])
    u[0, 2] = min(max(0.0, limits.acceleration[0]), limits.acceleration[1])
    u[1, 2] = min(max(0.0, limits.angular_velocity[0]), limits.angular_velocity[1])

    ctx = np.zeros((layout.size, n))
    ctx[0] = inside_x(x[0] + rng.uniform(-3.0, 3.0, n))
    ctx[1] = inside_y(x[1] + rng.uniform(-3.0, 3.0, n))
    ctx[2] = rng.uniform(-math.pi, math.pi, n)
    ctx[3] = rng.uniform(x_min, x_max, n)
    ctx[4] = rng.uniform(y_min, y_max, n)
    ctx[0:2, context_on_grid] = grid[:, rng.permutation(n_grid)]  # path point
    ctx[3:5, context_on_grid] = grid  # goal
    ctx[0:2, 3] = x[0:2, 3]  # robot exactly on the path point, path along +x
    ctx[2, 3] = 0.0
    ctx[3:5, 4] = x[0:2, 4]  # robot exactly at the goal
    # Everything at the origin (or the closest point of the workspace) and at rest.
    x[:, 5], u[:, 5] = 0.0, 0.0
    x[0, 5] = ctx[0, 5] = ctx[3, 5] = centre_x
    x[1, 5] = ctx[1, 5] = ctx[4, 5] = centre_y
    ctx[2, 5] = 0.0
    x[3, 5] = min(max(0.0, limits.speed[0]), limits.speed[1])
    u[0, 5] = min(max(0.0, limits.acceleration[0]), limits.acceleration[1])
    u[1, 5] = min(max(0.0, limits.angular_velocity[0]), limits.angular_velocity[1])
    n_active = np.arange(n) % (layout.n_humans + 1)
    n_active[context_on_grid] = layout.n_humans  # people over the whole workspace
    for i in range(layout.n_humans):
        base = 5 + 3 * i
        dist = rng.uniform(0.05, 8.0, n)
        angle = rng.uniform(-math.pi, math.pi, n)
        hx = x[0] + dist * np.cos(angle)
        hy = x[1] + dist * np.sin(angle)
        order = rng.permutation(n_grid)
        hx[context_on_grid] = grid[0, order]
        hy[context_on_grid] = grid[1, order]
        active = n_active > i
        ctx[base] = np.where(active, hx, layout.parked_position)
        ctx[base + 1] = np.where(active, hy, layout.parked_position)
        ctx[base + 2] = active.astype(float)
    # The followed person: at every other point, somewhere over the workspace too.
    end = layout.size - 3
    dist = rng.uniform(0.05, 8.0, n)
    angle = rng.uniform(-math.pi, math.pi, n)
    fx = x[0] + dist * np.cos(angle)
    fy = x[1] + dist * np.sin(angle)
    order = rng.permutation(n_grid)
    fx[context_on_grid] = grid[0, order]
    fy[context_on_grid] = grid[1, order]
    following = (np.arange(n) % 2 == 0) | np.isin(np.arange(n), np.arange(n)[context_on_grid])
    ctx[end] = np.where(following, fx, layout.parked_position)
    ctx[end + 1] = np.where(following, fy, layout.parked_position)
    ctx[end + 2] = following.astype(float)

    p = np.empty((len(spec.params), n))
    for j, param in enumerate(spec.params):
        p[j] = rng.uniform(param.min, param.max, n) if param.max > param.min else param.min
        p[j, 0], p[j, 1] = param.min, param.max
        p[j, 2] = param.value
    return ValidationSample(x=x, u=u, ctx=ctx, p=p, n_active=n_active)


def _describe_sample(samples: ValidationSample, k: int, spec: CostSpec) -> str:
    x, u = samples.x[:, k], samples.u[:, k]
    text = (
        f"x={x[0]:.3g}, y={x[1]:.3g}, theta={x[2]:.3g}, v={x[3]:.3g}, a={u[0]:.3g}, "
        f"omega={u[1]:.3g}, {int(samples.n_active[k])} active human(s)"
    )
    if k == 3:
        text += ", robot exactly on the path point, path_heading=0"
    if k == 4:
        text += ", robot exactly at the goal"
    if k == 5:
        text += ", robot at rest, which is also the path point and the goal"
    text += f", path point ({samples.ctx[0, k]:.3g}, {samples.ctx[1, k]:.3g}), goal " + (
        f"({samples.ctx[3, k]:.3g}, {samples.ctx[4, k]:.3g})"
    )
    active = int(samples.n_active[k])
    if active:
        people = ", ".join(
            f"({samples.ctx[5 + 3 * i, k]:.3g}, {samples.ctx[6 + 3 * i, k]:.3g})"
            for i in range(min(active, 3))
        )
        text += f", people at {people}{' ...' if active > 3 else ''}"
    if spec.params:
        values = ", ".join(
            f"{param.name}={samples.p[j, k]:.3g}" for j, param in enumerate(spec.params)
        )
        text += f", parameters {values}"
    return text


_SMOOTH_HINT = (
    "use smooth, bounded operations: no division by a quantity that can be 0 (add a small "
    "epsilon), no log or sqrt of a quantity that can be <= 0, no exp of a large quantity; "
    "prefer squared distances or closest_human_dist / goal_dist, which are smooth at 0"
)


def compile_cost(
    spec: CostSpec, *, n_humans: int = 6, limits: CostLimits = DEFAULT_LIMITS
) -> CompiledCost:
    """Compile and validate a cost specification.

    The spec is normalised first (see :func:`normalize_spec`). Every term is compiled through
    the allowlisted expression compiler and must depend on the state or the inputs. The cost
    is then checked at deterministic points over the workspace ``limits.workspace`` (the
    region the robot can reach): ``limits.n_samples`` random points plus a grid with its
    corners and edges, once with the robot on every grid point and once with the goal, the
    path point and the people on every grid point (humans active and inactive, parameters
    across their bounds). Every term value must be finite,
    non-negative and at most ``limits.max_term_value``, and the gradient and Hessian of the
    cost with respect to ``(x, u)`` and the path reference (``path_x, path_y, path_heading``,
    which the MPC computes from its progress variable) must be finite.

    Args:
        spec: The specification (e.g. from the Cost Generation assistant).
        n_humans: Number of human slots K in the context.
        limits: Bounds of built-in parameters and the validation region.

    Returns:
        The compiled cost.

    Raises:
        CostSpecError: If the spec is rejected; the message names the term and says why.
    """
    if not isinstance(limits, CostLimits):
        raise CostSpecError(f"limits must be a CostLimits, got {type(limits).__name__}")
    normalized = normalize_spec(spec, limits=limits, n_humans=n_humans)
    try:
        return _compile_normalized(normalized, n_humans, limits)
    except CostSpecError:
        raise
    except Exception as exc:  # translate CasADi (and any other) errors at the boundary
        raise CostSpecError(
            f"the cost could not be compiled ({type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:200]})"
        ) from None


def _compile_normalized(normalized: CostSpec, n_humans: int, limits: CostLimits) -> CompiledCost:
    layout = ContextLayout(n_humans=n_humans, parked_position=limits.parked_human_position)
    n_terms, n_params = len(normalized.terms), len(normalized.params)
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u", 2)
    ctx = ca.SX.sym("ctx", layout.size)
    w = ca.SX.sym("w", n_terms)
    p = ca.SX.sym("p", n_params)
    table = build_symbols(x, u, ctx, layout, limits)
    for j, param in enumerate(normalized.params):
        table[param.name] = p[j]
    z = ca.vertcat(x, u)

    values = []
    for term in normalized.terms:
        try:
            value, _ = _compile(_term_source(term, normalized.scaling), table)
        except CostSpecError as exc:
            raise CostSpecError(f"term {term.name!r}: {exc}") from None
        if term.template is None and not ca.depends_on(value, z):
            raise CostSpecError(
                f"term {term.name!r} does not depend on the robot state or inputs "
                f"({' '.join(STATE_NAMES + INPUT_NAMES)}), so it cannot change how the robot "
                "moves: use these symbols or the helpers (e.g. goal_dist, closest_human_dist)"
            )
        values.append(value)
    terms = ca.vertcat(*values)
    cost = ca.dot(w, terms)
    _validate(normalized, layout, limits, x, u, ctx, w, p, terms, cost)

    names = ["x", "u", "ctx", "w", "p"]
    try:
        stage_cost = ca.Function("stage_cost", [x, u, ctx, w, p], [cost], names, ["cost"])
        term_values = ca.Function("term_values", [x, u, ctx, w, p], [terms], names, ["terms"])
    except Exception as exc:  # translate CasADi errors at the boundary
        raise CostSpecError(f"the cost could not be built: {exc}") from None
    return CompiledCost(
        spec=normalized,
        term_names=tuple(term.name for term in normalized.terms),
        param_names=tuple(param.name for param in normalized.params),
        param_bounds=tuple((param.min, param.max) for param in normalized.params),
        layout=layout,
        stage_cost=stage_cost,
        term_values=term_values,
        limits=limits,
    )


def _validate(
    spec: CostSpec,
    layout: ContextLayout,
    limits: CostLimits,
    x: Any,
    u: Any,
    ctx: Any,
    w: Any,
    p: Any,
    terms: Any,
    cost: Any,
) -> None:
    # Derivatives of the weighted cost with symbolic weights: the expression the MPC
    # differentiates (CasADi simplifies it differently from each term alone).
    z = ca.vertcat(x, u, ctx[0:3])  # the path reference depends on the MPC's progress variable
    hess, grad = ca.hessian(cost, z)
    try:
        # Only the sums of magnitudes of the derivatives leave CasADi (finite exactly when
        # every entry is): converting full Hessians of hundreds of points would dominate.
        grad_size = ca.sum1(ca.fabs(grad))
        hess_size = ca.sum1(ca.sum2(ca.fabs(hess)))
        check = ca.Function("check", [x, u, ctx, w, p], [terms, grad_size, hess_size])
        samples = _samples(layout, spec, limits)
        n_points = samples.x.shape[1]
        weights = np.random.default_rng(_SEED + 1).uniform(0.5, 2.0, (len(spec.terms), n_points))
        mapped = check.map(n_points)
        out = mapped(samples.x, samples.u, samples.ctx, weights, samples.p)
    except Exception as exc:
        raise CostSpecError(f"the cost could not be evaluated: {exc}") from None
    value_m, grad_m, hess_m = (np.asarray(item, dtype=float) for item in out)
    names = [term.name for term in spec.terms]

    bad = ~np.isfinite(value_m)
    if bad.any():
        i, k = (int(v[0]) for v in np.nonzero(bad))
        raise CostSpecError(
            f"term {names[i]!r} is not finite at {_describe_sample(samples, k, spec)}: its "
            f"value there is {describe_non_finite(float(value_m[i, k]))}; {_SMOOTH_HINT}"
        )
    big = np.abs(value_m) > limits.max_term_value
    if big.any():
        i, k = (int(v[0]) for v in np.nonzero(big))
        raise CostSpecError(
            f"term {names[i]!r} reaches {value_m[i, k]:.3g}, more than {limits.max_term_value:g}, "
            f"at {_describe_sample(samples, k, spec)}: keep terms of moderate size (distances in "
            "metres, squares rather than high powers or exponentials)"
        )
    if limits.require_nonnegative:
        negative = value_m < -1e-9
        if negative.any():
            i, k = (int(v[0]) for v in np.nonzero(negative))
            raise CostSpecError(
                f"term {names[i]!r} is negative ({value_m[i, k]:.3g}) at "
                f"{_describe_sample(samples, k, spec)}: every term is a penalty the robot "
                "minimises and must be >= 0; to minimise a quantity q use q**2, to maximise it "
                "use 1 / (q**2 + eps)"
            )
    for what, size in (("gradient", grad_m), ("Hessian", hess_m)):
        columns = np.nonzero(~np.isfinite(size.reshape(-1)))[0]
        if columns.size:
            k = int(columns[0])
            name = _culprit(names, x, u, ctx, w, p, terms, samples, k, what)
            raise CostSpecError(
                f"the {what} of term {name!r} with respect to the state, inputs and path "
                f"reference is not finite at {_describe_sample(samples, k, spec)}: {_SMOOTH_HINT}"
            )


def _culprit(
    names: list[str],
    x: Any,
    u: Any,
    ctx: Any,
    w: Any,
    p: Any,
    terms: Any,
    samples: ValidationSample,
    k: int,
    what: str,
) -> str:
    """The first term whose weighted gradient or Hessian is not finite at sample ``k``."""
    z = ca.vertcat(x, u, ctx[0:3])
    ones = np.ones(len(names))
    args = (samples.x[:, k], samples.u[:, k], samples.ctx[:, k], ones, samples.p[:, k])
    for i, name in enumerate(names):
        term = w[i] * terms[i]
        expr = ca.gradient(term, z) if what == "gradient" else ca.vec(ca.hessian(term, z)[0])
        value = np.asarray(ca.Function("probe", [x, u, ctx, w, p], [expr])(*args), dtype=float)
        if not np.all(np.isfinite(value)):
            return name
    return ", ".join(names)
