"""Cost specifications made from the template registry (:mod:`heyrobot.costs._library`): a
template's term, a custom term, the built-in parameters with their bounds, and the paper's
reference costs (J_path, J_goal, J_hf, J_hmax, J_sd) and following at a social standoff.

The built-in parameters ``v_ref``, ``d_safe`` and ``d_follow`` take their bounds from
:class:`~heyrobot.costs.CostLimits`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

from heyrobot.costs._expr import expression_names
from heyrobot.costs._library import BUILTIN_PARAMS, TemplateName, library_term
from heyrobot.costs._limits import DEFAULT_LIMITS, CostLimits
from heyrobot.costs._spec import CostSpec, ParamSpec, TermSpec
from heyrobot.errors import CostSpecError

__all__ = [
    "MANDATORY_TEMPLATES",
    "ReferenceCost",
    "builtin_param",
    "custom_term",
    "follow_spec",
    "reference_spec",
    "reference_specs",
    "template_term",
]

MANDATORY_TEMPLATES: tuple[TemplateName, ...] = ("velocity", "acceleration", "angular_velocity")
"""Templates every cost contains (added by ``compile_cost`` when missing)."""


def template_term(
    template: str, *, name: str | None = None, description: str | None = None
) -> TermSpec:
    """A validated :class:`TermSpec` for a library template.

    Args:
        template: A template name (see ``TEMPLATE_NAMES``).
        name: The term name (default: the template name).
        description: The description (default: the library's).

    Raises:
        CostSpecError: If the template or the name is invalid.
    """
    term = library_term(template)
    try:
        return TermSpec(
            name=name or term.template,
            template=term.template,
            expr=None,
            description=description or term.description,
        )
    except ValueError as exc:
        raise CostSpecError(f"invalid term for template {template!r}: {exc}") from None


def custom_term(name: str, expr: str, description: str) -> TermSpec:
    """A validated :class:`TermSpec` for a custom expression (syntax checked here).

    Names are checked against the symbol table only by ``compile_cost``.

    Args:
        name: The term name (snake_case).
        expr: The expression in the cost language.
        description: One sentence: what the term makes the robot do.

    Raises:
        CostSpecError: If the name is invalid or the expression is outside the language.
    """
    expression_names(expr)
    try:
        return TermSpec(name=name, template=None, expr=expr, description=description)
    except ValueError as exc:
        raise CostSpecError(f"invalid custom term {name!r}: {exc}") from None


def builtin_param(
    name: str, *, limits: CostLimits = DEFAULT_LIMITS, value: float | None = None
) -> ParamSpec:
    """The :class:`ParamSpec` of a built-in parameter with the configured bounds.

    Args:
        name: ``"v_ref"``, ``"d_safe"`` or ``"d_follow"``.
        limits: Where the bounds and the default value come from.
        value: The value (clamped); default from ``limits``.

    Raises:
        CostSpecError: If ``name`` is not a built-in parameter.
    """
    if name == "v_ref":
        low, high = limits.v_ref
        default, unit = limits.v_ref_default, "m/s"
        description = "Reference forward speed the velocity term tracks."
    elif name == "d_safe":
        low, high = limits.d_safe
        default, unit = limits.d_safe_default, "m"
        description = "Free space to a person below which safe_distance penalises."
    elif name == "d_follow":
        low, high = limits.d_follow
        default, unit = limits.d_follow_default, "m"
        description = "Free space kept to the followed person (the following standoff)."
    else:
        raise CostSpecError(
            f"{name!r} is not a built-in parameter; built-ins are {', '.join(BUILTIN_PARAMS)}"
        )
    number = default if value is None else float(value)
    return ParamSpec(
        name=name,
        value=min(max(number, low), high),
        min=low,
        max=high,
        unit=unit,
        description=description,
    )


ReferenceCost = Literal["path", "goal", "hf", "hmax", "sd"]
"""The paper's reference costs: J_path, J_goal, J_hf, J_hmax and J_sd."""

_REFERENCE_TERMS: Mapping[str, tuple[TemplateName, ...]] = {
    "path": ("contour", "lag", "velocity", "acceleration", "angular_velocity"),
    "goal": ("goal", "velocity", "acceleration", "angular_velocity"),
    "hf": ("closest_human_distance", "velocity", "acceleration", "angular_velocity"),
    "hmax": ("inverse_human_distance", "velocity", "acceleration", "angular_velocity"),
    "sd": ("safe_distance", "goal", "velocity", "acceleration", "angular_velocity"),
}


def reference_spec(
    name: str,
    *,
    limits: CostLimits = DEFAULT_LIMITS,
    v_ref: float | None = None,
    d_safe: float | None = None,
) -> CostSpec:
    """One of the paper's reference costs as a ready :class:`CostSpec`.

    Args:
        name: ``"path"`` (J_path: contour, lag, velocity, acceleration, angular velocity),
            ``"goal"`` (J_goal), ``"hf"`` (J_hf, follow the closest human), ``"hmax"``
            (J_hmax, keep away from the closest human) or ``"sd"`` (J_sd: safe distance and
            goal).
        limits: Bounds and defaults of the built-in parameters.
        v_ref: Reference speed [m/s] (default ``limits.v_ref_default``), clamped.
        d_safe: Safe distance [m] for ``"sd"`` (default ``limits.d_safe_default``), clamped.

    Raises:
        CostSpecError: For an unknown name.
    """
    try:
        templates = _REFERENCE_TERMS[name]
    except (KeyError, TypeError):
        raise CostSpecError(
            f"unknown reference cost {name!r}: use one of {', '.join(_REFERENCE_TERMS)}"
        ) from None
    terms = tuple(template_term(template) for template in templates)
    params = [builtin_param("v_ref", limits=limits, value=v_ref)]
    if "safe_distance" in templates:
        params.append(builtin_param("d_safe", limits=limits, value=d_safe))
    return CostSpec(terms=terms, params=tuple(params))


def follow_spec(
    *,
    limits: CostLimits = DEFAULT_LIMITS,
    v_ref: float | None = None,
    d_follow: float | None = None,
) -> CostSpec:
    """Following a person at a social distance: ``follow_standoff`` and the mandatory terms.

    Unlike the paper's J_hf (``reference_spec("hf")``, the squared distance to the closest
    human, whose minimum is inside the person), the following term's minimum is a standoff of
    ``d_follow`` metres of free space from one person, chosen once and kept (the navigator
    fills the ``followed_*`` context). ``v_ref`` defaults to a walking pace, 1.3 m/s (clamped).

    Args:
        limits: Bounds and defaults of the built-in parameters.
        v_ref: Reference speed [m/s].
        d_follow: Standoff [m] (default ``limits.d_follow_default``).
    """
    terms = tuple(
        template_term(t)
        for t in ("follow_standoff", "velocity", "acceleration", "angular_velocity")
    )
    params = (
        builtin_param("v_ref", limits=limits, value=1.3 if v_ref is None else v_ref),
        builtin_param("d_follow", limits=limits, value=d_follow),
    )
    return CostSpec(terms=terms, params=params)


def reference_specs(*, limits: CostLimits = DEFAULT_LIMITS) -> dict[str, CostSpec]:
    """All reference costs of the paper, keyed ``path``, ``goal``, ``hf``, ``hmax``, ``sd``.

    Args:
        limits: Bounds and defaults of the built-in parameters.
    """
    return {name: reference_spec(name, limits=limits) for name in _REFERENCE_TERMS}
